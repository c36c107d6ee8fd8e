"""What flows along a link: the socket types and the level-map value."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SocketType:
    name: str
    color: tuple[float, float, float, float]  # RGBA for the node editor
    help: str


IMAGE = SocketType("image", (0.78, 0.78, 0.16, 1.0), "float32 H×W×3 sRGB image in [0, 1]")
DETAIL = SocketType("detail", (0.63, 0.63, 0.63, 1.0), "float32 H×W detail map")
LEVELS = SocketType("levels", (0.85, 0.35, 0.55, 1.0), "level map: uint8 H×W labels, 0 = lowest detail")
MASK = SocketType("mask", (0.39, 0.78, 0.78, 1.0), "bool H×W region")

SOCKET_TYPES = {t.name: t for t in (IMAGE, DETAIL, LEVELS, MASK)}


@dataclass(frozen=True)
class LevelMap:
    """A segmentation: ``labels`` in 0 … ``count`` − 1, low detail first (a face level, if any, last)."""

    labels: np.ndarray
    count: int
    face_level: int | None = None
