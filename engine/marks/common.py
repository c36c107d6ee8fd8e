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


def magnitude(gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """√(gx² + gy²) in numpy, not cv2.magnitude: OpenCV's differs by an ulp from run to run (its vector path depends on
    where the arrays lie in memory), and a seed must give the same pixels."""
    return np.sqrt(gx * gx + gy * gy)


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


def line_blur(plane: np.ndarray, length: int, direction: int) -> np.ndarray:
    """Mean along a line of ``length`` px at ``direction`` × 45° anticlockwise on screen (0 runs along x)."""
    length = max(1, int(length))
    if direction % 2 == 0:
        size = (length, 1) if direction % 4 == 0 else (1, length)
        return cv2.blur(plane, size, borderType=cv2.BORDER_REFLECT)
    diagonal = np.eye(length, dtype=np.float32) / length  # runs down-right: 135° on screen
    kernel = diagonal if direction % 4 == 3 else diagonal[::-1].copy()
    return cv2.filter2D(plane, -1, kernel, borderType=cv2.BORDER_REFLECT)


def line_blurs(plane: np.ndarray, length: int) -> list[np.ndarray]:
    """Means along lines of ``length`` px at 0°, 45°, 90° and 135° anticlockwise on screen."""
    return [line_blur(plane, length, d) for d in range(4)]


def edge_tangent(grey: np.ndarray, sigma: float) -> np.ndarray:
    """Angle in [0, π) of the edges' direction (anticlockwise on screen), from the structure tensor smoothed by ``sigma``.

    Where the image has no edges to follow, the direction falls back to the 45° diagonal.
    """
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    jxx, jyy, jxy = wide_gaussian(gx * gx, sigma), wide_gaussian(gy * gy, sigma), wide_gaussian(gx * gy, sigma)
    bias = 0.1 * float(np.median(jxx + jyy)) + 1e-6  # a weak 45° edge field everywhere
    jxx, jyy, jxy = jxx + bias, jyy + bias, jxy + bias
    gradient = 0.5 * np.arctan2(2 * jxy, jxx - jyy)  # in image coordinates, y down
    return (np.pi / 2 - gradient) % np.pi  # the tangent, anticlockwise with y up


def streaks(tangent: np.ndarray, length: float, cell: float, rng: np.random.Generator) -> np.ndarray:
    """Zero-mean bristle streaks in about [−0.5, 0.5]: fine noise smeared ``length`` px along ``tangent``.

    The direction is quantised to 0°, 45°, 90°, 135°; each pixel takes the streaks of its own direction.
    The noise has no detail finer than its cells, so it is smeared on a copy shrunk until a cell
    is 2 px, and each direction's smear is enlarged back (the cost no longer grows with ``length``).
    """
    noise = value_noise(tangent.shape, max(1.0, cell), rng) - 0.5
    factor = max(1.0, cell / 2.0)
    orientation = np.round(tangent / (np.pi / 4)).astype(np.int32) % 4
    out = np.empty_like(noise)
    for k, smeared in enumerate(line_blurs(shrink(noise, factor), max(3, int(round(length / factor)) | 1))):
        cv2.copyTo(enlarge(smeared, noise.shape), (orientation == k).view(np.uint8), out)
    return out * np.float32(2.5)


def relative_darkening(grey: np.ndarray, small: float, large: float) -> np.ndarray:
    """How much darker a blur of ``grey`` at sigma ``small`` is than one at ``large``: max(0, 1 − ratio)."""
    ratio = (gaussian(grey, small) + 1e-3) / (gaussian(grey, large) + 1e-3)
    return np.maximum(1.0 - ratio, 0.0)


#: The least darkening that :func:`black_ramp` inks fully: 5 % (photos' ramps measured here: 6–35 %),
#: so an image with no edges (a clear sky) gets no outlines from its faint ripples.
LEAST_FULL_INK = 0.05


def black_ramp(darkening: np.ndarray, black: float) -> np.ndarray:
    """``darkening`` mapped to ink in [0, 1], full ink for the top fraction ``black`` of the darkened pixels.

    The ramp is set from the data, as GEGL's photocopy and cartoon do (a quantile on a subsample),
    but never below :data:`LEAST_FULL_INK`.
    """
    sample = darkening[::2, ::2]
    sample = sample[sample > 0]
    ramp = max(float(np.quantile(sample, 1.0 - black)), LEAST_FULL_INK) if sample.size else 1.0
    return np.clip(darkening / ramp, 0.0, 1.0)


def at_scale(function, image: np.ndarray, factor: float) -> np.ndarray:
    """``function(image)`` computed on a copy shrunk by ``factor`` (> 1) and enlarged back.

    For effects defined per pixel (a 3×3 Sobel, OpenCV's sketch lines) this keeps their width a
    fixed fraction of the picture on large images; at ``factor`` ≤ 1 the full image is used.
    """
    if factor <= 1.0:
        return function(image)
    return enlarge(function(shrink(image, factor)), image.shape)


def shrink(image: np.ndarray, factor: float) -> np.ndarray:
    """``image`` shrunk by ``factor`` (area average); at ``factor`` ≤ 1 the image itself."""
    if factor <= 1.0:
        return image
    h, w = image.shape[:2]
    return cv2.resize(image, (max(1, round(w / factor)), max(1, round(h / factor))), interpolation=cv2.INTER_AREA)


def enlarge(image: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``image`` resized bilinearly to ``shape``'s height and width (the image itself if it has them)."""
    h, w = shape[:2]
    if image.shape[:2] == (h, w):
        return image
    return cv2.resize(image, (w, h), interpolation=cv2.INTER_LINEAR)


def wide_gaussian(plane: np.ndarray, sigma: float) -> np.ndarray:
    """An approximate Gaussian blur whose cost does not grow with ``sigma``, for smooth fields.

    A Gaussian's cost is O(sigma) per pixel; beyond sigma 4 the plane is blurred at a resolution
    reduced by sigma/4 and interpolated back, which a field this smooth does not notice.
    """
    factor = sigma / 4.0
    h, w = plane.shape[:2]
    if factor <= 1.0 or min(h, w) / factor < 4:
        return gaussian(plane, sigma)
    small = cv2.resize(plane, (max(1, round(w / factor)), max(1, round(h / factor))), interpolation=cv2.INTER_AREA)
    return cv2.resize(gaussian(small, 4.0), (w, h), interpolation=cv2.INTER_LINEAR)


def smooth_at_scale(function, image: np.ndarray, sigma: float) -> np.ndarray:
    """``function(small, small_sigma)`` on ``image`` shrunk so a blur of ``sigma`` px is 4 px there, enlarged back.

    For fields as smooth as a Gaussian of ``sigma`` (local colour, tone): the cost no longer grows
    with the image. Up to ``sigma`` 4 the full image is used and ``small_sigma`` is ``sigma``.
    """
    return enlarge(smooth_field_at_scale(function, image, sigma), image.shape)


def smooth_field_at_scale(function, image: np.ndarray, sigma: float) -> np.ndarray:
    """:func:`smooth_at_scale` before it is enlarged back: the field at the resolution it is made at (the image's own
    up to ``sigma`` 4), for a caller that reads it bilinearly where it needs it (no image-size array of it)."""
    factor = max(1.0, sigma / 4.0)
    if min(image.shape[:2]) / factor < 4:
        factor = 1.0
    return function(shrink(image, factor), sigma / factor)
