"""numpy ↔ ``bpy.data.images``: mixmedia works top-down in sRGB, Blender stores rows bottom-up.

Byte images hold sRGB values (÷ 255), float images scene-linear values; both are converted so
that mixmedia always sees and gives sRGB in [0, 1].
"""

from __future__ import annotations

import bpy
import numpy as np

from mixmedia.nodes.host_api import MixmediaError, check_image, linear_to_srgb, srgb_to_linear


def read_image(image: bpy.types.Image, where: str) -> np.ndarray:
    """float32 H×W×3 sRGB, top row first; raises a MixmediaError naming ``where`` for an empty or tiny image."""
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


def write_image(name: str, rgb: np.ndarray, float_buffer: bool = True) -> bpy.types.Image:
    """Write ``rgb`` (sRGB, top row first) into the image ``name``, creating or resizing it."""
    height, width = rgb.shape[:2]
    image = bpy.data.images.get(name)
    if image is None:
        image = bpy.data.images.new(name, width, height, alpha=True, float_buffer=float_buffer)
    elif tuple(image.size) != (width, height):
        image.scale(width, height)
    values = srgb_to_linear(rgb) if image.is_float else np.clip(rgb, 0.0, 1.0)
    rgba = np.ones((height, width, image.channels), np.float32)
    rgba[..., :3] = values[::-1]
    image.pixels.foreach_set(rgba.ravel())
    image.update()
    return image
