"""The anisotropic Kuwahara filter: flat patches of paint stretched along the image's edges.

Written from Kyprianidis, Kang and Döllner, "Image and video abstraction by anisotropic Kuwahara
filtering" (Pacific Graphics 2009). Around each pixel an ellipse is laid along the edges'
direction (from the structure tensor), longer along the edge the clearer the edge is:
semi-axes r·(1 + A) along and r / (1 + A) across, A the anisotropy. The ellipse is cut into 8
sectors; each sector's mean colour and variance are gathered, and the output is the sectors'
means weighted by 1 / (1 + (k·σ²)^(q/2)), q = 8: the most uniform sectors win, so an edge is never
averaged across, and the patches follow the forms instead of the square blocks of the classic
filter.

For speed each sector is sampled at fixed points (2 rays × 3 radii, the same pattern in every
ellipse), so the cost per pixel does not grow with the radius; large radii are filtered on a
shrunk copy and enlarged guided by the photo; the loops are compiled and run on two threads.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..runtime.compiled import compiled, in_bands
from .brush import edge_at, flow_field
from .common import gaussian, luma, shrink

SECTORS = 8
RAYS_PER_SECTOR = 2
RADII = (0.35, 0.65, 0.95)
#: Variances (summed over R, G, B, in [0, 1] units) are multiplied by this before the sector
#: weights: a sector whose colours vary by a standard deviation of about 0.02 gets half weight.
#: (The paper's 255 suits 8-bit-like noise; photos' smooth skin and sky need a sharper choice.)
VARIANCE_SCALE = 2000.0
#: Radii past 1.5 × this (px) are filtered on a copy shrunk until the radius is this.
WORK_RADIUS = 6.0
#: The joint upsampling's colour weight is 1 / (1 + RANGE_WEIGHT·d²)², d the RGB distance in [0, 1]
#: units: half weight at d ≈ 0.09 (a Gaussian's shape without its exponential).
RANGE_WEIGHT = 50.0


def anisotropic_kuwahara(rgb: np.ndarray, radius: float) -> np.ndarray:
    """``rgb`` (float32 H×W×3) filtered with sectors of ``radius`` px.

    Beyond 1.5 × :data:`WORK_RADIUS` the filter runs on a copy shrunk to that radius (its
    fixed sample pattern sees no finer detail anyway, and the samples stay in cache) and comes back
    by joint bilateral upsampling, so the daubs' borders stay as crisp as the photo's edges; then a
    shock filter across the edges makes the soft borders the enlargement left between daubs steps again.
    """
    factor = radius / WORK_RADIUS
    if factor < 1.5:  # not worth it, and a resampling that close to 1:1 beats against the pixel grid
        factor = 1.0
    small = shrink(rgb, factor)
    field, field_scale = flow_field(luma(small), radius / factor)
    daubs = kuwahara_at(small, field, field_scale, radius * small.shape[1] / rgb.shape[1])
    if small is rgb:
        return daubs
    enlarged = np.empty_like(rgb)
    in_bands(joint_upsample_rows, 0, rgb.shape[0], daubs, small, rgb, enlarged)
    out = np.empty_like(rgb)
    grey = gaussian(luma(enlarged), factor / 2)
    h, w = rgb.shape[:2]
    fine = cv2.resize(field[..., :2], (max(1, w // 2), max(1, h // 2)), interpolation=cv2.INTER_LINEAR)
    scale = np.float32(w / fine.shape[1])
    in_bands(shock_rows, 0, h, enlarged, grey, edge_normals(fine), scale, np.float32(factor / 2), out)
    return out


def edge_normals(field: np.ndarray) -> np.ndarray:
    """Unit vectors (x, y) across the edges from a doubled-angle field (cos 2φ, sin 2φ, …): the half angle."""
    cc, ss = field[..., 0], field[..., 1]
    cc = cc / (np.sqrt(cc * cc + ss * ss) + 1e-12)
    nx = np.sqrt(np.maximum(0.5 * (1.0 + cc), 0.0))
    ny = np.sqrt(np.maximum(0.5 * (1.0 - cc), 0.0)) * np.where(ss >= 0, 1.0, -1.0)
    return np.ascontiguousarray(np.dstack([nx, ny]), dtype=np.float32)


def kuwahara_at(rgb: np.ndarray, field: np.ndarray, field_scale: float, radius: float) -> np.ndarray:
    """The anisotropic Kuwahara filter of ``rgb`` along ``field`` at one ellipse radius (the kernel does the sectors, in bands)."""
    source = np.ascontiguousarray(gaussian(rgb, radius / 12.0) if radius >= 6.0 else rgb)
    offsets, sectors = sample_pattern()
    out = np.empty_like(rgb)
    in_bands(kuwahara_rows, 0, rgb.shape[0], source, field, np.float32(field_scale), np.float32(radius), offsets, sectors, out)
    return out


@compiled
def shock_rows(rgb, grey, normals, field_scale, reach, out, first, last):
    """Rows first..last−1 of a shock filter across the edges (after Osher and Rudin, along the
    gradient as in Weickert's coherence-enhancing one): each pixel takes the colour of the
    brightest pixel within ``reach`` across the edge where ``grey`` is concave there, of the
    darkest where convex. ``normals`` (across the edges, x then y) are a field ``field_scale``
    (about 2) times coarser than the image, read at the nearest point."""
    h, w = grey.shape
    fh, fw = normals.shape[:2]
    steps = max(1, int(reach + 0.5))
    for y in range(first, last):
        iy = min(int(y / field_scale), fh - 1)
        for x in range(w):
            ix = min(int(x / field_scale), fw - 1)
            nx, ny = normals[iy, ix, 0], normals[iy, ix, 1]
            px, py = min(max(int(x + reach * nx + 0.5), 0), w - 1), min(max(int(y + reach * ny + 0.5), 0), h - 1)
            mx, my = min(max(int(x - reach * nx + 0.5), 0), w - 1), min(max(int(y - reach * ny + 0.5), 0), h - 1)
            sign = 1.0 if grey[py, px] + grey[my, mx] - 2.0 * grey[y, x] < 0.0 else -1.0  # concave: seek the brightest
            best_x, best_y, best = x, y, sign * grey[y, x]
            for k in range(-steps, steps + 1):
                qx = min(max(int(x + k * nx + 0.5), 0), w - 1)
                qy = min(max(int(y + k * ny + 0.5), 0), h - 1)
                value = sign * grey[qy, qx]
                if value > best:
                    best_x, best_y, best = qx, qy, value
            out[y, x, 0] = rgb[best_y, best_x, 0]
            out[y, x, 1] = rgb[best_y, best_x, 1]
            out[y, x, 2] = rgb[best_y, best_x, 2]


@compiled
def joint_upsample_rows(low, low_guide, guide, out, first, last):
    """Rows first..last−1 of ``low`` enlarged to ``guide``'s size: each pixel the mean of the 3×3
    nearest pixels of ``low``, weighted by distance (a tent one low pixel wide, so the low grid
    leaves no blocks) and by how close ``low_guide`` there is to ``guide`` here (Kopf et al.'s
    joint bilateral upsampling)."""
    h, w = guide.shape[:2]
    lh, lw = low.shape[:2]
    sy, sx = lh / h, lw / w
    for y in range(first, last):
        fy = (y + 0.5) * sy - 0.5
        cy = int(np.floor(fy + 0.5))
        for x in range(w):
            fx = (x + 0.5) * sx - 0.5
            cx = int(np.floor(fx + 0.5))
            g0, g1, g2 = guide[y, x, 0], guide[y, x, 1], guide[y, x, 2]
            total, o0, o1, o2 = 1e-12, 0.0, 0.0, 0.0
            for qy in range(max(cy - 1, 0), min(cy + 2, lh)):
                wy = max(1.5 - abs(qy - fy), 0.0)
                for qx in range(max(cx - 1, 0), min(cx + 2, lw)):
                    wx = max(1.5 - abs(qx - fx), 0.0)
                    d0, d1, d2 = low_guide[qy, qx, 0] - g0, low_guide[qy, qx, 1] - g1, low_guide[qy, qx, 2] - g2
                    closeness = 1.0 / (1.0 + (d0 * d0 + d1 * d1 + d2 * d2) * RANGE_WEIGHT)
                    weight = wy * wx * closeness * closeness
                    total += weight
                    o0 += weight * low[qy, qx, 0]
                    o1 += weight * low[qy, qx, 1]
                    o2 += weight * low[qy, qx, 2]
            out[y, x, 0] = o0 / total
            out[y, x, 1] = o1 / total
            out[y, x, 2] = o2 / total


def sample_pattern() -> tuple[np.ndarray, np.ndarray]:
    """The sample points in a unit disc (x along the edge, y across) and the sector of each."""
    rays = SECTORS * RAYS_PER_SECTOR
    angles = (np.arange(rays) + 0.5) * (2 * np.pi / rays)
    points = [(r * np.cos(a), r * np.sin(a)) for a in angles for r in RADII]
    sectors = [int(k) // RAYS_PER_SECTOR for k in range(rays) for _ in RADII]
    return np.array(points, np.float32), np.array(sectors, np.int64)


@compiled
def kuwahara_rows(source, field, field_scale, radius, offsets, sectors, out, first, last):
    """Rows first..last−1 of the anisotropic Kuwahara of ``source`` into ``out``."""
    h, w = source.shape[:2]
    sums = np.zeros((8, 5), np.float64)  # per sector: count, r, g, b, |c|²
    for y in range(first, last):
        for x in range(w):
            nx, ny, an = edge_at(field, field_scale, x, y)  # across the edge
            tx, ty = -ny, nx  # along it
            along = radius * (1.0 + an)
            across = radius / (1.0 + an)
            c0, c1, c2 = source[y, x, 0], source[y, x, 1], source[y, x, 2]
            centre = c0 * c0 + c1 * c1 + c2 * c2
            for k in range(8):
                sums[k, 0] = 1.0
                sums[k, 1] = c0
                sums[k, 2] = c1
                sums[k, 3] = c2
                sums[k, 4] = centre
            for j in range(offsets.shape[0]):
                u, v = offsets[j, 0] * along, offsets[j, 1] * across
                qx = int(x + u * tx + v * nx + 0.5)
                qy = int(y + u * ty + v * ny + 0.5)
                qx = min(max(qx, 0), w - 1)
                qy = min(max(qy, 0), h - 1)
                r, g, b = source[qy, qx, 0], source[qy, qx, 1], source[qy, qx, 2]
                k = sectors[j]
                sums[k, 0] += 1.0
                sums[k, 1] += r
                sums[k, 2] += g
                sums[k, 3] += b
                sums[k, 4] += r * r + g * g + b * b
            total, o0, o1, o2 = 0.0, 0.0, 0.0, 0.0
            for k in range(8):
                n = sums[k, 0]
                m0, m1, m2 = sums[k, 1] / n, sums[k, 2] / n, sums[k, 3] / n
                variance = max(sums[k, 4] / n - (m0 * m0 + m1 * m1 + m2 * m2), 0.0)
                z = VARIANCE_SCALE * variance
                z *= z
                weight = 1.0 / (1.0 + z * z)  # 1 / (1 + (scale·σ²)^(q/2)) with Kyprianidis' q = 8
                total += weight
                o0 += weight * m0
                o1 += weight * m1
                o2 += weight * m2
            out[y, x, 0] = o0 / total
            out[y, x, 1] = o1 / total
            out[y, x, 2] = o2 / total
