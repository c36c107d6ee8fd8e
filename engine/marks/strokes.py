"""Drawing the brush's strokes (:mod:`.brush` traces them): each stroke the pixels within its radius of its polyline,
anti-aliased, with a round start and a dry-brush end, its paint ridged by the bristles and laid over the paint there,
the strokes above and below a line that halves the work drawn on two threads (compiled loops, numba); and the paint's
relief lit from the top left; the bristles and the grid strokes start from."""

from __future__ import annotations

import numpy as np

from ..runtime.compiled import compiled, in_bands


#: How much of the old paint's relief a new stroke flattens (1: all, 0: it only adds its own). Fine
#: strokes over thick broad ones would otherwise sink into them, outlined by a rim of light and shade.
BURIED = 0.25
#: The lit slope never exceeds about this (gradients beyond it are compressed): paint is low, no
#: stroke's side is lit like a tube.
STEEPEST = 0.25
#: Paint thickness: a body in proportion to the brush radius, and bristle ridges in proportion to
#: their width (so their slopes, hence the lit relief, look alike at any size), both times the
#: layer's :func:`.brush.layer_impasto`.
BODY, RIDGE = 0.03, 0.15
#: Strength and tightness (a power of two: computed by squaring) of the lit paint's sheen.
SHEEN, GLOSS_SQUARINGS = 0.1, 5


def split_by_halves(order, points, counts, radius: float, height: int):
    """``order`` split into the strokes that stay above a line across the image, those below it, and those that
    cross it: the first two can be drawn at once on two threads (they touch no pixel in common), the third after them.

    The line halves the work, not the image: the median of the strokes' middles weighted by their points (a layer's
    strokes share one brush), so a photo whose detail lies in its lower half keeps both threads busy.
    """
    ys = points[..., 1]
    valid = np.arange(points.shape[1])[None, :] < counts[:, None]
    top = np.where(valid, ys, np.inf).min(axis=1)[order] - radius - 2
    bottom = np.where(valid, ys, -np.inf).max(axis=1)[order] + radius + 2
    middle = _work_median(0.5 * (top + bottom), counts[order], height)
    upper, lower = bottom < middle, top > middle
    return order[upper], order[lower], order[~(upper | lower)]


def _work_median(centres: np.ndarray, work: np.ndarray, height: int) -> float:
    """The row that has half the ``work`` of the strokes centred at ``centres`` above it (the image's middle row
    when there are none)."""
    if centres.size == 0:
        return float(height // 2)
    by_row = np.argsort(centres, kind="stable")
    done = np.cumsum(work[by_row])
    return float(centres[by_row[np.searchsorted(done, 0.5 * done[-1])]])


@compiled
def capsule_row(ax, ay, ex, ey, yy, reach, lo_x, hi_x):
    """The columns (first, last, within lo_x..hi_x) of row ``yy`` that the capsule around the
    segment (ax, ay)–(ex, ey) with radius ``reach`` can touch: the segment's part within ``reach``
    of the row, widened by ``reach``."""
    sx, sy = ex - ax, ey - ay
    if sy == 0:
        return max(lo_x, int(min(ax, ex) - reach)), min(hi_x, int(max(ax, ex) + reach) + 1)
    t0 = min(max((yy - reach - ay) / sy, 0.0), 1.0)
    t1 = min(max((yy + reach - ay) / sy, 0.0), 1.0)
    x0, x1 = ax + t0 * sx, ax + t1 * sx
    return max(lo_x, int(min(x0, x1) - reach)), min(hi_x, int(max(x0, x1) + reach) + 1)


@compiled
def draw_strokes(order, points, counts, colours, offsets, bristles, radius, per_width, streak, drying, opacity, impasto, canvas, height):
    """Paint the strokes in ``order`` onto ``canvas`` and their paint thickness onto ``height`` (both in place).

    A stroke covers the pixels within ``radius`` of its polyline. For each one, the nearest point
    of the polyline gives ``s`` (arc length from the start) and ``u`` (signed distance across);
    the bristle under it is read from the table at ``u``. Coverage: an anti-aliased side, a round
    start, and past the last point a dry-brush tail where each bristle lasts as long as it is strong;
    along the stroke the weak bristles run dry (by up to ``drying``), so the paint beneath shows
    through in streaks.
    """
    h, w = height.shape
    reach = radius + 1.0
    ridge_width = 2.0 * radius / per_width
    for k in order:
        n = counts[k]
        x0, x1, y0, y1 = points[k, 0, 0], points[k, 0, 0], points[k, 0, 1], points[k, 0, 1]
        for i in range(1, n):
            x0, x1 = min(x0, points[k, i, 0]), max(x1, points[k, i, 0])
            y0, y1 = min(y0, points[k, i, 1]), max(y1, points[k, i, 1])
        bx0, by0 = max(0, int(x0 - reach)), max(0, int(y0 - reach))
        bx1, by1 = min(w - 1, int(x1 + reach) + 1), min(h - 1, int(y1 + reach) + 1)
        bw, bh = bx1 - bx0 + 1, by1 - by0 + 1
        # each row's span that some segment's capsule can touch: only those pixels are visited
        first_x = np.full(bh, bw, np.int64)
        last_x = np.full(bh, -1, np.int64)
        for i in range(max(1, n - 1)):
            ax, ay = points[k, i, 0], points[k, i, 1]
            ex, ey = (points[k, i + 1, 0], points[k, i + 1, 1]) if n > 1 else (ax, ay)
            for yy in range(max(by0, int(min(ay, ey) - reach)), min(by1, int(max(ay, ey) + reach) + 1) + 1):
                lo, hi = capsule_row(ax, ay, ex, ey, yy, reach, bx0, bx1)
                first_x[yy - by0] = min(first_x[yy - by0], lo - bx0)
                last_x[yy - by0] = max(last_x[yy - by0], hi - bx0)
        best = np.empty((bh, bw), np.float32)
        along = np.empty((bh, bw), np.float32)
        across = np.empty((bh, bw), np.float32)
        for cell_y in range(bh):
            best[cell_y, max(first_x[cell_y], 0) : last_x[cell_y] + 1] = np.inf
        total = np.float32(0.0)
        for i in range(max(1, n - 1)):
            ax, ay = points[k, i, 0], points[k, i, 1]
            ex, ey = (points[k, i + 1, 0], points[k, i + 1, 1]) if n > 1 else (ax, ay)
            sx, sy = ex - ax, ey - ay
            length2 = sx * sx + sy * sy
            length = np.sqrt(length2)
            for yy in range(max(by0, int(min(ay, ey) - reach)), min(by1, int(max(ay, ey) + reach) + 1) + 1):
                lo, hi = capsule_row(ax, ay, ex, ey, yy, reach, bx0, bx1)
                for xx in range(lo, hi + 1):
                    qx, qy = xx - ax, yy - ay
                    t = (qx * sx + qy * sy) / length2 if length2 > 0 else 0.0
                    beyond = 0.0
                    if i == n - 2 and t > 1.0:  # past the last point: the tail
                        beyond = (t - 1.0) * length
                        t = 1.0
                    t = min(max(t, 0.0), 1.0)
                    rx, ry = qx - t * sx, qy - t * sy
                    d2 = rx * rx + ry * ry
                    cell_y, cell_x = yy - by0, xx - bx0
                    if d2 < best[cell_y, cell_x]:
                        best[cell_y, cell_x] = d2
                        along[cell_y, cell_x] = total + t * length + beyond
                        across[cell_y, cell_x] = (sx * qy - sy * qx) / length if length > 0 else qx
            total += length
        offset = offsets[k]
        cr, cg, cb = colours[k, 0], colours[k, 1], colours[k, 2]
        for cell_y in range(bh):
            for cell_x in range(max(first_x[cell_y], 0), last_x[cell_y] + 1):
                d2 = best[cell_y, cell_x]
                if d2 >= reach * reach:
                    continue
                d = np.sqrt(d2)
                u = across[cell_y, cell_x] / radius  # −1 … 1 across the brush
                position = offset + (u + 1.0) * 0.5 * per_width
                j = int(position)
                f = position - j
                bristle = (1 - f) * bristles[j] + f * bristles[j + 1]
                side = min(max(radius - d + 0.5, 0.0), 1.0)
                s = along[cell_y, cell_x]
                tail = (s - total) / radius  # > 0 past the last point, in radii
                end = min(max(2.0 * (bristle + 0.25 - tail), 0.0), 1.0) if tail > 0 else 1.0
                dry = drying * min(s / (total + radius), 1.0) * (1.0 - bristle)  # the weak bristles run dry first
                alpha = opacity * side * end * (1.0 - dry)
                if alpha <= 0:
                    continue
                yy, xx = by0 + cell_y, bx0 + cell_x
                tone = 1.0 + streak * (bristle - 0.5)
                canvas[yy, xx, 0] += alpha * (cr * tone - canvas[yy, xx, 0])
                canvas[yy, xx, 1] += alpha * (cg * tone - canvas[yy, xx, 1])
                canvas[yy, xx, 2] += alpha * (cb * tone - canvas[yy, xx, 2])
                thickness = impasto * (BODY * radius + RIDGE * ridge_width * bristle)
                bead = min(max((radius - d) / (0.4 * radius), 0.0), 1.0)  # the paint's rounded side
                height[yy, xx] += alpha * bead * (thickness - BURIED * height[yy, xx])  # new paint on the old


#: Towards the light (x right, y down, z out of the canvas): from the top left, 45° up.
LIGHT = (-0.5, -0.5, 0.7071)


#: Halfway between the light and the viewer: where a ridge faces it, the wet paint shines.
SHINE = tuple(float(v) for v in np.add(LIGHT, (0, 0, 1)) / np.linalg.norm(np.add(LIGHT, (0, 0, 1))))


def lit(canvas: np.ndarray, height: np.ndarray, strength: float) -> np.ndarray:
    """The canvas shaded by its paint relief (heights × ``strength``): diffuse light from the top left, 1 where flat, plus a faint sheen.

    In place: a pixel's light reads its own colour and only the heights around it, so no second canvas is made.
    """
    in_bands(lit_rows, 0, canvas.shape[0], canvas, height, np.float32(strength), canvas)
    return canvas


@compiled
def lit_rows(canvas, height, strength, out, first, last):
    """Rows first..last−1 of :func:`lit`: the normal from the height's central differences."""
    h, w = height.shape
    lx, ly, lz = LIGHT
    hx, hy, hz = SHINE
    flat_sheen = hz
    for _ in range(GLOSS_SQUARINGS):
        flat_sheen *= flat_sheen
    for y in range(first, last):
        up, down = max(y - 1, 0), min(y + 1, h - 1)
        for x in range(w):
            left, right = max(x - 1, 0), min(x + 1, w - 1)
            gx = 0.5 * strength * (height[y, right] - height[y, left])
            gy = 0.5 * strength * (height[down, x] - height[up, x])
            steep = 1.0 / np.sqrt(1.0 + (gx * gx + gy * gy) / (STEEPEST * STEEPEST))
            gx, gy = gx * steep, gy * steep
            inv = 1.0 / np.sqrt(1.0 + gx * gx + gy * gy)
            diffuse = (lz - gx * lx - gy * ly) * inv / lz
            sheen = max((hz - gx * hx - gy * hy) * inv, 0.0)
            for _ in range(GLOSS_SQUARINGS):
                sheen *= sheen
            glow = SHEEN * (sheen - flat_sheen)
            for c in range(3):
                out[y, x, c] = min(max(canvas[y, x, c] * diffuse + glow, 0.0), 1.0)


#: Samples in the table of bristle strengths; each stroke reads it from a random offset at least
#: 64 samples from either end (a brush spans a few samples, its anti-aliased rim a few more).
BRISTLE_TABLE = 4096


def bristle_table(rng: np.random.Generator) -> np.ndarray:
    """Bristle strengths in [0, 1], one per sample, smoothed a little so neighbouring bristles differ but not by noise."""
    table = rng.random(BRISTLE_TABLE).astype(np.float32)
    table = 0.5 * table + 0.25 * (np.roll(table, 1) + np.roll(table, -1))
    return (table - table.min()) / (table.max() - table.min())


def stroke_centres(shape, spacing: float, rng):
    """One random point in every ``spacing``² square: row and column arrays."""
    h, w = shape
    rows, cols = int(np.ceil(h / spacing)), int(np.ceil(w / spacing))
    ys = (np.arange(rows)[:, None] + rng.random((rows, cols))) * spacing
    xs = (np.arange(cols)[None, :] + rng.random((rows, cols))) * spacing
    return np.minimum(ys.astype(np.int64), h - 1).ravel(), np.minimum(xs.astype(np.int64), w - 1).ravel()
