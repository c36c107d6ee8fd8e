"""Image files in and out: PNG, JPEG, TIFF; 8 and 16 bit; grey, RGB, RGBA. OpenEXR files are read too (a render's
scene-linear values shown as Blender's Standard view does, sRGB clipped to [0, 1]).

The working space is float32 sRGB in [0, 1], H×W×3. A :class:`Picture` keeps what the working
space drops — the alpha channel (passed through untouched), whether the file was grey, and its
bit depth — so the output can be written back the way the input came.
"""

from __future__ import annotations

import io
import os
import struct
import sys
import tempfile
import threading
import zlib
from contextlib import ExitStack, contextmanager, redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..color import linear_to_srgb
from ..errors import MixmediaError
from . import exr
from .files import write_bytes_atomically
from .headers import Header, check_memory, jpeg_reduction, read_header


def _silence_opencv() -> None:
    """OpenCV's own decoder chatter would duplicate our error messages (the call moved in OpenCV 5)."""
    logging = getattr(cv2.utils, "logging", None)
    if logging is not None:
        logging.setLogLevel(logging.LOG_LEVEL_SILENT)
    else:
        cv2.setLogLevel(0)


_silence_opencv()

#: Smallest side mixmedia works on: below this the pyramids and filters have nothing to work with.
MIN_SIDE = 8
EXTENSIONS = {".png": ".png", ".jpg": ".jpg", ".jpeg": ".jpg", ".tif": ".tif", ".tiff": ".tif"}
#: The suffixes of the image files mixmedia reads (it writes :data:`EXTENSIONS`, and multilayer OpenEXR elsewhere).
READABLE = frozenset({*EXTENSIONS, ".exr"})


@dataclass
class Picture:
    rgb: np.ndarray  # float32 H×W×3 in [0, 1]
    alpha: np.ndarray | None = None  # H×W in the file's own dtype
    grey: bool = False
    bits: int = 8


def check_image(rgb: np.ndarray, where: str = "image") -> np.ndarray:
    """Validate a working-space image and return it; raises a MixmediaError naming ``where``."""
    if not isinstance(rgb, np.ndarray) or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise MixmediaError(f"{where}: expected an H×W×3 image, got {getattr(rgb, 'shape', type(rgb))}")
    h, w = rgb.shape[:2]
    if min(h, w) < MIN_SIDE:
        raise MixmediaError(f"{where}: the image is {w}×{h} pixels; mixmedia needs at least {MIN_SIDE}×{MIN_SIDE}")
    refuse_nonfinite(rgb, where)
    return rgb


def refuse_nonfinite(pixels: np.ndarray, where: str) -> None:
    """Raise a MixmediaError naming ``where`` if any pixel of ``pixels`` (H×W×C) has a NaN or infinite value."""
    unknown = nonfinite_pixels(pixels)
    if unknown:
        raise MixmediaError(f"{where}: {unknown} of its {pixels.shape[0] * pixels.shape[1]} pixels are not numbers (NaN or "
                            "infinite, as a float render leaves where nothing was drawn); fill them in (e.g. with black) and "
                            "render again")


def nonfinite_pixels(rgb: np.ndarray) -> int:
    """How many pixels of ``rgb`` have a NaN or infinite channel, counted a strip of rows at a time (a strip's sum is
    finite exactly when all its values are, for the engine's values; only a strip that is not is counted pixel by pixel)."""
    if not np.issubdtype(rgb.dtype, np.floating):
        return 0
    count = 0
    for rows in strips(rgb.shape[0], rgb.shape[1]):
        strip = rgb[rows]
        if not np.isfinite(strip.sum(dtype=np.float64)):
            count += int((~np.isfinite(strip)).any(axis=-1).sum())
    return count


def from_array(array: np.ndarray, bgr: bool = False) -> Picture:
    """A decoded image array (grey, RGB or RGBA — BGR or BGRA if ``bgr``, as OpenCV decodes; uint8, uint16 or float) as
    a Picture. The float image is made a strip of rows at a time: no image-size temporaries beside it."""
    if array.dtype == np.uint8:
        bits, scale = 8, 255.0
    elif array.dtype == np.uint16:
        bits, scale = 16, 65535.0
    elif np.issubdtype(array.dtype, np.floating):
        bits, scale = 32, 1.0
    else:
        raise MixmediaError(f"unsupported pixel type {array.dtype}")
    if array.ndim == 2:
        array = array[:, :, None]
    channels = array.shape[2]
    if channels not in (1, 2, 3, 4):
        raise MixmediaError(f"unsupported number of channels: {channels}")
    colour = array[..., : 1 if channels <= 2 else 3]
    if bgr and channels >= 3:
        colour = colour[..., ::-1]
    alpha = array[..., -1].copy() if channels in (2, 4) else None
    rgb = np.empty((*array.shape[:2], 3), np.float32)
    for rows in strips(array.shape[0], array.shape[1]):
        np.clip(colour[rows].astype(np.float32) / scale, 0.0, 1.0, out=rgb[rows])  # a grey strip fills all three channels
    return Picture(rgb, alpha, channels <= 2, bits)


#: Pixels converted at once where an image is converted a strip of rows at a time (about 12 MB of float32 RGB).
STRIP_PIXELS = 1 << 20


def strips(height: int, width: int) -> list[slice]:
    """Slices of rows of an image of ``height`` × ``width``, each of about :data:`STRIP_PIXELS` pixels."""
    step = max(1, STRIP_PIXELS // max(width, 1))
    return [slice(top, min(top + step, height)) for top in range(0, height, step)]


#: What a default render holds per pixel of its working image at its peak (float32 layers, masks, solver
#: arrays, lαβ copies): the peak RSS of `mixmedia render` at 4 MP less that at 1 MP is 448 MB, 150 bytes
#: per pixel (`/usr/bin/time -f %M`), with a margin. A caller whose work needs less (a single filter,
#: bounded-memory rendering) says so to :func:`read`, which raises the limit to match.
RENDER_BYTES_PER_PIXEL = 160


def read(path: str | os.PathLike, max_size: int | None = None, bytes_per_pixel: float = RENDER_BYTES_PER_PIXEL) -> Picture:
    """Read an image file; every failure is a MixmediaError naming the file.

    The header is read first: a photo whose decoding plus work (``bytes_per_pixel`` per working pixel)
    needs more memory than the machine has available is refused before it is decoded. ``max_size``
    bounds the long side of the work (the caller resizes); a JPEG is then decoded at reduced size.
    The EXIF orientation is applied, so a phone's portrait stands upright.
    """
    path = Path(path)
    if path.is_dir():
        raise MixmediaError(f"{path}: is a folder, not an image file")
    if not path.is_file():
        raise MixmediaError(f"{path}: no such file")
    try:
        data = path.read_bytes()
    except OSError as error:
        raise MixmediaError(f"{path}: cannot read the file ({error.strerror or error.__class__.__name__})") from None
    if not data:
        raise MixmediaError(f"{path}: the file is empty (0 bytes)")
    header = read_header(data, path)
    reduction = jpeg_reduction(header, max_size)
    check_memory(header, reduction, max_size, bytes_per_pixel, path)
    if header.format == "OpenEXR":
        del data
        with decoder_messages((1, 2)):
            array = exr.read_photo(path)
        return _exr_picture(array, path)
    array = decode(data, header, reduction, path)
    del data
    if header.channels == 2 and array.ndim == 3 and array.shape[2] == 4:  # OpenCV decodes grey+alpha as BGRA
        array = array[..., [0, 3]]
    if np.issubdtype(array.dtype, np.floating):
        refuse_nonfinite(array if array.ndim == 3 else array[..., None], str(path))  # before the clip to [0, 1] hides an inf
    picture = from_array(orient(array, header.orientation), bgr=True)
    check_image(picture.rgb, str(path))
    return picture


def _exr_picture(array: np.ndarray, path: Path) -> Picture:
    """An OpenEXR file's scene-linear pixels as a Picture: the colour in sRGB clipped to [0, 1], the alpha as stored."""
    refuse_nonfinite(array, str(path))
    colour = 1 if array.shape[2] <= 2 else 3
    for rows in strips(*array.shape[:2]):
        array[rows, :, :colour] = linear_to_srgb(array[rows, :, :colour])
    picture = from_array(array)
    check_image(picture.rgb, str(path))
    return picture


_stderr_lock = threading.Lock()


@contextmanager
def decoder_messages(streams: tuple[int, ...] = (2,)):
    """Collect what the C decoders print on ``streams`` (libjpeg and libpng on standard error; OpenEXR's binding on
    standard output too) instead of letting it reach the terminal; the context value is a list that holds the text once
    the block has run. One thread at a time: the streams are the process's, and a second thread that took them while
    the first held them would put the first one's capture back as the streams when it ends."""
    collected: list[str] = []
    with _stderr_lock, ExitStack() as python_level, tempfile.TemporaryFile() as capture:
        sys.stdout.flush()
        sys.stderr.flush()  # what Python already buffered is ours, not the decoder's
        if 1 in streams:  # a binding may print through Python's own streams, wherever they point
            python_level.enter_context(redirect_stdout(io.StringIO()))
        if 2 in streams:
            python_level.enter_context(redirect_stderr(io.StringIO()))
        saved = [os.dup(stream) for stream in streams]
        for stream in streams:
            os.dup2(capture.fileno(), stream)
        try:
            yield collected
        finally:
            for stream, copy in zip(streams, saved):
                os.dup2(copy, stream)
                os.close(copy)
            capture.seek(0)
            collected.append(capture.read().decode("utf-8", "replace"))


_REDUCED = {2: cv2.IMREAD_REDUCED_COLOR_2, 4: cv2.IMREAD_REDUCED_COLOR_4, 8: cv2.IMREAD_REDUCED_COLOR_8}
_REDUCED_GREY = {2: cv2.IMREAD_REDUCED_GRAYSCALE_2, 4: cv2.IMREAD_REDUCED_GRAYSCALE_4, 8: cv2.IMREAD_REDUCED_GRAYSCALE_8}


def decode(data: bytes, header: Header, reduction: int, path: Path) -> np.ndarray:
    """Decode, asking the decoder whether the data ran out: libjpeg fills a cut JPEG with grey and only warns."""
    if reduction == 1:
        flags = cv2.IMREAD_UNCHANGED
    else:
        flags = (_REDUCED_GREY if header.channels == 1 else _REDUCED)[reduction] | cv2.IMREAD_IGNORE_ORIENTATION
    try:
        with decoder_messages() as messages:
            array = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    except cv2.error as error:
        raise MixmediaError(f"{path}: the decoder refused it ({str(error).strip().splitlines()[-1][:120]})") from None
    if "premature end" in messages[0].lower():
        raise MixmediaError(f"{path}: the {header.format} file is truncated (its decoder ran out of data)")
    if array is None:
        raise MixmediaError(f"{path}: not a readable image (truncated or corrupt {header.format})")
    return array


def orient(array: np.ndarray, orientation: int) -> np.ndarray:
    """``array`` turned as its EXIF orientation (1–8) says, so it shows upright."""
    turned = {1: lambda a: a, 2: lambda a: a[:, ::-1], 3: lambda a: a[::-1, ::-1], 4: lambda a: a[::-1],
              5: lambda a: a.swapaxes(0, 1), 6: lambda a: a.swapaxes(0, 1)[:, ::-1], 7: lambda a: a.swapaxes(0, 1)[::-1, ::-1],
              8: lambda a: a.swapaxes(0, 1)[::-1]}[orientation](array)
    return np.ascontiguousarray(turned)


def encode(picture: Picture, suffix: str, bits: int | None = None) -> bytes:
    """Encode ``picture`` for a file with ``suffix`` at ``bits`` (default: the picture's own; JPEG is always 8)."""
    bits = bits or picture.bits
    ext = EXTENSIONS[suffix]
    if ext == ".jpg" or bits not in (16, 32):
        bits = 8
    if bits == 32 and ext != ".tif":
        bits = 16
    scale = {8: 255.0, 16: 65535.0, 32: 1.0}[bits]
    dtype = {8: np.uint8, 16: np.uint16, 32: np.float32}[bits]
    pixels = quantized(picture, scale, dtype)
    if picture.alpha is not None and ext != ".jpg":
        alpha = _convert_alpha(picture.alpha, dtype, scale)
        if pixels.ndim == 2 and ext == ".png":
            return grey_alpha_png(pixels, alpha)
        pixels = np.dstack([pixels, alpha]) if pixels.ndim == 3 else np.dstack([pixels, pixels, pixels, alpha])
    # OpenCV writes a float TIFF with lossy LogLuv compression unless told otherwise: LZW keeps every value
    options = [cv2.IMWRITE_TIFF_COMPRESSION, 5] if ext == ".tif" and bits == 32 else []
    ok, buffer = cv2.imencode(ext, pixels, options)
    if not ok:
        raise MixmediaError(f"could not encode a {bits}-bit {ext} image")
    return buffer.tobytes()


def quantized(picture: Picture, scale: float, dtype) -> np.ndarray:
    """The picture's colour as OpenCV writes it (BGR, or its luma if grey) in [0, ``scale``], as ``dtype`` (rounded
    to integers but for float32), made a strip of rows at a time: no image-size float temporaries beside it."""
    h, w = picture.rgb.shape[:2]
    pixels = np.empty((h, w) if picture.grey else (h, w, 3), dtype)
    for rows in strips(h, w):
        rgb = np.clip(picture.rgb[rows], 0.0, 1.0)
        colour = (rgb @ np.array([0.299, 0.587, 0.114], np.float32) if picture.grey else rgb[..., ::-1]) * scale
        pixels[rows] = np.rint(colour) if dtype != np.float32 else colour
    return pixels


def grey_alpha_png(grey: np.ndarray, alpha: np.ndarray) -> bytes:
    """A grey+alpha PNG (8 or 16 bit), which OpenCV cannot write: rows unfiltered, deflated."""
    depth = 16 if grey.dtype == np.uint16 else 8
    pixels = np.dstack([grey, alpha]).astype(">u2" if depth == 16 else np.uint8)
    rows = np.concatenate([np.zeros((pixels.shape[0], 1), np.uint8), pixels.reshape(pixels.shape[0], -1).view(np.uint8)], axis=1)

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    header = struct.pack(">IIBBBBB", grey.shape[1], grey.shape[0], depth, 4, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows.tobytes(), 6)) + chunk(b"IEND", b"")


def _convert_alpha(alpha: np.ndarray, dtype, scale: float) -> np.ndarray:
    if alpha.dtype == dtype:
        return alpha
    source = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(alpha.dtype, 1.0)
    converted = alpha.astype(np.float64) / source * scale
    return (np.rint(converted) if dtype != np.float32 else converted).astype(dtype)


def write(path: str | os.PathLike, picture: Picture, bits: int | None = None) -> Path:
    """Write atomically: encode fully, write a temporary file beside ``path``, then rename it."""
    path = Path(path)
    if path.suffix.lower() not in EXTENSIONS:
        raise MixmediaError(f"{path}: unknown output format {path.suffix!r} (use .png, .jpg or .tif)")
    if not path.parent.is_dir():
        raise MixmediaError(f"{path}: the folder {path.parent} does not exist")
    data = encode(picture, path.suffix.lower(), bits)
    write_bytes_atomically(path, data)
    return path


