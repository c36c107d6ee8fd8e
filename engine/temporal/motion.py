"""Motion between frames: OpenCV's DIS optical flow on the grey frames, warping by it, where it is trusted, and Lai et
al.'s warping error; and the camera moves the tests and benchmarks make clips with."""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import cv2
import numpy as np

from ..errors import MixmediaError
from ..runtime.compiled import at_once


def grey8(rgb: np.ndarray) -> np.ndarray:
    """uint8 H×W luma of a float RGB image in [0, 1] (what DIS flow takes)."""
    grey = rgb @ np.array([0.299, 0.587, 0.114], np.float32) if rgb.ndim == 3 else rgb
    return np.clip(grey * 255 + 0.5, 0, 255).astype(np.uint8)


def optical_flow(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """float32 H×W×2 DIS flow (medium preset, full size) from ``first`` to ``second`` (float RGB images of one size):
    the flow :func:`warping_error` judges by."""
    if first.shape[:2] != second.shape[:2]:
        raise MixmediaError(f"optical flow: frames of different sizes ({first.shape[1]}×{first.shape[0]} and "
                            f"{second.shape[1]}×{second.shape[0]})")
    return dis_flow(grey8(first), grey8(second))


def dis_flow(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """float32 H×W×2 DIS flow (medium preset) between two uint8 grey images of one size."""
    return cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM).calc(first, second, None)


def flow_copy(rgb: np.ndarray, max_side: int | None = None) -> np.ndarray:
    """uint8 grey copy of a float RGB image with its long side at most ``max_side`` (area-averaged): what flow is
    computed on. A sequence makes one per frame and keeps it for the next frame's pair."""
    grey = grey8(rgb)
    h, w = grey.shape
    scale = min(1.0, max_side / max(h, w)) if max_side else 1.0
    if scale == 1.0:
        return grey
    return cv2.resize(grey, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)


def upscaled(flow: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """A flow computed on small copies, resized (bilinear) and scaled to frames of ``shape`` (h, w)."""
    h, w = shape
    if flow.shape[:2] == (h, w):
        return flow
    small_h, small_w = flow.shape[:2]
    flow = cv2.resize(flow, (w, h), interpolation=cv2.INTER_LINEAR)
    flow *= np.float32([w / small_w, h / small_h])
    return flow


def motion(previous: np.ndarray, current: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(back flow, trusted) of a sequence's frame ``shape`` (h, w) from its :func:`flow_copy` and the last frame's.

    The back flow runs from this frame to the last (what :class:`.layers.AnchoredLayers` and :func:`.levels.carry_forward`
    follow). Both flows and the forward–backward check are made on the small copies; only the back flow and
    the bool mask of where it is trusted are scaled up to the frame; the two flows are made at once, on two
    threads (:func:`..runtime.compiled.at_once`). Both flows take DIS's medium preset:
    with the fast one, for either flow, more pixels are marked untrusted or followed less well, and the
    marks flicker more (on 6 frames of bench/video.py's pan at 1 MP, E_warp rose from 1.15× the input's to
    1.23× with a fast forward flow, and to 1.47× with both fast on copies of 576 px).
    """
    back, forward = at_once(lambda: dis_flow(current, previous), lambda: dis_flow(previous, current))
    keep = trusted(back, forward, scale=current.shape[1] / shape[1])
    keep = cv2.resize(keep.view(np.uint8), (shape[1], shape[0]), interpolation=cv2.INTER_NEAREST).view(bool)
    return upscaled(back, shape), keep


@lru_cache(maxsize=4)
def pixel_grid(h: int, w: int) -> np.ndarray:
    """float32 H×W×2, read-only: each pixel's own (x, y), the identity map a flow is added to (made once per size:
    at 1 MP a meshgrid costs about as much as the remap it feeds)."""
    grid = np.dstack(np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32)))
    grid.flags.writeable = False
    return grid


INTERPOLATIONS = {"nearest": cv2.INTER_NEAREST, "linear": cv2.INTER_LINEAR, "cubic": cv2.INTER_CUBIC}


def warp(image: np.ndarray, flow: np.ndarray, interpolation: str = "linear") -> np.ndarray:
    """``image`` sampled at x + flow(x): the second frame of a flow lined up with the first.

    ``interpolation`` is one of :data:`INTERPOLATIONS`: "nearest" for level maps, "cubic" for a painting
    carried on (it keeps the marks' contrast). Pixels that land outside repeat the border.
    """
    return cv2.remap(image, pixel_grid(*flow.shape[:2]) + flow, None, INTERPOLATIONS[interpolation],
                     borderMode=cv2.BORDER_REPLICATE)


def trusted(forward: np.ndarray, backward: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """bool H×W: where ``forward`` (first → second) is confirmed by ``backward`` (second → first).

    Ruder et al.'s test: |w + ŵ|² ≤ 0.01 (|w|² + |ŵ|²) + 0.5, with ŵ the backward flow at x + w(x);
    pixels whose flow leaves the frame are not trusted either. ``scale`` is the flows' size over the
    frames' (flows made on small copies): the 0.5 px² stays 0.5 of the frames' pixels.
    """
    h, w = forward.shape[:2]
    points = pixel_grid(h, w) + forward
    returned = cv2.remap(backward, points, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    squared = lambda flow: flow[..., 0] ** 2 + flow[..., 1] ** 2
    error = squared(forward + returned)
    bound = 0.01 * (squared(forward) + squared(returned)) + 0.5 * scale ** 2
    inside = (points[..., 0] >= 0) & (points[..., 0] <= w - 1) & (points[..., 1] >= 0) & (points[..., 1] <= h - 1)
    return (error <= bound) & inside


def warping_error(outputs: Sequence[np.ndarray], inputs: Sequence[np.ndarray]) -> float:
    """Lai et al.'s E_warp: the mean over frame pairs of Σ M (warp(O_t) − O_{t−1})² / Σ M.

    The flow and the mask M (trusted pixels, :func:`trusted`) come from the *input* frames, so the
    outputs are judged by how the scene moved; the inputs' own E_warp is the floor.
    """
    if len(outputs) != len(inputs) or len(inputs) < 2:
        raise MixmediaError(f"warping error: needs as many outputs as inputs, at least 2 (got {len(outputs)} and {len(inputs)})")
    errors = []
    for t in range(1, len(inputs)):
        forward = optical_flow(inputs[t - 1], inputs[t])
        mask = trusted(forward, optical_flow(inputs[t], inputs[t - 1]))
        if not mask.any():
            continue
        difference = ((warp(outputs[t], forward) - outputs[t - 1]) ** 2).sum(axis=2) if outputs[t].ndim == 3 else \
            (warp(outputs[t], forward) - outputs[t - 1]) ** 2
        errors.append(float(difference[mask].sum() / mask.sum()))
    if not errors:
        raise MixmediaError("warping error: no pixel of any frame pair has a trusted flow")
    return float(np.mean(errors))


def sample_at(image: np.ndarray, points: np.ndarray, interpolation: str = "cubic") -> np.ndarray:
    """``image`` sampled at N (x, y) ``points`` with one of :data:`INTERPOLATIONS` (bicubic: a painting resampled keeps
    its contrast): N values (N × channels for a colour image)."""
    width = 1024  # remap takes maps of fewer than 2^15 rows and columns: the points go in rows of this many
    padded = np.zeros((-(-len(points) // width) * width, 2), np.float32)
    padded[:len(points)] = points
    padded = padded.reshape(-1, width, 2)
    sampled = cv2.remap(image, padded[..., 0], padded[..., 1], INTERPOLATIONS[interpolation], borderMode=cv2.BORDER_REPLICATE)
    return sampled.reshape(-1, *image.shape[2:])[:len(points)]


def camera_move(photo: np.ndarray, frames: int, size: tuple[int, int], pan: tuple[float, float] = (3.5, 1.5),
                zoom: float = 0.005) -> list[np.ndarray]:
    """A synthetic camera move over a still: ``frames`` views of ``size`` (w, h) panning by ``pan`` px and zooming
    in by ``zoom`` per frame from the top-left of ``photo`` (bilinear; sub-pixel steps), for tests and benchmarks."""
    width, height = size
    views = []
    for t in range(frames):
        view = cv2.warpAffine(photo, camera_matrix(t, pan, zoom), (width, height), flags=cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_REFLECT)
        views.append(np.clip(view, 0, 1).astype(np.float32))
    return views


def camera_matrix(t: int, pan: tuple[float, float], zoom: float) -> np.ndarray:
    """The 2×3 affine map from ``photo`` (and from frame 0) to frame ``t`` of :func:`camera_move`."""
    scale = 1 + zoom * t
    return np.array([[scale, 0, -pan[0] * t * scale], [0, scale, -pan[1] * t * scale]], np.float32)
