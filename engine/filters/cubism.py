"""Cubism: the photo rebuilt from flat-sided planes cut along its edges, each shaded by its own tonal slope.

GEGL's cubism scatters rotated squares at random, blind to the subject. A cubist painter builds the picture from
planes: facets whose sides run along the contours of the forms and across them, each modelled by a graded tone
(Braque's and Picasso's "passage"). Here the planes are the cells of a Voronoi diagram whose seeds are placed for it:

* along the strong edges (the gradient of the luma smoothed at the facet scale, its crest in every half-``tile``
  square), a *pair* of seeds mirrored across the edge: the two cells of a pair meet on the edge's tangent, so
  consecutive pairs cut the contour as a chain of straight facet sides;
* in the rest, one seed per cell of a jittered grid a little coarser than ``tile``, away from the edge seeds.

Each facet gets the mean colour of the pixels it covers plus the least-squares plane of its lightness
(``shading`` of the slope), so a facet reads as a tilted plane lit from one side, not a flat tile. A thin darker
seam on each facet side (``seams``) marks the planes where they meet, as a drawn line would.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..params import Param, seed_param
from ..marks.common import gaussian, luma, magnitude, planes
from .registry import register

#: Offset of a mirrored pair from its edge point, and their spacing along the edge, in tiles.
PAIR_OFFSET = 0.25
PAIR_SPACING = 0.6

#: Spacing of the seeds away from the edges, in tiles: planes there are broader than along the contours.
OPEN_SPACING = 1.7

#: Gradient (per px, luma smoothed at the facet scale) below which an edge gets no facet side, at a tile of 1 px.
EDGE_FLOOR = 0.25


@register(
    "cubism",
    label="Cubism",
    help="The photo rebuilt from flat-sided planes cut along its edges, each shaded by its own tonal slope.",
    params=[
        Param("tile", "float", 28.0, "size of the planes", min=3.0, max=256.0, length=True, mark=True),
        Param("edges", "float", 0.35, "share of the photo's strongest edges the planes are cut along", min=0.0, max=1.0),
        Param("shading", "float", 1.0, "tonal slope each plane keeps: 0 flat, 1 the photo's, 2 twice", min=0.0, max=3.0),
        Param("seams", "float", 0.06, "darkness of the seams where planes meet", min=0.0, max=1.0),
        seed_param("random seed of the planes away from the edges"),
    ],
)
def cubism(rgb: np.ndarray, *, tile: float, edges: float, shading: float, seams: float, seed: int) -> np.ndarray:
    """Voronoi facets from seeds mirrored across the strong edges and a jittered grid elsewhere, each the mean colour of
    its pixels plus its fitted lightness slope, with darker seams between them."""
    shape = rgb.shape[:2]
    ys, xs = facet_seeds(luma(rgb), tile, edges, np.random.default_rng(seed))
    labels = nearest_seed(shape, ys, xs)
    out = shaded_facets(rgb, labels, ys.size, shading)
    if seams > 0:
        out *= 1.0 - np.float32(seams) * facet_sides(labels)[..., None]
    return out


def facet_seeds(grey: np.ndarray, tile: float, edges: float, rng) -> tuple[np.ndarray, np.ndarray]:
    """Int rows and columns of the seeds: pairs mirrored across the strong edges, then a jittered grid away from them."""
    h, w = grey.shape
    smooth = gaussian(grey, max(1.0, tile / 10.0))
    gx, gy = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
    strength = magnitude(gx, gy)
    py, px = edge_crests(strength, max(2.0, PAIR_SPACING * tile), edges, EDGE_FLOOR / tile)
    norm = strength[py, px] + 1e-6
    ny, nx = gy[py, px] / norm, gx[py, px] / norm
    offset = PAIR_OFFSET * tile
    pair_y = np.concatenate([py + offset * ny, py - offset * ny])
    pair_x = np.concatenate([px + offset * nx, px - offset * nx])
    spacing = OPEN_SPACING * tile
    rows, cols = int(np.ceil(h / spacing)), int(np.ceil(w / spacing))
    grid_y = ((np.arange(rows)[:, None] + rng.random((rows, cols))) * spacing).ravel()
    grid_x = ((np.arange(cols)[None, :] + rng.random((rows, cols))) * spacing).ravel()
    ys, xs = (np.clip(np.round(v), 0, n - 1).astype(np.int64) for v, n in ((pair_y, h), (pair_x, w)))
    gys, gxs = (np.minimum(v.astype(np.int64), n - 1) for v, n in ((grid_y, h), (grid_x, w)))
    if ys.size:
        free = np.ones((h, w), np.uint8)
        free[ys, xs] = 0
        distance = cv2.distanceTransform(free, cv2.DIST_L2, 3)
        far = distance[gys, gxs] > 0.6 * tile
        gys, gxs = gys[far], gxs[far]
    return np.concatenate([ys, gys]), np.concatenate([xs, gxs])


def edge_crests(strength: np.ndarray, spacing: float, share: float, floor: float) -> tuple[np.ndarray, np.ndarray]:
    """The strongest pixel of every ``spacing``² square whose strength is in the top ``share`` of the squares' and above
    ``floor``: points on the crests of the edges, about ``spacing`` apart along them."""
    h, w = strength.shape
    step = max(1, int(round(spacing)))
    rows, cols = -(-h // step), -(-w // step)
    padded = np.zeros((rows * step, cols * step), np.float32)
    padded[:h, :w] = strength
    blocks = padded.reshape(rows, step, cols, step).transpose(0, 2, 1, 3).reshape(rows, cols, step * step)
    best = blocks.argmax(axis=2)
    peak = np.take_along_axis(blocks, best[..., None], axis=2)[..., 0]
    if share <= 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    threshold = max(float(np.quantile(peak, 1.0 - share)), floor)
    r, c = np.nonzero(peak > threshold)
    ys = np.minimum(r * step + best[r, c] // step, h - 1)
    xs = np.minimum(c * step + best[r, c] % step, w - 1)
    return ys, xs


def nearest_seed(shape: tuple[int, int], ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """Int H×W index of the nearest seed (Euclidean), from OpenCV's distance transform."""
    free = np.ones(shape, np.uint8)
    free[ys, xs] = 0
    _, pixel_labels = cv2.distanceTransformWithLabels(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE, labelType=cv2.DIST_LABEL_PIXEL)
    seed_of_label = np.zeros(int(pixel_labels.max()) + 1, np.int64)
    seed_of_label[pixel_labels[ys, xs]] = np.arange(ys.size)  # seeds on one pixel share a label: the last one wins
    return seed_of_label[pixel_labels]


def shaded_facets(rgb: np.ndarray, labels: np.ndarray, count: int, shading: float) -> np.ndarray:
    """Each facet's mean colour plus ``shading`` × the least-squares plane of its luma about its centre."""
    h, w = labels.shape
    flat = labels.ravel()
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    sums = lambda v: np.bincount(flat, weights=v.ravel(), minlength=count)  # noqa: E731
    n = np.maximum(sums(np.ones((h, w))), 1.0)
    my, mx = sums(yy) / n, sums(xx) / n
    dy, dx = yy - my[labels], xx - mx[labels]
    grey = luma(rgb).astype(np.float64)
    syy, sxx, sxy = sums(dy * dy), sums(dx * dx), sums(dx * dy)
    sgy, sgx = sums(dy * grey), sums(dx * grey)
    det = syy * sxx - sxy * sxy
    ok = det > 1e-6 * np.maximum(n, 1.0) ** 2
    safe = np.where(ok, det, 1.0)
    slope_y = np.where(ok, (sgy * sxx - sgx * sxy) / safe, 0.0)
    slope_x = np.where(ok, (sgx * syy - sgy * sxy) / safe, 0.0)
    ramp = (shading * (slope_y[labels] * dy + slope_x[labels] * dx)).astype(np.float32)
    means = [(sums(p) / n).astype(np.float32)[labels] for p in planes(rgb)]
    return np.dstack([m + ramp for m in means])


def facet_sides(labels: np.ndarray) -> np.ndarray:
    """Float H×W: 1 on the pixels whose right or lower neighbour lies in another facet, softened over a pixel."""
    side = np.zeros(labels.shape, np.float32)
    side[:, :-1] = np.maximum(side[:, :-1], labels[:, :-1] != labels[:, 1:])
    side[:-1, :] = np.maximum(side[:-1, :], labels[:-1, :] != labels[1:, :])
    return gaussian(side, 0.6) * np.float32(1.6)
