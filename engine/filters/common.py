"""Small image operations shared by the filters (planar float32, OpenCV where it is fastest)."""

from __future__ import annotations

import cv2
import numpy as np

#: Rec. 601 luma weights, applied to sRGB values.
LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)


def luma(rgb: np.ndarray) -> np.ndarray:
    """H×W float32 luma of an sRGB image."""
    return cv2.transform(rgb, LUMA[None, :]).reshape(rgb.shape[:2])


def gaussian(image: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur with reflected borders; sigma in pixels (0 returns a copy)."""
    if sigma <= 0:
        return image.copy()
    return cv2.GaussianBlur(image, (0, 0), sigmaX=float(sigma), borderType=cv2.BORDER_REFLECT)


def box(image: np.ndarray, radius: int) -> np.ndarray:
    """Mean over a (2r+1)² window, O(1) per pixel."""
    k = 2 * int(radius) + 1
    return cv2.boxFilter(image, -1, (k, k), borderType=cv2.BORDER_REFLECT)


def value_noise(shape: tuple[int, int], cell: float, rng: np.random.Generator) -> np.ndarray:
    """Smooth noise in [0, 1]: uniform random values on a grid of ``cell`` px, upsampled bicubically."""
    h, w = shape
    gh, gw = max(2, int(np.ceil(h / cell)) + 2), max(2, int(np.ceil(w / cell)) + 2)
    grid = rng.random((gh, gw), dtype=np.float32)
    big = cv2.resize(grid, (int(gw * cell), int(gh * cell)), interpolation=cv2.INTER_CUBIC)
    return np.clip(big[:h, :w], 0.0, 1.0)


def edge_preserving(rgb: np.ndarray, sigma_space: float, sigma_color: float) -> np.ndarray:
    """Flatten regions, keep their edges: the domain-transform recursive filter, O(1) in ``sigma_space``.

    ``sigma_color`` is in the units of the image (0.1 merges colours closer than about a tenth of the range).
    """
    return cv2.ximgproc.dtFilter(rgb, rgb, float(max(sigma_space, 0.5)), float(sigma_color), mode=cv2.ximgproc.DTF_RF, numIters=3)


def dog_ink(grey: np.ndarray, sigma: float, *, threshold: float = 0.01, sharpness: float = 60.0) -> np.ndarray:
    """Dark-line coverage in [0, 1] from an extended difference of Gaussians (Winnemöller's XDoG).

    1 where ``grey`` is darker than its surroundings at scale ``sigma`` by more than ``threshold``,
    with a tanh ramp of steepness ``sharpness`` instead of a hard cut.
    """
    band = gaussian(grey, sigma) - gaussian(grey, 1.6 * sigma)
    return np.clip(np.tanh(sharpness * (-band - threshold)), 0.0, 1.0)


def planes(rgb: np.ndarray) -> list[np.ndarray]:
    """The three colour planes as contiguous H×W float32 arrays (numpy and OpenCV are fastest on these)."""
    return [np.ascontiguousarray(rgb[..., c]) for c in range(3)]
