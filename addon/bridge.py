"""numpy ↔ ``bpy.data.images``: mixmedia works top-down in sRGB, Blender stores rows bottom-up.

Byte images hold sRGB values (÷ 255), float images scene-linear values; both are converted so
that mixmedia always sees and gives sRGB in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import bpy
import numpy as np

from mixmedia.nodes.host_api import MixmediaError, check_image, linear_to_srgb, srgb_to_linear
from mixmedia.nodes.proxy import grow


#: (the image's memory address, what says its pixels are its file's) -> its pixels, for the photo read at every edit
_read: dict[int, tuple[tuple, np.ndarray]] = {}


def read_image(image: bpy.types.Image, where: str) -> np.ndarray:
    """float32 H×W×3 sRGB, top row first; raises a MixmediaError naming ``where`` for an empty or tiny image.

    An image whose pixels are its file's, untouched (not dirty), is read once until it or its file changes: auto update
    reads the photo again at every edit. The array is shared: never write into it."""
    stamp = file_stamp(image)
    kept = _read.get(image.as_pointer())
    if stamp is not None and kept is not None and kept[0] == stamp:
        return kept[1]
    rgb = read_pixels(image, where)
    if stamp is not None:
        rgb.flags.writeable = False
        _read.clear()
        _read[image.as_pointer()] = (stamp, rgb)
    return rgb


def file_stamp(image: bpy.types.Image) -> tuple | None:
    """What says the pixels of ``image`` are those of its file as it is now, or None (generated, packed, painted)."""
    if image.source != "FILE" or image.is_dirty or image.packed_file is not None or not image.filepath:
        return None
    try:
        stat = Path(bpy.path.abspath(image.filepath, library=image.library)).stat()
    except OSError:
        return None
    return image.name, image.filepath, tuple(image.size), image.is_float, image.colorspace_settings.name, stat.st_size, stat.st_mtime_ns


def read_pixels(image: bpy.types.Image, where: str) -> np.ndarray:
    width, height = image.size
    if width == 0 or height == 0:
        raise MixmediaError(f"{where}: image {image.name!r} has no pixels (is its file missing?)")
    channels = image.channels
    flat = np.empty(width * height * channels, np.float32)
    image.pixels.foreach_get(flat)
    rgba = flat.reshape(height, width, channels)[::-1]
    rgb = rgba[..., :3] if channels >= 3 else np.repeat(rgba[..., :1], 3, axis=2)
    where = f"{where}: image {image.name!r}"
    if image.is_float:
        check_image(rgb, where)  # before the conversion's clip to [0, 1] hides an infinite value
        return linear_to_srgb(rgb)
    return check_image(np.ascontiguousarray(byte_values(rgb), np.float32), where)


def byte_values(rgb: np.ndarray) -> np.ndarray:
    """A byte image's values exactly as k / 255, as the engine reads the file: Blender versions divide by 255 with different
    rounding (4.2 is off by up to 6e-8), and a filter that picks among neighbours (oil's) can turn that into 1e-3."""
    return np.round(rgb * 255.0) / np.float32(255.0)


@dataclass(frozen=True)
class Pixels:
    """An image's pixels as Blender stores them (rows bottom-up, linear in a float image), made ready on any thread by
    :func:`blender_pixels` so that Blender's thread only hands them over (:func:`write_image`)."""

    flat: np.ndarray  # float32, height × width × channels
    width: int
    height: int
    is_float: bool
    channels: int


def blender_pixels(rgb: np.ndarray, is_float: bool = True, channels: int = 4) -> Pixels:
    """``rgb`` (sRGB, top row first) as an image of that kind stores it. Numpy only: any thread."""
    height, width = rgb.shape[:2]
    values = srgb_to_linear(rgb) if is_float else np.clip(rgb, 0.0, 1.0)
    rgba = np.ones((height, width, channels), np.float32)
    rgba[..., :3] = values[::-1]
    return Pixels(rgba.ravel(), width, height, is_float, channels)


def grown(pixels: Pixels, width: int, height: int) -> Pixels:
    """``pixels`` made ``width`` × ``height``, bilinearly (a quick look at a reduced size, shown at full size)."""
    rows = grow(pixels.flat.reshape(pixels.height, pixels.width, pixels.channels), (height, width))
    return replace(pixels, flat=rows.reshape(-1), width=width, height=height)


def image_kind(name: str, float_buffer: bool = True) -> tuple[bool, int]:
    """(is_float, channels) of the image ``name``, as :func:`write_image` will find or make it."""
    image = bpy.data.images.get(name)
    return (image.is_float, image.channels) if image is not None else (float_buffer, 4)


def write_image(name: str, rgb: np.ndarray, float_buffer: bool = True, ready: Pixels | None = None) -> bpy.types.Image:
    """Write ``rgb`` (sRGB, top row first) into the image ``name``, creating or resizing it; ``ready``: its pixels
    made ready already (:func:`blender_pixels`), used if the image is still of their kind."""
    height, width = rgb.shape[:2]
    image = bpy.data.images.get(name)
    if image is None:
        image = bpy.data.images.new(name, width, height, alpha=True, float_buffer=float_buffer)
    elif tuple(image.size) != (width, height):
        image.scale(width, height)
    if ready is None or (ready.width, ready.height, ready.is_float, ready.channels) != (width, height, image.is_float, image.channels):
        ready = blender_pixels(rgb, image.is_float, image.channels)
    return write_pixels(name, ready)


def write_pixels(name: str, ready: Pixels) -> bpy.types.Image | None:
    """Hand ``ready`` pixels to the image ``name`` (made or resized to fit them); None, writing nothing, if the image
    is of another kind now (float or bytes, channels) than they were made for."""
    image = bpy.data.images.get(name)
    if image is None:
        image = bpy.data.images.new(name, ready.width, ready.height, alpha=True, float_buffer=ready.is_float)
    if (image.is_float, image.channels) != (ready.is_float, ready.channels):
        return None
    if tuple(image.size) != (ready.width, ready.height):
        image.scale(ready.width, ready.height)
    image.pixels.foreach_set(ready.flat)
    image.update()
    return image
