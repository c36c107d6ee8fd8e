"""Impressionist: the photo repainted with many overlapping oriented brush strokes of its own colours.

After GIMPressionist (brush ~20 px, density, relief 12 %), written from its description, with the
strokes following the image's edges. No loop over strokes: every stroke is a flat brush
mark, a ``brush_length`` × ``brush_width`` rectangle with a random, unique priority. Per
orientation bin (8 over 180°) the priorities of that bin's strokes are dilated along the bin's
direction, then across it (each in O(log n) shifted maxima); the maximum over bins is the top
stroke at every pixel. Each stroke carries the colour under its centre; a bristle relief along
its direction and a darker rim where strokes overlap give them body.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param, seed_param
from .common import edge_tangent, gaussian, luma, shrink, streaks
from .registry import register

ORIENTATIONS = 8


@register(
    "impressionist",
    label="Impressionist",
    help="Overlapping oriented brush strokes of the photo's colours following its forms, with a paint relief.",
    params=[
        Param("brush_length", "float", 30.0, "length of a stroke", min=2.0, max=400.0, length=True),
        Param("brush_width", "float", 8.0, "width of a stroke", min=1.0, max=200.0, length=True),
        Param("density", "float", 2.0, "how many strokes cover each point on average", min=0.5, max=8.0),
        Param("relief", "float", 0.12, "strength of the paint relief", min=0.0, max=1.0),
        seed_param("random seed of the stroke layout and order"),
    ],
)
def impressionist(rgb, *, brush_length, brush_width, density, relief, seed):
    rng = np.random.default_rng(seed)
    shape = rgb.shape[:2]
    ys, xs = stroke_centres(shape, np.sqrt(brush_length * brush_width / density), rng)
    tangent = directions_at(luma(rgb), ys, xs, brush_length, brush_width)
    angles = (tangent + rng.normal(0.0, 0.12, ys.size)) % np.pi
    bins = np.round(angles / (np.pi / ORIENTATIONS)).astype(np.int64) % ORIENTATIONS
    top = top_stroke(shape, ys, xs, bins, brush_length, brush_width, rng)
    painted = colours_at(rgb, ys, xs, brush_width / 3)[top]
    if relief > 0:
        stroke_angle = np.concatenate(([np.pi / 4], bins * (np.pi / ORIENTATIONS))).astype(np.float32)[top]
        body = streaks(stroke_angle, brush_length / 2, brush_width / 4, rng) - 0.5 * rims(top, brush_width)
        painted *= 1.0 + relief * body[..., None]
    return painted


def stroke_centres(shape, spacing: float, rng):
    """One random point in every ``spacing``² square: row and column arrays."""
    h, w = shape
    rows, cols = int(np.ceil(h / spacing)), int(np.ceil(w / spacing))
    ys = (np.arange(rows)[:, None] + rng.random((rows, cols))) * spacing
    xs = (np.arange(cols)[None, :] + rng.random((rows, cols))) * spacing
    return np.minimum(ys.astype(np.int64), h - 1).ravel(), np.minimum(xs.astype(np.int64), w - 1).ravel()


def directions_at(grey: np.ndarray, ys, xs, length: float, width: float) -> np.ndarray:
    """The edges' direction at the stroke centres, in the photo blurred by half a brush width.

    That blur leaves no detail finer than it, so a large image is worked out on a copy shrunk
    until the blur is 4 px.
    """
    factor = shrink_factor(grey.shape, width / 2)
    small = gaussian(shrink(grey, factor), width / 2 / factor)
    return at_points(edge_tangent(small, length / 2 / factor), ys, xs, grey.shape)


def colours_at(rgb: np.ndarray, ys, xs, sigma: float) -> np.ndarray:
    """(1 + n)×3 float32: the photo's mean colour, then its colour blurred by ``sigma`` at each stroke centre."""
    factor = shrink_factor(rgb.shape, sigma)
    small = gaussian(shrink(rgb, factor), sigma / factor)
    mean = small.reshape(-1, 3).mean(axis=0)
    return np.concatenate((mean[None, :], at_points(small, ys, xs, rgb.shape)))


def shrink_factor(shape, sigma: float) -> float:
    """How much an image can be shrunk before a blur of ``sigma`` px: until the blur is 4 px, but not below 16 px."""
    return max(1.0, min(sigma / 4.0, min(shape[:2]) / 16.0))


def at_points(small: np.ndarray, ys, xs, shape) -> np.ndarray:
    """The pixels of ``small`` (an image of ``shape`` shrunk) nearest to the points ``ys, xs`` of the full image."""
    rows = np.minimum(ys * small.shape[0] // shape[0], small.shape[0] - 1)
    cols = np.minimum(xs * small.shape[1] // shape[1], small.shape[1] - 1)
    return small[rows, cols]


def top_stroke(shape, ys, xs, bins, length: float, width: float, rng) -> np.ndarray:
    """Int H×W: 1 + the index of the stroke on top at every pixel (0 where none reaches)."""
    order = rng.permutation(ys.size).astype(priority_type(ys.size)) + 1  # unique priorities
    top = np.zeros(shape, order.dtype)
    for b in range(ORIENTATIONS):
        theta = b * np.pi / ORIENTATIONS
        step = np.array([-np.sin(theta), np.cos(theta)])  # (dy, dx) of one pixel along the stroke
        across = np.array([step[1], -step[0]])
        corner = step * length / 2 + across * width / 2  # strokes are drawn from this corner
        chosen = bins == b
        start_y = np.clip(np.round(ys[chosen] - corner[0]), 0, shape[0] - 1).astype(np.int64)
        start_x = np.clip(np.round(xs[chosen] - corner[1]), 0, shape[1] - 1).astype(np.int64)
        seeds = np.zeros(shape, order.dtype)
        seeds[start_y, start_x] = order[chosen]
        line = four_connected(dilate_along(seeds, step, int(round(length))), step)
        stroke = dilate_along(line, across, max(1, int(round(width))))
        np.maximum(top, stroke, out=top)
    top = np.where(top == 0, cv2.dilate(top, np.ones((3, 3), np.uint8), iterations=3), top)  # close rare gaps
    by_priority = np.zeros(ys.size + 1, np.int64)
    by_priority[order.astype(np.int64)] = np.arange(1, ys.size + 1)
    return by_priority[top.astype(np.int64)]


def priority_type(strokes: int):
    """uint16 when the priorities fit (its maxima are several times faster than float32's), else float32 (exact below 2**24)."""
    return np.uint16 if strokes < 2**16 else np.float32


def dilate_along(plane: np.ndarray, step, length: int) -> np.ndarray:
    """Max over shifts 0..length−1 of ``plane`` along ``step`` (a unit (dy, dx)), in O(log length) shifted maxima."""
    out = plane.copy()
    covered = 1
    while covered < length:
        s = min(covered, length - covered)
        shift_max(out, int(round(s * step[0])), int(round(s * step[1])))
        covered += s
    return out


def four_connected(lines: np.ndarray, step) -> np.ndarray:
    """Slanted lines thickened by one pixel sideways (in place), so each is 4-connected.

    A line drawn by shifts along a slanted ``step`` is a chain of diagonal steps; thickening it
    across by shifts again would leave a hole at every diagonal step — a checkerboard of two strokes.
    """
    if abs(step[0]) > 1e-6 and abs(step[1]) > 1e-6:
        shift_max(lines, 0, 1 if step[1] > 0 else -1)
    return lines


def shift_max(plane: np.ndarray, dy: int, dx: int) -> None:
    """In place: plane = max(plane, plane shifted by (dy, dx)), zero coming in from outside."""
    h, w = plane.shape
    if abs(dy) >= h or abs(dx) >= w:
        return
    source = plane[max(0, -dy) : h - max(0, dy), max(0, -dx) : w - max(0, dx)].copy()
    target = plane[max(0, dy) : h - max(0, -dy), max(0, dx) : w - max(0, -dx)]
    np.maximum(target, source, out=target)


def rims(top: np.ndarray, width: float) -> np.ndarray:
    """1 along the borders where one stroke overlaps another, softened over a fraction of the brush width."""
    labels = top.astype(np.float32)
    border = (cv2.dilate(labels, np.ones((3, 3), np.uint8)) != labels).astype(np.float32)
    return gaussian(border, max(0.5, width / 8))
