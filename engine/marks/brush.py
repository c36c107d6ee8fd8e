"""Painting with curved brush strokes of several sizes, coarse to fine, and a lit paint relief.

Written from Hertzmann, "Painterly rendering with curved brush strokes of multiple sizes"
(SIGGRAPH 1998). Each layer has a brush radius R, largest first. The layer's reference is the
photo blurred by ``f_σ·R``; a grid of cells of side ``spacing·R`` is laid on the canvas, and in every
cell where the canvas still differs from the reference by more than ``threshold`` (on average) a
stroke starts at the cell's worst pixel. A stroke takes the reference's colour there and walks
along the edges' direction (the structure tensor's minor eigenvector, so strokes follow the
form) in steps of R, bending at most as ``curvature`` allows, until it has ``max_steps`` steps or
reaches a point where the reference is closer to the canvas than to the stroke's colour (it would
paint over what is already right) or far from its colour (it would cross an edge). Small
brushes therefore only go where the detail is: eyes and mouths are repainted finely, skies stay
broad.

The first layer's strokes are drawn in random order, a finer layer's from the least to the most
needed, so the details end on top. A stroke is the set of pixels within R of its polyline, with
an anti-aliased side, a round start and a dry-brush end where the weaker bristles give out first;
along it the weak bristles run dry, so the paint beneath shows through in streaks. Each stroke
lays paint whose thickness is ridged by its bristles (a 1-D random profile across the stroke, so
the marks run along it) on top of the paint already there; the height field is lit from the top
left for the relief: the height less its blur over the largest brush (piled-up paint is no hill
to light), its slopes compressed (no stroke lit like a tube), the paint thin under the broad
brushes and thick under the fine ones (impasto on the detail). Tracing and drawing are compiled loops (numba), drawing on two threads
(strokes of the upper and lower half at once); heights scale with the brush and the bristle
ridges, so the relief looks the same at any image size.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..runtime.compiled import at_once, compiled, in_bands
from .common import gaussian, luma, smooth_at_scale, smooth_field_at_scale, wide_gaussian
from .strokes import BRISTLE_TABLE, bristle_table, draw_strokes, lit, split_by_halves, stroke_centres

#: How much of its paint a weak bristle has lost by the end of a stroke: the layer beneath shows
#: through in streaks along the stroke, more towards its end.
DRYING = 0.7
#: The first layer's grid is this much wider than the others': its long broad strokes overlap
#: enough (and an underpainting lies beneath).
FIRST_SPACING = 1.25
#: A bristle ridge is at least this wide (px): a large brush has more bristles, not wider ones.
BRISTLE_PX = 2.5
#: At most this many bristles across a brush (the table offsets leave room for them).
MAX_BRISTLES = 40.0
#: The relief is the height field less its blur over this many largest brush radii: paint piled up
#: by many overlapping strokes is no mountain to light, only the marks on it are.
RELIEF_REACH = 1.0


@dataclass(frozen=True)
class Style:
    """How a painting is made: brush sizes, stroke shape, colour handling and relief.

    ``radii`` are in pixels of the image, largest first, all different. ``max_steps`` and
    ``min_steps`` count steps of one radius. ``threshold`` is a mean RGB distance; ``blur`` is
    Hertzmann's f_σ; ``spacing`` his f_g. ``jitter`` varies each stroke's value and saturation
    (broken colour). ``bristles`` is the number of bristle ridges across a brush (more on a brush
    wider than ``bristles`` × :data:`BRISTLE_PX`); ``streak`` how much the bristles vary the
    paint's tone. ``relief`` is the strength of the lit height field; below 1 it also scales the
    streaks and the dry brush down, so that at relief 0 the paint is flat.
    """

    radii: tuple[float, ...]
    max_steps: int
    min_steps: int
    threshold: float
    curvature: float = 1.0
    blur: float = 0.5
    spacing: float = 1.0
    jitter: float = 0.0
    bristles: float = 6.0
    streak: float = 0.08
    relief: float = 0.5
    opacity: float = 1.0


def paint(rgb: np.ndarray, style: Style, rng: np.random.Generator) -> np.ndarray:
    """``rgb`` repainted with strokes in ``style``: float32 H×W×3 in [0, 1] (up to the relief's highlights)."""
    h, w = rgb.shape[:2]
    # each brush follows the forms at its own scale, but none at a scale finer than half
    # the largest brush (where the strokes would follow the photo's grain)
    scales = [max(radius, style.radii[0] / 2) for radius in style.radii]
    grey = luma(rgb)
    flows = {scale: flow_field(grey, scale) for scale in scales}  # small fields: the grey image goes before the paint
    del grey
    canvas = smooth_at_scale(gaussian, rgb, style.blur * style.radii[0] * 2)  # an underpainting where no stroke reaches
    height = np.zeros((h, w), np.float32)
    bristles = bristle_table(rng)
    for layer, (radius, scale) in enumerate(zip(style.radii, scales)):
        paint_layer(rgb, canvas, height, flows[scale], bristles, radius, style, layer == 0, rng)
    del flows
    if style.relief > 0:
        height -= wide_gaussian(height, RELIEF_REACH * style.radii[0])  # the relief: the marks, not the piled-up paint
        canvas = lit(canvas, height, style.relief)
    return canvas


def paint_layer(rgb, canvas, height, flow: tuple[np.ndarray, float], bristles, radius: float, style: Style, first: bool, rng) -> None:
    """One layer of strokes of brush ``radius`` onto ``canvas`` and its paint ``height``, following ``flow``.

    The layer's reference (the photo blurred for this brush) lives only while the layer is painted, at the
    resolution it is blurred at (:func:`.common.smooth_field_at_scale`), read bilinearly where a pixel of it is needed.
    """
    h, w = rgb.shape[:2]
    reference = Reference(smooth_field_at_scale(gaussian, rgb, max(0.5, style.blur * radius)), (h, w))
    if first:  # the canvas is only an underpainting: strokes everywhere, one in every cell, in random order
        ys, xs = stroke_centres(rgb.shape[:2], radius * style.spacing * FIRST_SPACING, rng)
        order = rng.permutation(ys.size).astype(np.int64)
    else:  # the worst-painted cells last, so that their strokes (the details) stay on top
        # a jittered stroke is off by about half its jitter on purpose: that is no error to repaint
        tolerance = style.threshold + 0.5 * style.jitter
        ys, xs, errors = stroke_starts(canvas, reference, radius * style.spacing, tolerance, rng)
        order = np.argsort(errors * (1.0 + rng.random(ys.size, dtype=np.float32)), kind="stable").astype(np.int64)
    if ys.size == 0:
        return
    field, flow_scale = flow
    points, counts = trace(ys, xs, reference, canvas, field, flow_scale, radius, style, first)
    colours = stroke_colours(reference, ys, xs, style.jitter, rng)
    del reference
    offsets = rng.integers(64, BRISTLE_TABLE - 64, ys.size).astype(np.int64)
    across = min(max(style.bristles, radius / BRISTLE_PX), MAX_BRISTLES)
    texture = min(1.0, style.relief)  # at relief 0 the paint is flat: no streaks, no dry brush
    brush = (
        points, counts, colours, offsets, bristles, np.float32(radius), np.float32(across),
        np.float32(style.streak * texture), np.float32(DRYING * texture), np.float32(style.opacity),
        np.float32(layer_impasto(radius, style.radii)), canvas, height,
    )
    upper, lower, straddling = split_by_halves(order, points, counts, radius, h)
    at_once(lambda: draw_strokes(upper, *brush), lambda: draw_strokes(lower, *brush))
    draw_strokes(straddling, *brush)


def layer_impasto(radius: float, radii: tuple[float, ...]) -> float:
    """How thick a brush of ``radius`` lays its paint, 1 for the finest of ``radii``: a broad brush
    spreads a thin film (on a sky, bristle marks, no ridged tubes), a small one dabs it on thick
    (the impasto is on the detail). The square root of the radii's ratio, so the same at any size."""
    return float(np.sqrt(radii[-1] / radius))


def halving_radii(largest: float, layers: int) -> tuple[float, ...]:
    """Brush radii for ``layers`` layers, each half the one before, none below 1 px (so maybe fewer)."""
    return tuple(sorted({max(1.0, largest / 2**k) for k in range(layers)}, reverse=True))


def flow_field(grey: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    """The edges' direction and how clear it is: H'×W'×3 of (cos 2φ, sin 2φ, anisotropy), φ the gradient's angle.

    The structure tensor of the photo blurred a little, smoothed over about two brush radii, so
    strokes follow the forms rather than every ripple; where nothing is oriented a weak diagonal
    takes over. Anisotropy is (λ1 − λ2)/(λ1 + λ2) of the tensor: 0 where no direction dominates,
    near 1 along a clean edge. A field that smooth is kept on a copy shrunk until the radius is
    4 px; the second value is that shrink factor (full-image pixels per field pixel). The doubled
    angle is what interpolates: a direction and its opposite are the same edge.
    """
    factor = max(1.0, min(radius / 4.0, min(grey.shape) / 32.0))
    small = grey if factor == 1.0 else cv2.resize(grey, None, fx=1 / factor, fy=1 / factor, interpolation=cv2.INTER_AREA)
    small = gaussian(small, 1.0)
    gx = cv2.Sobel(small, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(small, cv2.CV_32F, 0, 1, ksize=3)
    sigma = max(1.0, 2.0 * radius / factor)
    jxx, jyy, jxy = (wide_gaussian(p, sigma) for p in (gx * gx, gy * gy, gx * gy))
    bias = 0.05 * float(np.median(jxx + jyy)) + 1e-8
    c2, s2 = jxx - jyy, 2 * jxy + bias  # the bias: a faint 45° gradient everywhere
    norm = np.sqrt(c2 * c2 + s2 * s2) + 1e-12
    anisotropy = norm / (jxx + jyy + 2 * bias)
    return np.dstack([c2 / norm, s2 / norm, anisotropy]).astype(np.float32), float(grey.shape[1]) / small.shape[1]


class Reference:
    """A layer's reference: a smooth field kept at a reduced resolution and the scale factors (field px per image
    px) the kernels read it at, as cv2.resize's bilinear enlargement would give it (:func:`reference_at`)."""

    def __init__(self, field: np.ndarray, shape: tuple[int, int]):
        self.field = field
        self.scales = (np.float64(field.shape[0] / shape[0]), np.float64(field.shape[1] / shape[1]))


@compiled
def reference_at(field, scale_y, scale_x, y, x):
    """The (r, g, b) at image pixel (y, x) of ``field`` enlarged bilinearly by 1/scale, pixel centres aligned and the
    edge pixels held beyond the outer centres, as cv2.resize's INTER_LINEAR (the field's own pixel at scale 1)."""
    if scale_y == 1.0 and scale_x == 1.0:  # the field's own pixel: what the weights below would give, bit for bit
        return field[y, x, 0], field[y, x, 1], field[y, x, 2]
    fh, fw = field.shape[:2]
    fy, fx = (y + 0.5) * scale_y - 0.5, (x + 0.5) * scale_x - 0.5
    iy, ix = int(np.floor(fy)), int(np.floor(fx))
    ay, ax = fy - iy, fx - ix
    if iy < 0:
        iy, ay = 0, 0.0
    if iy >= fh - 1:
        iy, ay = fh - 1, 0.0
    if ix < 0:
        ix, ax = 0, 0.0
    if ix >= fw - 1:
        ix, ax = fw - 1, 0.0
    iy1, ix1 = min(iy + 1, fh - 1), min(ix + 1, fw - 1)
    w00, w01, w10, w11 = (1 - ay) * (1 - ax), (1 - ay) * ax, ay * (1 - ax), ay * ax
    r = w00 * field[iy, ix, 0] + w01 * field[iy, ix1, 0] + w10 * field[iy1, ix, 0] + w11 * field[iy1, ix1, 0]
    g = w00 * field[iy, ix, 1] + w01 * field[iy, ix1, 1] + w10 * field[iy1, ix, 1] + w11 * field[iy1, ix1, 1]
    b = w00 * field[iy, ix, 2] + w01 * field[iy, ix1, 2] + w10 * field[iy1, ix, 2] + w11 * field[iy1, ix1, 2]
    return np.float32(r), np.float32(g), np.float32(b)


@compiled
def _reference_colours(field, scale_y, scale_x, ys, xs, out):
    for k in range(ys.size):
        out[k, 0], out[k, 1], out[k, 2] = reference_at(field, scale_y, scale_x, ys[k], xs[k])


def stroke_starts(canvas, reference: Reference, spacing: float, threshold: float, rng):
    """Rows, columns and mean errors of the grid cells whose mean error exceeds ``threshold``; a stroke starts at each one's worst pixel.

    The grid is offset at random so that layers do not line up. Its rows of cells are independent: two threads
    share them.
    """
    cell = max(1, int(round(spacing)))
    oy, ox = (int(v) for v in rng.integers(0, cell, 2))
    h, w = canvas.shape[:2]
    rows, cols = (h + oy + cell - 1) // cell, (w + ox + cell - 1) // cell
    ys, xs = np.empty((rows, cols), np.int64), np.empty((rows, cols), np.int64)
    errors = np.empty((rows, cols), np.float32)
    grid = (canvas, reference.field, *reference.scales, cell, oy, ox, np.float32(threshold), ys, xs, errors)
    at_once(lambda: worst_in_cells(*grid, 0, rows // 2), lambda: worst_in_cells(*grid, rows // 2, rows))
    chosen = errors >= 0
    return ys[chosen], xs[chosen], errors[chosen]


@compiled
def worst_in_cells(canvas, reference, scale_y, scale_x, cell, oy, ox, threshold, ys, xs, errors, first, last):
    """For the rows of cells first..last−1 of a grid of side ``cell`` offset by (−oy, −ox): the pixel where the
    canvas is farthest (RGB distance) from the reference (a field read by :func:`reference_at`) into ``ys``, ``xs``,
    and the cell's mean distance into ``errors`` if it exceeds ``threshold`` (else −1)."""
    h, w = canvas.shape[:2]
    for r in range(first, last):
        y0, y1 = max(0, r * cell - oy), min(h, (r + 1) * cell - oy)
        for c in range(ys.shape[1]):
            x0, x1 = max(0, c * cell - ox), min(w, (c + 1) * cell - ox)
            errors[r, c] = -1.0
            if y1 <= y0 or x1 <= x0:
                continue
            total = 0.0
            worst = -1.0
            wy, wx = y0, x0
            for y in range(y0, y1):
                for x in range(x0, x1):
                    r0, r1, r2 = reference_at(reference, scale_y, scale_x, y, x)
                    e = np.sqrt((canvas[y, x, 0] - r0) ** 2 + (canvas[y, x, 1] - r1) ** 2 + (canvas[y, x, 2] - r2) ** 2)
                    total += e
                    if e > worst:
                        worst, wy, wx = e, y, x
            mean = total / ((y1 - y0) * (x1 - x0))
            if mean > threshold:
                ys[r, c], xs[r, c], errors[r, c] = wy, wx, mean


def trace(ys, xs, reference: Reference, canvas, flow, flow_scale, radius, style: Style, first: bool):
    """Stroke polylines: points (n × (max_steps+1) × 2, x then y, float32) and each stroke's point count (the strokes
    are independent: two threads trace them)."""
    points = np.zeros((ys.size, style.max_steps + 1, 2), np.float32)
    counts = np.zeros(ys.size, np.int64)
    in_bands(
        trace_strokes, 0, ys.size, ys, xs, reference.field, *reference.scales, canvas, flow, np.float32(flow_scale), np.float32(radius),
        style.max_steps, style.min_steps, np.float32(style.curvature), np.float32(2.0 * style.threshold), first, points, counts,
    )
    return points, counts


@compiled
def trace_strokes(ys, xs, reference, scale_y, scale_x, canvas, flow, flow_scale, radius, max_steps, min_steps, curvature, edge, first,
                  points, counts, first_stroke, last_stroke):
    """Hertzmann's curved strokes first_stroke..last_stroke−1: from each start, steps of ``radius`` along the flow until a stop rule fires.

    A stroke stops (after ``min_steps``) where the reference is nearer the canvas than the stroke's
    colour (it would undo the right paint; not on the first layer, whose canvas is only an
    underpainting), or where the reference is farther than ``edge`` from its colour (an edge). The reference is a
    field read by :func:`reference_at`.
    """
    h, w = canvas.shape[:2]
    for k in range(first_stroke, last_stroke):
        x, y = np.float32(xs[k]), np.float32(ys[k])
        c0, c1, c2 = reference_at(reference, scale_y, scale_x, ys[k], xs[k])
        points[k, 0, 0], points[k, 0, 1] = x, y
        count = 1
        px, py = np.float32(0.0), np.float32(0.0)
        for step in range(max_steps):
            nx, ny, _ = edge_at(flow, flow_scale, x, y)
            dx, dy = -ny, nx  # the stroke runs along the edge
            if step > 0:
                if dx * px + dy * py < 0:
                    dx, dy = -dx, -dy
                dx = curvature * dx + (1 - curvature) * px
                dy = curvature * dy + (1 - curvature) * py
                norm = np.sqrt(dx * dx + dy * dy) + 1e-12
                dx, dy = dx / norm, dy / norm
            ahead_x, ahead_y = x + radius * dx, y + radius * dy
            if ahead_x < 0 or ahead_y < 0 or ahead_x > w - 1 or ahead_y > h - 1:
                break
            qx, qy = int(ahead_x + 0.5), int(ahead_y + 0.5)
            r0, r1, r2 = reference_at(reference, scale_y, scale_x, qy, qx)
            to_colour = (r0 - c0) ** 2 + (r1 - c1) ** 2 + (r2 - c2) ** 2
            if step >= min_steps:
                if to_colour > edge * edge:
                    break
                if not first:
                    to_canvas = (r0 - canvas[qy, qx, 0]) ** 2 + (r1 - canvas[qy, qx, 1]) ** 2 + (r2 - canvas[qy, qx, 2]) ** 2
                    if to_canvas < to_colour:
                        break
            x, y, px, py = ahead_x, ahead_y, dx, dy
            points[k, count, 0], points[k, count, 1] = x, y
            count += 1
        counts[k] = count


@compiled
def edge_at(field, field_scale, x, y):
    """At image point (x, y): the unit normal across the edges (x, y) and the anisotropy, from a
    :func:`flow_field` of ``field_scale`` image px per cell, interpolated bilinearly (the doubled
    angle is what interpolates; the normal is its half angle)."""
    fh, fw = field.shape[:2]
    fx = min(max(x / field_scale - 0.5, 0.0), fw - 1.0)
    fy = min(max(y / field_scale - 0.5, 0.0), fh - 1.0)
    ix, iy = int(fx), int(fy)
    ix1, iy1 = min(ix + 1, fw - 1), min(iy + 1, fh - 1)
    ax, ay = fx - ix, fy - iy
    w00, w01, w10, w11 = (1 - ay) * (1 - ax), (1 - ay) * ax, ay * (1 - ax), ay * ax
    cc = w00 * field[iy, ix, 0] + w01 * field[iy, ix1, 0] + w10 * field[iy1, ix, 0] + w11 * field[iy1, ix1, 0]
    ss = w00 * field[iy, ix, 1] + w01 * field[iy, ix1, 1] + w10 * field[iy1, ix, 1] + w11 * field[iy1, ix1, 1]
    anisotropy = w00 * field[iy, ix, 2] + w01 * field[iy, ix1, 2] + w10 * field[iy1, ix, 2] + w11 * field[iy1, ix1, 2]
    cc /= np.sqrt(cc * cc + ss * ss) + 1e-12
    nx = np.sqrt(max(0.5 * (1.0 + cc), 0.0))
    ny = np.sqrt(max(0.5 * (1.0 - cc), 0.0)) * (1.0 if ss >= 0 else -1.0)
    return nx, ny, anisotropy


def stroke_colours(reference: Reference, ys, xs, jitter: float, rng) -> np.ndarray:
    """n×3 float32: the reference's colour at each start, its value and saturation varied by up to ``jitter``."""
    colours = np.empty((ys.size, 3), np.float32)
    _reference_colours(reference.field, *reference.scales, ys, xs, colours)
    if jitter > 0:
        value = 1.0 + jitter * rng.uniform(-1.0, 1.0, (ys.size, 1)).astype(np.float32)
        chroma = 1.0 + jitter * rng.uniform(-0.5, 1.5, (ys.size, 1)).astype(np.float32)
        grey = colours.mean(axis=1, keepdims=True)
        colours = (grey + (colours - grey) * chroma) * value
    return np.clip(colours, 0.0, 1.0)


