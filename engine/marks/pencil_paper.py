"""The paper a pencil draws on: its tooth, which a stroke catches only on the ridges."""

from __future__ import annotations

import cv2
import numpy as np



def paper_tooth(shape: tuple[int, int], width: float, grain: float, rng) -> np.ndarray:
    """How much graphite the paper takes at each pixel, in [1 − grain, 1]: its tooth at two scales around a stroke's width."""
    tooth = _noise(shape, max(1.0, 0.5 * width), rng)  # in place from here: 1 − grain·clip(1.4·(0.6·fine + 0.4·coarse) − 0.2)
    tooth *= 0.6
    coarse = _noise(shape, max(1.0, 2.0 * width), rng)
    coarse *= 0.4
    tooth += coarse
    del coarse
    tooth *= 1.4
    tooth -= 0.2
    np.clip(tooth, 0.0, 1.0, out=tooth)
    tooth *= grain
    return np.subtract(1.0, tooth, dtype=np.float32)


def skip_paper_tooth(shape: tuple[int, int], width: float, rng) -> None:
    """Move ``rng`` on as :func:`paper_tooth` does, drawing only its random numbers."""
    for cell in (max(1.0, 0.5 * width), max(1.0, 2.0 * width)):
        rng.random(_grid_shape(shape, cell), dtype=np.float32)


def _grid_shape(shape: tuple[int, int], cell: float) -> tuple[int, int]:
    """The random grid of :func:`.common.value_noise` with cells of ``cell`` px over ``shape``."""
    h, w = shape
    return max(2, int(np.ceil(h / cell)) + 2), max(2, int(np.ceil(w / cell)) + 2)


def _noise(shape: tuple[int, int], cell: float, rng) -> np.ndarray:
    """:func:`.common.value_noise`, the same numbers from the same stream, as a view of the enlarged grid clipped in
    place (no second image-size plane)."""
    h, w = shape
    gh, gw = _grid_shape(shape, cell)
    grid = rng.random((gh, gw), dtype=np.float32)
    big = cv2.resize(grid, (int(gw * cell), int(gh * cell)), interpolation=cv2.INTER_CUBIC)[:h, :w]
    return np.clip(big, 0.0, 1.0, out=big)
