"""The texture fade of a fusion stage (:func:`.fuse.fuse`): the guidance whose marks cross-fade over a band inside
the seam, made in one compiled pass over the image (numba, two threads) from a colour offset blurred small."""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..runtime.compiled import compiled, in_bands
from .blend import seam_distance


def faded_source(base: np.ndarray, src: np.ndarray, mask: np.ndarray, fade: float, distance: np.ndarray | None = None,
                 out: np.ndarray | None = None) -> np.ndarray:
    """The guidance image of a stage whose marks cross-fade over ``fade`` px inside the seam.

    With h = base − src and its texture h − G(h) (G a Gaussian of σ = ``fade``/2: what is finer
    than the band is texture, the rest is colour), the guidance is

        src + (1 − s) · (h − G(h)),    s = smoothstep(distance from the seam / fade)

    At the seam (s = 0) that is ``base`` less its colour offset G(h), so ``base``'s marks run on
    into Ω; ``fade`` px in (s = 1) it is ``src`` itself. Outside Ω it is ``base − G(h)`` too, so
    the boundary values of the solve, base − guidance = G(h), are smooth: the membrane carries
    the colour difference only, and the colour is fused exactly as without the fade.

    The guidance goes into ``out`` if given (float32, ``base``'s shape), which may be ``src`` itself: each pixel is
    read before it is written, and the colour offset is made from both images before any pixel is. Three-channel
    float32 images take one compiled pass; others the same formula in numpy.
    """
    distance = seam_distance(mask) if distance is None else distance
    colour = smooth_difference(base, src, 0.5 * fade)
    out = np.empty(base.shape, np.float32) if out is None else out
    images = (base, src, out)
    if all(image.dtype == np.float32 and image.shape[2:] == (3,) and image.flags.c_contiguous for image in images):
        h, w = base.shape[:2]
        scales = (np.float64(colour.shape[0] / h), np.float64(colour.shape[1] / w))
        in_bands(faded_rows, 0, h, base, src, colour, *scales, np.ascontiguousarray(distance, np.float32),
                 np.float32(1.0 / fade), out)
        return out
    t = np.minimum(distance * np.float32(1.0 / fade), np.float32(1.0))[..., None]
    offset = cv2.resize(colour, base.shape[1::-1], interpolation=cv2.INTER_LINEAR).reshape(base.shape)
    np.add(src, (1.0 - t * t * (3.0 - 2.0 * t)) * (np.subtract(base, src, dtype=np.float32) - offset), out=out, dtype=np.float32)
    return out


def smooth_difference(base: np.ndarray, src: np.ndarray, sigma: float) -> np.ndarray:
    """G(base − src), G a Gaussian of ``sigma`` px approximated by two box filters of the same variance (O(1) per
    pixel at any sigma), at the resolution it is blurred at: the image's own up to sigma 4, beyond that the one where
    sigma is 2 px (a field that smooth loses nothing read bilinearly, and the work falls by the square of the factor;
    the two images are shrunk apart: an area average is linear). H'×W'×C float32.
    """
    h, w = base.shape[:2]
    factor = sigma / 2.0 if sigma > 4.0 and min(h, w) / (sigma / 2.0) >= 8 else 1.0
    if factor == 1.0:
        small = np.subtract(base, src, dtype=np.float32)
    else:
        size = (max(1, round(w / factor)), max(1, round(h / factor)))
        small = np.subtract(*(cv2.resize(image, size, interpolation=cv2.INTER_AREA) for image in (base, src)), dtype=np.float32)
    box = max(1, int(round(math.sqrt(6.0 * (sigma / factor) ** 2 + 1.0)))) | 1
    blurred = cv2.blur(cv2.blur(small, (box, box), borderType=cv2.BORDER_REFLECT), (box, box), borderType=cv2.BORDER_REFLECT)
    return blurred.reshape(blurred.shape[:2] + base.shape[2:])  # OpenCV drops a single channel's axis


@compiled
def _taps(position, size):
    """The lower and upper pixels and the upper one's weight of a bilinear read at ``position`` (pixel centres at
    integers) along a side of ``size`` pixels, the edge pixels held beyond the outer centres, as cv2.resize does."""
    lower = int(np.floor(position))
    weight = np.float32(0.0) if position < 0 else np.float32(position - lower)
    lower = min(max(lower, 0), size - 1)
    return lower, min(lower + 1, size - 1), weight


@compiled
def faded_rows(base, src, colour, scale_y, scale_x, distance, inverse_fade, out, first, last):
    """Rows first..last−1 of :func:`faded_source`: out = src + (1 − smoothstep(distance / fade)) · (base − src − G),
    G the colour offset ``colour`` enlarged bilinearly by 1/scale."""
    one, two, three = np.float32(1.0), np.float32(2.0), np.float32(3.0)
    fh, fw = colour.shape[:2]
    for y in range(first, last):
        top, bottom, down = _taps((y + 0.5) * scale_y - 0.5, fh)
        for x in range(base.shape[1]):
            left, right, across = _taps((x + 0.5) * scale_x - 0.5, fw)
            t = min(distance[y, x] * inverse_fade, one)
            keep_base = one - t * t * (three - two * t)
            for c in range(3):
                on_left = colour[top, left, c] * (one - down) + colour[bottom, left, c] * down
                on_right = colour[top, right, c] * (one - down) + colour[bottom, right, c] * down
                offset = on_left * (one - across) + on_right * across
                source = src[y, x, c]
                out[y, x, c] = source + keep_base * (base[y, x, c] - source - offset)
