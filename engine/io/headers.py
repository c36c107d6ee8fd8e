"""What an image file says before it is decoded: its format, size, channels and orientation (:func:`read_header`), how
far libjpeg may shrink it while decoding, and whether the machine has the memory to decode and paint it."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

from ..errors import MixmediaError
from ..runtime import machine


@dataclass(frozen=True)
class Header:
    """What an image file's header says, read before anything is decoded."""

    format: str  # "PNG", "JPEG", "TIFF" or "OpenEXR"
    width: int
    height: int
    channels: int  # as decoded: grey 1, grey+alpha 2, colour 3, colour+alpha 4
    sample_bytes: int  # bytes per channel as decoded
    orientation: int = 1  # EXIF orientation, 1 = as stored

    @property
    def decoded_bytes(self) -> int:
        return self.width * self.height * self.channels * self.sample_bytes


_FORMATS_WE_REFUSE = ((b"GIF8", "a GIF"), (b"RIFF", "a RIFF (WebP?)"), (b"BM", "a BMP"),
                      (b"8BPS", "a Photoshop"), (b"\x00\x00\x00\x0cjP", "a JPEG 2000"))


def read_header(data: bytes, path: Path) -> Header:
    """The header of a PNG, JPEG, TIFF or OpenEXR file; anything else, or a header cut short, is a MixmediaError."""
    try:
        if data.startswith(b"\x89PNG\r\n\x1a\n"):
            return _png_header(data)
        if data.startswith(b"\xff\xd8"):
            return _jpeg_header(data)
        if data[:4] in (b"II*\x00", b"MM\x00*"):
            return _tiff_header(data)
        if data.startswith(EXR_MAGIC):
            return _exr_header(data)
    except (struct.error, IndexError, KeyError, ValueError):
        raise MixmediaError(f"{path}: not a readable image (its header is cut short or broken)") from None
    kind = next((f"{name} file" for magic, name in _FORMATS_WE_REFUSE if data.startswith(magic)), "not a readable image")
    raise MixmediaError(f"{path}: {kind}; mixmedia reads PNG, JPEG, TIFF and OpenEXR")


def _png_header(data: bytes) -> Header:
    if data[12:16] != b"IHDR":
        raise ValueError("no IHDR")
    width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
    channels = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}[colour]
    return Header("PNG", width, height, channels, 2 if depth == 16 else 1)


def _jpeg_header(data: bytes) -> Header:
    orientation, at = 1, 2
    while True:
        while data[at] != 0xFF or data[at + 1] == 0xFF:  # fill bytes before a marker
            at += 1
        marker = data[at + 1]
        length = struct.unpack(">H", data[at + 2:at + 4])[0]
        segment = data[at + 4:at + 2 + length]
        if marker == 0xE1 and segment.startswith(b"Exif\x00\x00"):
            orientation = _tiff_tags(segment[6:]).get(274, 1)
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):  # a start of frame
            height, width, components = struct.unpack(">HHB", segment[1:6])
            return Header("JPEG", width, height, 1 if components == 1 else 3, 1, orientation if 1 <= orientation <= 8 else 1)
        at += 2 + length


def _tiff_header(data: bytes) -> Header:
    tags = _tiff_tags(data)
    samples = tags.get(277, 1)
    bits = tags.get(258, 8)
    width, height = tags[256], tags[257]
    orientation = tags.get(274, 1)
    return Header("TIFF", width, height, samples if samples in (1, 2, 3, 4) else 4, max(1, bits // 8),
                  orientation if 1 <= orientation <= 8 else 1)


EXR_MAGIC = b"\x76\x2f\x31\x01"


def _exr_header(data: bytes) -> Header:
    """An OpenEXR file's first header: its data window gives the size, its channel list the channels (decoded as
    32-bit float: grey, colour, with or without alpha). The attributes are ``name\\0 type\\0 size value``, to a ``\\0``."""
    attributes, at = {}, 8
    while data[at] != 0:
        name_end = data.index(b"\0", at)
        type_end = data.index(b"\0", name_end + 1)
        (size,) = struct.unpack("<i", data[type_end + 1:type_end + 5])
        if size < 0 or type_end + 5 + size > len(data):
            raise ValueError("an attribute runs past the end")
        attributes[data[at:name_end]] = data[type_end + 5:type_end + 5 + size]
        at = type_end + 5 + size
    x_min, y_min, x_max, y_max = struct.unpack("<4i", attributes[b"dataWindow"][:16])
    if x_max < x_min or y_max < y_min:
        raise ValueError("an empty data window")
    names = {name.rpartition(b".")[2] for name in _exr_channel_names(attributes[b"channels"])}
    colour = 3 if {b"R", b"G", b"B"} <= names or len(names) > 2 else 1
    return Header("OpenEXR", x_max - x_min + 1, y_max - y_min + 1, colour + (b"A" in names), 4)


def _exr_channel_names(block: bytes) -> list[bytes]:
    """The names in an OpenEXR channel list: each ``name\\0`` then 16 bytes (type, linearity, sampling), to a ``\\0``."""
    names, at = [], 0
    while block[at] != 0:
        end = block.index(b"\0", at)
        names.append(block[at:end])
        at = end + 17
    return names


def _tiff_tags(block: bytes) -> dict[int, int]:
    """The first IFD's short/long tags of a TIFF block (a TIFF file, or the EXIF of a JPEG): tag -> first value."""
    order = {b"II": "<", b"MM": ">"}[block[:2]]
    (offset,) = struct.unpack(order + "I", block[4:8])
    (count,) = struct.unpack(order + "H", block[offset:offset + 2])
    tags = {}
    for k in range(count):
        tag, kind, number, value = struct.unpack(order + "HHI4s", block[offset + 2 + 12 * k:offset + 14 + 12 * k])
        if kind == 3:  # SHORT: the first one is in the value field (when several, BitsPerSample, they are equal here)
            if number <= 2:
                tags[tag] = struct.unpack(order + "H", value[:2])[0]
            else:
                (at,) = struct.unpack(order + "I", value)
                tags[tag] = struct.unpack(order + "H", block[at:at + 2])[0]
        elif kind == 4:  # LONG
            tags[tag] = struct.unpack(order + "I", value)[0]
    return tags


def jpeg_reduction(header: Header, max_size: int | None) -> int:
    """The largest of 1, 2, 4, 8 by which libjpeg can shrink the JPEG while decoding and keep its long side ≥ ``max_size``."""
    if header.format != "JPEG" or not max_size:
        return 1
    long_side = max(header.width, header.height)
    return max((r for r in (1, 2, 4, 8) if -(-long_side // r) >= max_size), default=1)


def check_memory(header: Header, reduction: int, max_size: int | None, bytes_per_pixel: float, path: Path) -> None:
    """Refuse, from its header, a photo whose decoding and work would need more memory than is available."""
    long_side = max(header.width, header.height)
    scale = min(1.0, max_size / long_side) if max_size else 1.0
    working = header.width * header.height * scale * scale
    needed = header.decoded_bytes / reduction**2 + working * bytes_per_pixel
    available = machine.available_memory()
    if needed <= available:
        return
    decoded = header.decoded_bytes / reduction**2
    room = (available - decoded) / bytes_per_pixel / (header.width * header.height)
    fits = int(long_side * min(1.0, room**0.5)) // 100 * 100 if room > 0 else 0
    remedy = f"--max-size {fits} works on a copy that fits" if fits >= 100 else "it is too large to decode on this machine"
    raise MixmediaError(f"{path}: {header.width}×{header.height} pixels would need about {needed / 2**30:.1f} GB of memory, "
                        f"{available / 2**30:.1f} GB is available; {remedy}")
