"""Edge tangent flow and line integral convolution: marks that run along the form.

The flow is the direction in which the image does *not* change — along edges and isophotes — at
every pixel, smooth enough for a pen or a brush to follow. Kang, Lee and Chui ("Coherent line
drawing", 2007) build it by iterating a bilateral filter over the gradient's tangents; the same
field comes, in one pass, from the minor eigenvector of the smoothed structure tensor (the form
Kyprianidis and Döllner use for their flow-based filters), which is what :func:`edge_tangent_flow`
computes. Where the image has no edge to follow (a clear sky) a weak prior direction takes over,
so the field is defined everywhere.

:func:`line_integral_convolution` (Cabral and Leedom, 1993) averages a field along each pixel's
streamline of the flow: smoothing noise along it gives streaks, smoothing sparse dots gives
separate strokes with ends, smoothing an edge response gives coherent lines (Kang's flow-based DoG).

Everything here is image-agnostic (H×W float32 planes in, out) for any medium that wants marks to
follow the form: pencil hatching, brush strokes, flow-guided smoothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..runtime.compiled import at_once, compiled, in_bands
from .common import gaussian, wide_gaussian


@dataclass(frozen=True)
class Flow:
    """A unit tangent field (x right, y down, in pixels) and how clearly the image defines it.

    ``coherence`` in [0, 1] is ((λ1 − λ2)/(λ1 + λ2))² of the structure tensor: 1 on a clean edge,
    0 where the direction is only the prior.
    """

    tx: np.ndarray
    ty: np.ndarray
    coherence: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.tx.shape

    def turned(self, angle: np.ndarray | float) -> "Flow":
        """The field turned by ``angle`` radians (a plane or a constant), anticlockwise on screen."""
        cos, sin = np.cos(angle).astype(np.float32), np.sin(angle).astype(np.float32)
        # anticlockwise on screen is clockwise in (x right, y down) coordinates
        return Flow(self.tx * cos + self.ty * sin, self.ty * cos - self.tx * sin, self.coherence)

    def angle(self) -> np.ndarray:
        """The direction in [0, π), anticlockwise on screen from the x axis."""
        return np.arctan2(-self.ty, self.tx) % np.pi


def edge_tangent_flow(grey: np.ndarray, sigma: float, *, prior_angle: float = 45.0, prior: float = 0.05) -> Flow:
    """The edge tangent flow of ``grey`` at the scale ``sigma`` px (how far the direction is averaged).

    The structure tensor is built from Sobel gradients of ``grey`` lightly presmoothed and averaged
    with a Gaussian of ``sigma``; its minor eigenvector is the tangent. A tensor of a plain edge at
    ``prior_angle`` degrees (anticlockwise on screen), ``prior`` times the photo's mean tensor
    strength (the mean, not the median, so that the noise of a photo mostly of clear sky does not
    steer), is added everywhere: where the photo has no edges the flow runs at that angle,
    elsewhere the photo wins.
    """
    smooth = gaussian(grey, 1.0)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
    del smooth
    jxx, jyy, jxy = (wide_gaussian(g, sigma) for g in (gx * gx, gy * gy, gx * gy))
    del gx, gy
    strength = float(np.mean(jxx[::2, ::2] + jyy[::2, ::2])) + 1e-6
    theta = np.deg2rad(prior_angle)
    nx, ny = np.sin(theta), np.cos(theta)  # the prior edge's normal, (x right, y down)
    jxx += prior * strength * nx * nx
    jyy += prior * strength * ny * ny
    jxy += prior * strength * nx * ny
    return tensor_flow(jxx, jyy, jxy)


def tensor_flow(jxx: np.ndarray, jyy: np.ndarray, jxy: np.ndarray) -> Flow:
    """The flow of a structure tensor (float32 planes, used up: the flow is worked out in them, in place): its minor
    eigenvector, and its coherence (half gap / (trace / 2 + 1e-12))²."""
    coherence = half_gap(jxx, jyy, jxy)
    mean = half_trace(jxx, jyy)
    mean += 1e-12
    coherence /= mean
    np.square(coherence, out=coherence)
    del mean
    normal = np.multiply(2, jxy, dtype=np.float32)  # 0.5 · atan2(2 jxy, jxx − jyy): the gradient's direction
    np.arctan2(normal, np.subtract(jxx, jyy, out=jxx), out=normal)
    normal *= 0.5
    tangent_x = np.sin(normal)
    np.negative(tangent_x, out=tangent_x)
    return Flow(tangent_x, np.cos(normal, out=normal), coherence)


def half_trace(jxx: np.ndarray, jyy: np.ndarray) -> np.ndarray:
    """0.5 · (jxx + jyy), a new plane."""
    half = jxx + jyy
    half *= 0.5
    return half


def half_gap(jxx: np.ndarray, jyy: np.ndarray, jxy: np.ndarray) -> np.ndarray:
    """√(0.25 · (jxx − jyy)² + jxy²), half the gap between a structure tensor's eigenvalues, a new plane."""
    gap = jxx - jyy
    np.square(gap, out=gap)
    gap *= 0.25
    gap += jxy * jxy
    return np.sqrt(gap, out=gap)


def hann_weights(length: float, step: float = 1.0) -> np.ndarray:
    """Weights of a Hann window ``length`` px long at ``step``-px steps, from the centre outwards."""
    half = max(1, int(round(length / (2 * step))))
    return (0.5 + 0.5 * np.cos(np.pi * np.arange(half + 1) / (half + 1))).astype(np.float32)


def line_integral_convolution(field: np.ndarray, flow: Flow, weights: np.ndarray, step: float = 1.0) -> np.ndarray:
    """``field`` averaged along each pixel's streamline of ``flow`` with symmetric ``weights``.

    ``weights[k]`` weighs the samples k steps of ``step`` px along the streamline on both sides
    (``weights[0]`` the pixel itself), e.g. :func:`hann_weights`; a step
    over 1 px suits fields with no detail finer than it. Streamlines are traced with Euler steps,
    the tangent taken at the nearest pixel and turned to continue the previous step (a tangent
    field has no sign); samples are bilinear; a streamline stops at the frame.
    """
    field = np.ascontiguousarray(field, dtype=np.float32)
    out = np.empty_like(field)
    in_bands(_convolve_rows, 0, field.shape[0], field, flow.tx, flow.ty, weights, np.float32(step), out)
    return out


@compiled
def _convolve_rows(field, tx, ty, weights, step, out, first, last):
    h, w = field.shape
    steps = weights.shape[0]
    for y in range(first, last):
        for x in range(w):
            total = weights[0] * field[y, x]
            norm = weights[0]
            for side in range(2):
                sign = 1.0 - 2.0 * side
                px, py = float(x), float(y)
                dx, dy = sign * tx[y, x], sign * ty[y, x]
                for k in range(1, steps):
                    px += step * dx
                    py += step * dy
                    if px < 0.0 or py < 0.0 or px > w - 1.0 or py > h - 1.0:
                        break
                    x0, y0 = int(px), int(py)
                    x1, y1 = min(x0 + 1, w - 1), min(y0 + 1, h - 1)
                    fx, fy = px - x0, py - y0
                    top = field[y0, x0] + fx * (field[y0, x1] - field[y0, x0])
                    bottom = field[y1, x0] + fx * (field[y1, x1] - field[y1, x0])
                    weight = weights[k]
                    total += weight * (top + fy * (bottom - top))
                    norm += weight
                    nx, ny = int(px + 0.5), int(py + 0.5)
                    ux, uy = tx[ny, nx], ty[ny, nx]
                    if ux * dx + uy * dy < 0.0:
                        ux, uy = -ux, -uy
                    dx, dy = ux, uy
            out[y, x] = total / norm


def draw_strokes(ys, xs, strength, turn, length, flow: Flow, width: float, stiffness: float, out: np.ndarray,
                 spare: np.ndarray | None = None) -> None:
    """Coverage in [0, 1] of strokes drawn along ``flow``, one per centre (``ys``, ``xs``), into the plane ``out``.

    Stroke k runs ``length[k]`` px through its centre, both ways along the flow turned by ``turn[k]``
    radians (anticlockwise on screen); ``stiffness`` in [0, 1) keeps part of the previous step's
    direction at each step, so a stroke bends with the form more gently than a streamline. It is
    ``width`` px wide in the middle and tapers to a third of that at its ends, where it also fades;
    ``strength[k]`` in [0, 1] is its pressure (how dark it is at its widest). Overlapping strokes
    keep the darker mark (a pencil does not darken paper it has already covered much).
    ``flow`` may be smaller than ``out`` (found on a shrunk copy of the image): it is read at the
    corresponding place. Stamps are anti-aliased discs; the strokes are drawn in two halves at
    once, each in its own plane (the second ``spare``, if given: a scratch plane of ``out``'s size), and the planes merged.
    """
    outs = [out, np.zeros_like(out) if spare is None else spare]
    out[:] = 0.0
    outs[1][:] = 0.0
    strokes = (np.asarray(a, dtype=np.float32) for a in (ys, xs, strength, turn, length))
    args = (*strokes, flow.tx, flow.ty, flow.shape[0] / out.shape[0], flow.shape[1] / out.shape[1], float(width), float(stiffness))
    middle = len(ys) // 2
    at_once(lambda: _draw_stroke_range(*args, outs[0], 0, middle), lambda: _draw_stroke_range(*args, outs[1], middle, len(ys)))
    np.maximum(out, outs[1], out=out)


@compiled
def _draw_stroke_range(ys, xs, strength, turn, length, tx, ty, flow_y, flow_x, width, stiffness, out, first, last):
    h, w = out.shape
    fh, fw = tx.shape
    step = max(1.0, 0.4 * width)
    for k in range(first, last):
        half = max(1, int(0.5 * length[k] / step))
        cos, sin = np.cos(turn[k]), np.sin(turn[k])
        for side in range(2):
            sign = 1.0 - 2.0 * side
            px, py = float(xs[k]), float(ys[k])
            dx, dy = 0.0, 0.0
            for i in range(half + 1):
                if i > 0 or sign > 0:
                    along = i / (half + 1.0)  # 0 at the centre, towards 1 at the ends
                    taper = min(1.0, (1.0 - along) / 0.4)
                    radius = 0.5 * width * (0.33 + 0.67 * taper)
                    dark = strength[k] * (0.4 + 0.6 * taper)
                    _stamp(out, px, py, radius, dark, h, w)
                nx, ny = min(int(px * flow_x + 0.5), fw - 1), min(int(py * flow_y + 0.5), fh - 1)
                ux, uy = sign * tx[ny, nx], sign * ty[ny, nx]
                ux, uy = ux * cos + uy * sin, uy * cos - ux * sin  # turned anticlockwise on screen
                if ux * dx + uy * dy < 0.0:
                    ux, uy = -ux, -uy
                if i > 0:
                    ux, uy = stiffness * dx + (1.0 - stiffness) * ux, stiffness * dy + (1.0 - stiffness) * uy
                    norm = np.sqrt(ux * ux + uy * uy) + 1e-9
                    ux, uy = ux / norm, uy / norm
                dx, dy = ux, uy
                px += step * dx
                py += step * dy
                if px < 0.0 or py < 0.0 or px > w - 1.0 or py > h - 1.0:
                    break


@compiled
def _stamp(out, px, py, radius, dark, h, w):
    reach = radius + 0.5  # a pixel this far from the centre is not touched
    for y in range(max(0, int(np.ceil(py - reach))), min(h - 1, int(py + reach)) + 1):
        for x in range(max(0, int(np.ceil(px - reach))), min(w - 1, int(px + reach)) + 1):
            squared = (x - px) ** 2 + (y - py) ** 2
            if squared < reach * reach:
                cover = min(1.0, reach - np.sqrt(squared)) * dark
                if cover > out[y, x]:
                    out[y, x] = cover
