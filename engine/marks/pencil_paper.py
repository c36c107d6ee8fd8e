"""The paper a pencil draws on: its tooth, which a stroke catches only on the ridges."""

from __future__ import annotations

import numpy as np

from .common import value_noise


def paper_tooth(shape: tuple[int, int], width: float, grain: float, rng) -> np.ndarray:
    """How much graphite the paper takes at each pixel, in [1 − grain, 1]: its tooth at two scales around a stroke's width."""
    tooth = value_noise(shape, max(1.0, 0.5 * width), rng)  # in place from here: 1 − grain·clip(1.4·(0.6·fine + 0.4·coarse) − 0.2)
    tooth *= 0.6
    coarse = value_noise(shape, max(1.0, 2.0 * width), rng)
    coarse *= 0.4
    tooth += coarse
    del coarse
    tooth *= 1.4
    tooth -= 0.2
    np.clip(tooth, 0.0, 1.0, out=tooth)
    tooth *= grain
    return np.subtract(1.0, tooth, out=tooth, dtype=np.float32)

