"""A quick look at an edit: the nodes it changed, and what follows them, run at a reduced size.

After a full-size run has been :meth:`Proxy.record`-ed, :meth:`Proxy.run` runs an edited graph on a copy of the photo
at most :data:`PROXY_PIXELS` in size, smaller where the edit's nodes were slow (:meth:`Proxy.pixels`). The nodes the
edit left as they were (the same type, parameters, links and outside fingerprint, and all the same upstream) are not
run: their last full-size outputs are given to the run made small (images area-averaged, masks and level maps by their
nearest pixels), so the proxy stands on the same segmentation and paintings as the full render. The nodes that run are
given the full photo's lengths, shrunk (``proxy_of``): a stroke is as wide, against the picture, as it will be at full
size. The result is the full render's look in small, to be grown back to the photo's size (:func:`grow`); the
full-size run follows it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np

from ..engine.runtime.compiled import on_one_thread
from .executor import Executor, Progress, RunResult, upstream_of
from .fingerprints import image_key
from .graph import Graph
from .node_types import NODE_TYPES, RunContext
from .sockets import LevelMap

#: The proxy's size in pixels at most (about what an editor shows of a picture beside the node editor), and at least.
PROXY_PIXELS = 80_000
SMALLEST_PROXY = 30_000
#: Seconds an edit's nodes should take at the proxy's size: it is the photo's size scaled by this over their last
#: full-size seconds (between the two sizes above), so a slow medium, or a slow machine, gets a smaller proxy.
PROXY_SECONDS = 0.05
#: An edit whose nodes took less than this many seconds at full size is not worth a proxy: it runs at full size at once.
WORTH_A_PROXY = 0.005


def proxy_shape(shape, pixels: int | None = None) -> tuple[int, int]:
    """(H, W) of the proxy of an image of ``shape``: about ``pixels`` (:data:`PROXY_PIXELS`) pixels, never larger than
    the image."""
    height, width = shape[:2]
    scale = min(1.0, math.sqrt((pixels or PROXY_PIXELS) / (height * width)))
    return max(1, round(height * scale)), max(1, round(width * scale))


def shrink(value: Any, shape: tuple[int, int]) -> Any:
    """A socket's value made ``shape`` (H, W): images and detail maps area-averaged, masks and level maps by their
    nearest pixels; anything else as it is."""
    size = (shape[1], shape[0])
    if isinstance(value, LevelMap):
        return replace(value, labels=cv2.resize(value.labels, size, interpolation=cv2.INTER_NEAREST))
    if not isinstance(value, np.ndarray) or value.ndim < 2 or value.shape[:2] == tuple(shape):
        return value
    if value.dtype == bool:
        return cv2.resize(value.view(np.uint8), size, interpolation=cv2.INTER_NEAREST).astype(bool)
    return cv2.resize(value, size, interpolation=cv2.INTER_AREA)


def grow(image: np.ndarray, shape) -> np.ndarray:
    """``image`` (H×W×C, any C up to 4) made ``shape`` (H, W) again, bilinearly: the proxy shown where the full-size
    result will be."""
    return cv2.resize(image, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)


@dataclass
class _Recorded:
    """What a full-size run ran on: its nodes as (type, params, muted, inputs), their outside fingerprints, outputs."""

    nodes: dict[str, tuple]
    fingerprints: dict[str, str]
    results: dict[str, dict[str, Any]]


@dataclass
class Proxy:
    """Quick looks at the edits of one graph (a Blender tree): its own executor and cache, at the proxy's size."""

    executor: Executor = field(default_factory=Executor)
    seconds: dict[str, float] = field(default_factory=dict)  # node id -> seconds of its last full-size run
    recorded: _Recorded | None = None
    #: (node, output), and ("", "photo") and ("", "image NAME") for what it binds -> (full value, shape, small value)
    _small: dict[tuple[str, str], tuple] = field(default_factory=dict)

    def record(self, graph: Graph, photo: np.ndarray | None, images: dict, result: RunResult) -> None:
        """Keep what a full-size run of ``graph`` ran on and gave, for the proxies of the next edits."""
        self.seconds.update(result.seconds)
        self.recorded = _Recorded({node_id: _described(node) for node_id, node in graph.nodes.items()},
                                  fingerprints(graph, photo, images), result.results)
        outputs = {(node_id, name): value for node_id, out in result.results.items() for name, value in out.items()}
        outputs.update({("", "photo"): photo, **{("", f"image {name}"): image for name, image in images.items()}})
        self._small = {slot: kept for slot, kept in self._small.items() if outputs.get(slot) is kept[0]}

    def unchanged(self, graph: Graph, photo: np.ndarray | None, images: dict) -> set[str]:
        """The nodes of ``graph`` that, with everything upstream of them, are as in the recorded run."""
        recorded = self.recorded
        if recorded is None:
            return set()
        now = fingerprints(graph, photo, images)
        same: set[str] = set()
        for node_id in graph.order():
            node = graph.nodes[node_id]
            if (recorded.nodes.get(node_id) == _described(node) and now[node_id] == recorded.fingerprints.get(node_id)
                    and node_id in recorded.results and all(src in same for src, _ in node.inputs.values())):
                same.add(node_id)
        return same

    def worth_it(self, graph: Graph, photo: np.ndarray | None, images: dict, targets=()) -> bool:
        """Whether the nodes an edit makes run took, at full size, more than :data:`WORTH_A_PROXY` seconds (a node
        never timed counts as slow), and something is left to give the proxy."""
        if photo is None or self.recorded is None or any("host_thread" in NODE_TYPES[n.type].tags for n in graph.nodes.values()):
            return False
        same, seconds = self._estimate(graph, photo, images, targets)
        return bool(same) and seconds > WORTH_A_PROXY

    def pixels(self, seconds: float, photo: np.ndarray) -> int:
        """The proxy's size for an edit whose nodes took ``seconds`` at full size on ``photo``."""
        wanted = photo.shape[0] * photo.shape[1] * PROXY_SECONDS / seconds if seconds > 0 else math.inf
        return int(min(PROXY_PIXELS, max(SMALLEST_PROXY, wanted)))

    def _estimate(self, graph: Graph, photo, images: dict, targets) -> tuple[set[str], float]:
        """The unchanged nodes, and the last full-size seconds of the others (a node never timed: infinite)."""
        same = self.unchanged(graph, photo, images)
        redo = upstream_of(graph, [graph.output_node().id, *targets]) - same
        return same, sum(self.seconds.get(node_id, math.inf) for node_id in redo)

    def run(self, graph: Graph, photo: np.ndarray, images: dict, progress: Progress | None = None,
            targets=()) -> RunResult:
        """The edited ``graph`` at the proxy's size on the recorded run's unchanged outputs (every result at that size:
        :func:`grow` makes the output the photo's size), on this thread alone (:func:`on_one_thread`)."""
        same, seconds = self._estimate(graph, photo, images, targets)
        shape = proxy_shape(photo.shape, self.pixels(seconds, photo))
        needed = upstream_of(graph, [graph.output_node().id, *targets])
        given = {node_id: self._shrunk(node_id, shape) for node_id in needed & same}
        small_images = {name: self._kept(("", f"image {name}"), image, shape) for name, image in images.items()}
        with on_one_thread():
            return self.executor.run(graph, self._kept(("", "photo"), photo, shape), progress, small_images, preview=True,
                                     targets=targets, given=given, proxy_of=photo.shape)

    def _shrunk(self, node_id: str, shape) -> dict[str, Any]:
        return {name: self._kept((node_id, name), value, shape) for name, value in self.recorded.results[node_id].items()}

    def _kept(self, slot: tuple[str, str], value: Any, shape) -> Any:
        """``value`` shrunk to ``shape``, made once while the same value comes at the same shape (a slider's moves)."""
        kept = self._small.get(slot)
        if kept is None or kept[0] is not value or kept[1] != shape:
            kept = self._small[slot] = (value, shape, shrink(value, shape))
        return kept[2]


def _described(node) -> tuple:
    return node.type, dict(node.params), node.muted, dict(node.inputs)


def fingerprints(graph: Graph, photo: np.ndarray | None, images: dict) -> dict[str, str]:
    """Each node's outside fingerprint (what it reads from outside the graph), as a run on ``photo`` sees it."""
    context = RunContext(photo, image_key(photo) if photo is not None else "", dict(images), preview=True)
    found = {}
    for node_id, node in graph.nodes.items():
        node_type = NODE_TYPES[node.type]
        found[node_id] = node_type.fingerprint(graph.resolved_params(node_id), context) if node_type.fingerprint else ""
    return found
