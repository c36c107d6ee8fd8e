"""The painted layers of a sequence attached to the scene (:class:`AnchoredLayers`), and the tone of what they carry
following how their source changed (:func:`add_base`)."""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

from .crops import painted_around
from .motion import INTERPOLATIONS, pixel_grid, sample_at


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
    A layer whose filter allows it is painted only around the pixels painted anew (:func:`.crops.painted_around`), so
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
        of it too: :func:`.crops.painted_around`; else of the whole frame): painted on this frame where its pixels are painted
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
