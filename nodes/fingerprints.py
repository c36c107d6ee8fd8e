"""Fingerprints of what a graph reads from outside itself (the bound photo, painted images), for the executor's cache."""

from __future__ import annotations

import numpy as np
import xxhash


def image_key(rgb: np.ndarray) -> str:
    """Cache fingerprint of an in-memory image: its shape, type and a 128-bit XXH3 of its pixels.

    Not a cryptographic hash: it only has to notice that a photo or a painting changed. XXH3 runs at
    about memory speed, faster than CRC-32, so hashing the photo on every run stays out of the way of
    an interactive slider.
    """
    pixels = np.ascontiguousarray(rgb)
    return f"{pixels.shape}:{pixels.dtype}:{xxhash.xxh3_128_hexdigest(pixels.data)}"
