"""Stage 1, the detail map: how much local detail each pixel has (Brooks, Sec. 3.1)."""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import MixmediaError
from ..marks.common import luma


def detail_map(rgb: np.ndarray, levels: int = 4) -> np.ndarray:
    """Sum of the absolute Laplacian-pyramid levels of the grey image, at full size.

    Level ``i`` is ``h_i = G_i − blur(G_i)`` with ``G_{i+1} = downsample(blur(G_i))``; each
    ``|h_i|`` is brought back to full size with bicubic interpolation, so the map has no blocks.

    Parameters
    ----------
    rgb : float32 H×W×3 in [0, 1]
    levels : number of pyramid levels L (the paper: 4)

    Returns
    -------
    float32 H×W, non-negative.
    """
    if levels < 1:
        raise MixmediaError(f"detail map: levels must be at least 1, got {levels}")
    grey = luma(rgb)
    h, w = grey.shape
    total = np.zeros((h, w), np.float32)
    level = grey
    for _ in range(levels):
        if min(level.shape) < 2:
            break
        blurred = cv2.GaussianBlur(level, (5, 5), 0, borderType=cv2.BORDER_REFLECT)
        band = np.abs(level - blurred)
        if band.shape != (h, w):
            band = cv2.resize(band, (w, h), interpolation=cv2.INTER_CUBIC)
        total += band
        level = cv2.pyrDown(level) if min(level.shape) >= 4 else blurred[::2, ::2]
    return np.maximum(total, 0.0, out=total)
