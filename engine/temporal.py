"""Temporal coherence for sequences: optical flow, the warping error, and carrying a render forward in time.

Flow is OpenCV's DIS optical flow on the grey input frames. ``flow[y, x]`` moves pixel (x, y) of the
first frame to where it is in the second, so :func:`warp` of the *second* frame by that flow lines
it up with the first. A pixel's flow is trusted when the forward and backward flows cancel (Ruder,
Dosovitskiy and Brox, "Artistic style transfer for videos", 2016); the rest is occluded or
disoccluded. The measure is Lai et al.'s warping error ("Learning blind video temporal
consistency", ECCV 2018), on values in [0, 1].
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import lru_cache

import cv2
import numpy as np

from .segment.cluster import SAMPLE_SIZE, thresholds
from .runtime.compiled import at_once
from .errors import MixmediaError
from .segment.mixture import fit_mixture
from .params import length_scale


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

    The back flow runs from this frame to the last (what :class:`AnchoredLayers` and :func:`carry_forward`
    follow). Both flows and the forward–backward check are made on the small copies; only the back flow and
    the bool mask of where it is trusted are scaled up to the frame; the two flows are made at once, on two
    threads (:func:`engine.compiled.at_once`). Both flows take DIS's medium preset:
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


def level_breaks(detail: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """The n − 1 detail values where the levels of a 1-D Gaussian mixture fitted to ``detail`` change, low to high.

    The mixture is :func:`engine.cluster`'s (the same subsample and EM). Its argmax need not rise with the
    detail (a broad component also wins a far tail), so the breaks are made monotone: break k is the
    sample quantile that leaves below it the share of the sample the mixture puts below level k. Where
    the argmax does rise within the data, these are its own breaks.
    """
    values = detail.ravel()
    rng = np.random.default_rng(seed)
    sample = values if values.size <= SAMPLE_SIZE else values[rng.integers(0, values.size, SAMPLE_SIZE)]
    if np.unique(sample).size < n:
        raise MixmediaError(f"cluster: the frame has too few distinct detail values to split into {n} levels")
    mixture = fit_mixture(sample.reshape(-1, 1), n, reg_covar=1e-9, seed=seed)
    means = mixture.means.ravel()
    breaks, owners = thresholds(means, mixture.covariances.ravel(), mixture.weights)
    rank = np.empty(n, int)
    rank[np.argsort(means)] = np.arange(n)
    levels = rank[owners][np.searchsorted(breaks, sample, side="right")]
    return np.quantile(sample, [np.mean(levels < k) for k in range(1, n)]).astype(np.float64)


def smoothed_breaks(previous: np.ndarray | None, current: np.ndarray, memory: float) -> np.ndarray:
    """Thresholds carried over time: ``memory`` of the previous frame's and 1 − ``memory`` of this frame's fit."""
    if previous is None:
        return current
    return memory * previous + (1 - memory) * current


def assign_levels(detail: np.ndarray, breaks: np.ndarray, previous: np.ndarray | None = None,
                  keep: np.ndarray | None = None, margin: float = 0.0) -> np.ndarray:
    """uint8 H×W levels of ``detail`` by ``breaks``; with hysteresis where ``keep`` is set.

    Where ``keep`` (the flow is trusted) a pixel keeps its ``previous`` level (the last frame's, warped
    along the flow) unless its detail has crossed a break by more than ``margin`` × that break: a
    pixel does not change level without a reason.
    """
    labels = breaks_passed(breaks, detail)
    if previous is None or keep is None or margin <= 0:
        return labels
    finite = np.where(np.isfinite(breaks), breaks, np.finfo(np.float32).max)
    held = np.maximum(previous, breaks_passed(finite * (1 + margin), detail))
    np.minimum(held, breaks_passed(finite * (1 - margin), detail), out=held)
    return np.where(keep, held, labels)


def breaks_passed(breaks: np.ndarray, values: np.ndarray) -> np.ndarray:
    """uint8: how many of the ascending ``breaks`` (a few) each value is at or above, as
    ``np.searchsorted(breaks, values, side="right")`` — one comparison per break. For float32 values each
    break is first raised to the least float32 not below it, so the float32 comparison decides as the exact one.
    """
    counts = np.zeros(values.shape, np.uint8)
    for edge in np.asarray(breaks, np.float64):
        if values.dtype == np.float32 and np.isfinite(edge):
            edge32 = np.float32(edge)
            edge = np.nextafter(edge32, np.float32(np.inf)) if edge32 < edge else edge32
        counts += values >= edge
    return counts


def carry_forward(previous: np.ndarray, current: np.ndarray, back_flow: np.ndarray, keep: np.ndarray,
                  memory: float, texture_scale: float = 3.0, shared_marks: bool = False) -> np.ndarray:
    """This frame's render with the last one carried along the flow where it is trusted.

    ``back_flow`` runs from this frame to the last (so :func:`warp` lines the last up with this one);
    where ``keep``, the result is ``memory`` × the warped last render + (1 − ``memory``) × ``current``,
    elsewhere (occluded, new to the frame) it is ``current`` alone; the blend weight is softened over a
    few pixels so no seam shows where the flow stops being trusted.

    A plain blend of two unrelated textures (strokes drawn anew each frame) has less contrast than
    either, and blended frame after frame the strokes fade to a wash. So only the base (a Gaussian of
    ``texture_scale`` px) is blended plainly; the detail above it is blended, then scaled back up to
    the local contrast of this frame's own detail (at most by 1/√(w² + (1 − w)²), what two unrelated
    textures lose; as in Neyret's and Bénard et al.'s contrast-preserving texture blending). Detail the
    two frames share (the photo's edges) loses nothing in the blend, so it is not amplified. With
    ``shared_marks`` (the layers were attached to the scene, so both frames hold the same marks) the
    blend is plain.
    """
    weight = (cv2.GaussianBlur(keep.astype(np.float32), (0, 0), 2.0) * memory)[..., None]
    carried = warp(previous, back_flow, "cubic")
    if shared_marks:
        carried -= current
        carried *= weight
        carried += current
        np.maximum(carried, 0, out=carried)
        return np.minimum(carried, 1, out=carried)
    base = lambda image: cv2.GaussianBlur(image, (0, 0), texture_scale)
    carried_base, current_base = base(carried), base(current)
    own = current - current_base
    detail = weight * (carried - carried_base) + (1 - weight) * own
    contrast = lambda image: np.sqrt(base((image ** 2).sum(axis=2)) + 1e-8)[..., None]
    gain = np.clip(contrast(own) / contrast(detail), 1.0, 1 / np.sqrt(weight ** 2 + (1 - weight) ** 2))
    return np.clip(weight * carried_base + (1 - weight) * current_base + gain * detail, 0, 1).astype(np.float32)


class AnchoredLayers:
    """The painted layers of a sequence attached to the scene: their marks move with what they depict.

    Each pixel samples the painting of the frame on which it was last painted (its *anchor*), at the
    point of that frame the flow has followed it back to. Following the coordinates instead of
    warping the painting frame after frame keeps the marks sharp: a painting is resampled once
    (warped on every frame, it would blur a little more each time). A pixel is painted anew where the
    flow is not trusted (occluded, new to the frame) or where the scene has stretched its marks by
    more than ``max_stretch`` in area (a long zoom). The map of anchors is one for all layers (they
    share the flow); each layer keeps its own paintings, cropped to the pixels painted. An anchor is
    kept as long as some pixel samples it; past ``max_anchors``, each layer as it stands becomes the
    one anchor of every pixel, so memory stays bounded (the marks are then resampled once more).
    A layer whose filter allows it is painted only around the pixels painted anew (:func:`painted_around`), so
    a frame costs a fraction of a whole painting. The scene's tone (light, colour) still comes from each frame: what is
    carried is moved by how the layer's source image has changed where it was painted (the change's
    base, a Gaussian of ``tone_scale`` px), so a light that dims dims the marks it lit
    (``tone_scale=0`` carries everything as painted).

    Per frame: :meth:`advance` with the flow, then :meth:`carry` for each layer.
    """

    def __init__(self, max_stretch: float = 2.0, tone_scale: float = 16.0, max_anchors: int = 8):
        self.max_stretch, self.tone_scale, self.max_anchors = max_stretch, tone_scale, max_anchors
        self._source: np.ndarray | None = None  # int32 H×W: the anchor each pixel samples
        self._coords: np.ndarray | None = None  # float32 H×W×2: where in its anchor's frame it samples
        self._origins: dict[int, np.ndarray] = {}  # anchor -> (x, y) of its paintings' crop
        self._paintings: dict[str, dict[int, np.ndarray]] = {}  # layer -> anchor -> painting crop
        self._main: tuple[int, np.ndarray, np.ndarray] | None = None  # (anchor, H×W×2 points in its crop, not its pixels)
        self._groups: list[tuple[int, np.ndarray, np.ndarray]] = []  # the others: (anchor, flat pixels, points in its crop)
        self._painted: tuple[int, slice, slice] | None = None  # this frame's anchor and the crop of it kept
        self.repainted: np.ndarray | None = None  # bool H×W: the pixels painted anew on this frame
        self._collapse: int | None = None  # the anchor every layer is being saved as, after too many
        self._next = 0
        self._sources_then: dict[tuple[str, str], np.ndarray] = {}  # this frame's sources as painted (_source_then)

    @property
    def anchor_count(self) -> int:
        """How many frames' paintings the pixels sample."""
        return len(self._origins)

    def advance(self, shape: tuple[int, int], back_flow: np.ndarray | None, keep: np.ndarray | None) -> None:
        """Move on to a frame of ``shape`` (h, w): ``back_flow`` runs from it to the last frame, ``keep`` is where it
        is trusted; without them (the first frame, or a new size) every pixel is painted anew."""
        h, w = shape
        grid = pixel_grid(h, w)
        if self._collapse is not None:
            self._source[:], self._coords, self._origins = self._collapse, grid.copy(), {self._collapse: np.float32([0, 0])}
        if back_flow is None or self._source is None or self._source.shape != (h, w):
            self._source, self._coords = np.zeros((h, w), np.int32), grid.copy()
            self._origins, self._paintings = {}, {}
            repaint = np.ones((h, w), bool)
        else:
            self._follow(grid + back_flow)
            repaint = ~keep | self._stretched()
        self.repainted = repaint
        self._sources_then = {}
        rows, cols = np.flatnonzero(repaint.any(axis=1)), np.flatnonzero(repaint.any(axis=0))
        self._painted = None
        if rows.size:  # the new anchor: this frame, cropped (with a margin to interpolate) to the pixels painted on it
            y0, x0 = max(rows[0] - 3, 0), max(cols[0] - 3, 0)
            self._painted = (self._next, slice(y0, rows[-1] + 4), slice(x0, cols[-1] + 4))
            self._source[repaint], self._coords[repaint] = self._next, grid[repaint]
            self._origins[self._next] = np.float32([x0, y0])
            self._next += 1
        used = np.flatnonzero(np.bincount(self._source.ravel(), minlength=self._next))
        self._origins = {anchor: origin for anchor, origin in self._origins.items() if anchor in used}
        for paintings in self._paintings.values():
            for anchor in [a for a in paintings if a not in self._origins]:
                del paintings[anchor]
        self._group(~repaint)
        self._collapse = None
        if len(self._origins) > self.max_anchors:
            self._collapse, self._next = self._next, self._next + 1

    def _group(self, carried: np.ndarray) -> None:
        """Where each anchor is sampled: the one most pixels sample, densely (its map over the whole frame and the mask of
        its pixels: one remap per layer), the others as lists of pixels and points (one pass over the frame for all)."""
        counts = np.bincount(self._source[carried], minlength=self._next)
        main = int(np.argmax(counts))
        mask = (self._source == main) & carried
        self._main = (main, self._coords - self._origins[main], (~mask).view(np.uint8)) if counts[main] else None
        others = np.flatnonzero(carried & ~mask)
        anchors = self._source.ravel()[others]
        order = np.argsort(anchors, kind="stable")
        others, anchors = others[order], anchors[order]
        coords = self._coords.reshape(-1, 2)
        self._groups = []
        for anchor, pixels in zip(np.unique(anchors), np.split(others, np.flatnonzero(np.diff(anchors)) + 1)):
            self._groups.append((int(anchor), pixels, coords[pixels] - self._origins[int(anchor)]))

    def carry(self, layer: str, source: np.ndarray, paint: Callable[[np.ndarray], np.ndarray], crops: bool = True,
              source_name: str | None = None) -> np.ndarray:
        """This frame's painting of ``layer``, which ``paint`` makes of its ``source`` image (with ``crops``, of crops
        of it too: :func:`painted_around`; else of the whole frame): painted on this frame where its pixels are painted
        anew, or where the layer has no painting of their anchor (a layer new to the sequence), its anchors elsewhere.
        ``source_name`` says which image the source is: layers painted from one image follow its change once a frame."""
        own = self._painted[0] if self._painted else None
        missing = [anchor for anchor in self._origins if anchor != own and anchor not in self._paintings.get(layer, {})]
        new = self.repainted | np.isin(self._source, missing) if missing else self.repainted
        fresh = painted_around(source, new, paint) if crops else paint(source) if new.any() else np.zeros_like(source)
        self._keep(layer, fresh)
        result = self.carried(layer, fresh)
        if self.tone_scale:
            add_base(result, source, self._source_then(source_name or layer, source), self.tone_scale)
        np.maximum(result, 0, out=result)
        np.minimum(result, 1, out=result)
        self._settle(layer, result)
        return result

    def _source_then(self, name: str, source: np.ndarray) -> np.ndarray:
        """The source image ``name`` (this frame's: ``source``) as it was where each pixel was painted, made once a frame."""
        key = ("source", name)
        if key not in self._sources_then:
            self._keep(key, source)
            self._sources_then[key] = self.carried(key, source)
            self._settle(key, source)
        return self._sources_then[key]

    def carried(self, layer: str, fill: np.ndarray, interpolation: str = "cubic") -> np.ndarray:
        """``layer`` as its anchors hold it on this frame (sampled with one of :data:`INTERPOLATIONS`), ``fill`` where they
        do not: the pixels painted anew on this frame, and those whose anchor this layer has no painting of."""
        paintings = self._paintings.get(layer, {})
        if self._main and self._main[0] in paintings:
            anchor, points, elsewhere = self._main
            result = cv2.remap(paintings[anchor], points, None, INTERPOLATIONS[interpolation], borderMode=cv2.BORDER_REPLICATE)
            cv2.copyTo(fill, elsewhere, result)
        else:
            result = fill.copy()
        flat = result.reshape(-1, *fill.shape[2:])
        for anchor, pixels, points in self._groups:
            if anchor in paintings:
                flat[pixels] = sample_at(paintings[anchor], points, interpolation)
        return result

    def paint(self, layer: str, image: np.ndarray) -> None:
        """``image`` is this frame's painting of ``layer`` (what its pixels painted anew keep for the frames to come)."""
        self._keep(layer, image)
        self._settle(layer, image)

    def _keep(self, layer: str, image: np.ndarray) -> None:
        if self._painted:
            anchor, rows, cols = self._painted
            self._paintings.setdefault(layer, {})[anchor] = np.ascontiguousarray(image[rows, cols])

    def _settle(self, layer: str, image: np.ndarray) -> None:
        """Past ``max_anchors``: ``image``, the layer as it stands, becomes its one anchor."""
        if self._collapse is not None:
            self._paintings[layer] = {self._collapse: image}

    def _follow(self, points: np.ndarray) -> None:
        """Each pixel's anchor and coordinates taken from the last frame's at ``points`` (its place there).

        Coordinates are interpolated bilinearly where the four pixels around the point sample one
        anchor; across the edge between two anchors, the nearest pixel's are moved by the sub-pixel rest.
        """
        h, w = self._source.shape
        anchors = self._source.astype(np.float32)  # exact: anchors are small integers
        source = cv2.remap(anchors, points, None, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
        spread = cv2.remap(anchors, points, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        coords = cv2.remap(self._coords, points, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        edge = np.abs(spread - source) > 1e-3
        if edge.any():
            inner = points[edge]
            nearest = np.clip(np.rint(inner), 0, [w - 1, h - 1]).astype(np.intp)
            coords[edge] = self._coords[nearest[:, 1], nearest[:, 0]] + (inner - nearest)
        self._source, self._coords = source.astype(np.int32), coords

    def _stretched(self) -> np.ndarray:
        """bool H×W: where the area a pixel samples of its anchor is off by more than ``max_stretch`` either way.

        Only pixels whose four neighbours sample the same anchor are judged (coordinates in two anchors do not compare).
        """
        dx = np.gradient(self._coords, axis=1)
        dy = np.gradient(self._coords, axis=0)
        area = np.abs(dx[..., 0] * dy[..., 1] - dx[..., 1] * dy[..., 0])
        source = self._source
        around = np.pad(source, 1, mode="edge")
        inside = ((around[1:-1, 2:] == source) & (around[1:-1, :-2] == source)
                  & (around[2:, 1:-1] == source) & (around[:-2, 1:-1] == source))
        return inside & ((area > self.max_stretch) | (area < 1 / self.max_stretch))


def add_base(result: np.ndarray, now: np.ndarray, then: np.ndarray, sigma: float) -> None:
    """``result`` += a Gaussian of ``sigma`` px of ``now`` − ``then``, in place: the change of light and colour between
    two images, without their detail, added to ``result``.

    The Gaussian is taken on copies a quarter of ``sigma`` smaller (a base needs no more) and enlarged bilinearly;
    the two images are shrunk each (area-averaged, which is linear: the difference of the copies is the copy of the
    difference), so no full-size difference is made.
    """
    h, w = result.shape[:2]
    factor = max(1, int(sigma / 4))
    if factor == 1:
        result += cv2.GaussianBlur(now - then, (0, 0), sigma)
        return
    size = (max(1, w // factor), max(1, h // factor))
    small = cv2.resize(now, size, interpolation=cv2.INTER_AREA)
    small -= cv2.resize(then, size, interpolation=cv2.INTER_AREA)
    result += cv2.resize(cv2.GaussianBlur(small, (0, 0), sigma / factor), (w, h), interpolation=cv2.INTER_LINEAR)


#: Side of the squares, in pixels, in which the pixels a layer paints anew are gathered (one crop painted per run of
#: squares: a filter's own cost per call is a few milliseconds).
REPAINT_TILE = 64
#: Margin, in pixels of a 1-MP frame (scaled up with a larger frame, as a filter's lengths are), painted around each
#: run of squares and thrown away: what a filter does at the edge of a crop (a blur's border, a stroke cut short)
#: stays out of the pixels kept.
REPAINT_HALO = 16
#: Share of the frame past which the crops would cost about what one whole painting does.
WHOLE_FRAME_SHARE = 0.7
#: Pixels kept from a crop's painting around its squares: what bicubic sampling next to a new pixel reads (the crop an
#: anchor keeps of its paintings has a margin of 3).
KEPT_RING = 4


def repaint_boxes(new: np.ndarray, tile: int = REPAINT_TILE) -> list[tuple[int, int, int, int]]:
    """(y0, y1, x0, x1) boxes that cover the True pixels of ``new`` (H×W bool): the ``tile`` px squares holding one,
    taken as runs along each row of squares, a run going on down while the next row has the same run (the strip a pan
    uncovers on a side is one box)."""
    h, w = new.shape
    rows, cols = -(-h // tile), -(-w // tile)
    padded = np.zeros((rows * tile, cols * tile), bool)
    padded[:h, :w] = new
    squares = padded.reshape(rows, tile, cols, tile).any(axis=(1, 3))
    boxes, open_runs = [], {}
    for row in range(rows + 1):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], squares[row], [0]]).astype(np.int8))) if row < rows else []
        runs = list(zip(edges[::2], edges[1::2]))
        for run, first in open_runs.items():
            if run not in runs:
                boxes.append((first * tile, min(row * tile, h), run[0] * tile, min(run[1] * tile, w)))
        open_runs = {run: open_runs.get(run, row) for run in runs}
    return boxes


def painted_around(source: np.ndarray, new: np.ndarray, paint: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """``paint``'s painting of ``source`` where ``new`` (H×W bool) is set and :data:`KEPT_RING` px around, zero far from
    it: each of :func:`repaint_boxes` painted on its crop of ``source`` with :data:`REPAINT_HALO` around it. Past
    :data:`WHOLE_FRAME_SHARE` of the frame in crops, or with every pixel new, the whole frame is painted at once."""
    halo = max(REPAINT_HALO, round(REPAINT_HALO * length_scale(new.shape)))
    boxes = [] if new.all() else repaint_boxes(new)
    crops = [grown(box, halo, new.shape) for box in boxes]
    if not boxes or sum((y1 - y0) * (x1 - x0) for y0, y1, x0, x1 in crops) > WHOLE_FRAME_SHARE * new.size:
        return paint(source) if new.any() else np.zeros_like(source)
    fresh = np.zeros_like(source)
    for box, (y0, y1, x0, x1) in zip(boxes, crops):
        painting = paint(np.ascontiguousarray(source[y0:y1, x0:x1]))
        k0, k1, j0, j1 = grown(box, KEPT_RING, new.shape)
        fresh[k0:k1, j0:j1] = painting[k0 - y0:k1 - y0, j0 - x0:j1 - x0]
    return fresh


def grown(box: tuple[int, int, int, int], margin: int, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """The (y0, y1, x0, x1) ``box`` with ``margin`` px on every side, within a frame of ``shape`` (h, w)."""
    y0, y1, x0, x1 = box
    return max(y0 - margin, 0), min(y1 + margin, shape[0]), max(x0 - margin, 0), min(x1 + margin, shape[1])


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
