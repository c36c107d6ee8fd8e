"""Any socket value as a picture: what the stages folder, the CLI and Blender's view toggle show."""

from __future__ import annotations

import cv2
import numpy as np

from .sockets import DETAIL, IMAGE, LEVELS, MASK, LevelMap, SocketType

#: One colour per level, low detail first (blue, green, yellow, orange, red, purple, …); the face level is pink.
LEVEL_COLORS = np.array([
    [0.20, 0.35, 0.80], [0.25, 0.70, 0.35], [0.95, 0.85, 0.25], [0.95, 0.55, 0.15],
    [0.85, 0.20, 0.20], [0.55, 0.25, 0.70], [0.40, 0.80, 0.85], [0.55, 0.40, 0.25],
], np.float32)
FACE_COLOR = np.array([1.0, 0.55, 0.75], np.float32)


def level_palette(count: int, face_level: int | None = None) -> np.ndarray:
    palette = LEVEL_COLORS[np.arange(count) % len(LEVEL_COLORS)].copy()
    if face_level is not None:
        palette[face_level] = FACE_COLOR
    return palette


def to_picture(socket_type: SocketType, value) -> np.ndarray:
    """float32 H×W×3 in [0, 1] showing ``value``."""
    if socket_type == IMAGE:
        return np.clip(value, 0.0, 1.0).astype(np.float32)
    if socket_type == DETAIL:
        top = float(np.percentile(value, 99)) or 1.0
        grey = np.clip(value / top, 0.0, 1.0).astype(np.float32)
        return np.repeat(grey[..., None], 3, axis=2)
    if socket_type == LEVELS:
        levels: LevelMap = value
        return level_palette(max(levels.count, int(levels.labels.max()) + 1), levels.face_level)[levels.labels]
    if socket_type == MASK:
        return np.repeat(value[..., None].astype(np.float32), 3, axis=2)
    raise TypeError(f"no picture for socket type {socket_type.name}")


def fitted_size(shape: tuple[int, ...], long_side: int, smallest: int = 1) -> tuple[int, int]:
    """(width, height) — cv2's order — of an image of ``shape`` (H, W, …) made at most ``long_side`` pixels on its longer
    side, never larger than it is, each side at least ``smallest`` pixels."""
    height, width = shape[:2]
    scale = min(1.0, long_side / max(height, width))
    return max(smallest, round(width * scale)), max(smallest, round(height * scale))


def thumbnail(socket_type: SocketType | None, value, size: int) -> np.ndarray:
    """:func:`to_picture` of ``value`` at most ``size`` pixels on its longer side: a node's preview.

    The value is made small first (area-averaged; a level map by its nearest labels), so a preview
    costs a downscale of the full-size result and the rest works on the small picture.
    ``socket_type`` None: ``value`` is already a picture (the Output node's result).
    """
    labels = value.labels if socket_type == LEVELS else value
    shape = fitted_size(labels.shape, size)
    if socket_type == LEVELS:
        small = LevelMap(cv2.resize(labels, shape, interpolation=cv2.INTER_NEAREST), value.count, value.face_level)
        return to_picture(LEVELS, small)
    array = value.astype(np.float32) if socket_type == MASK else value
    small = cv2.resize(array, shape, interpolation=cv2.INTER_AREA)
    return to_picture(socket_type or IMAGE, small)  # a mask's small picture keeps the grey of its mixed pixels
