"""A render's stages as the passes of a multilayer OpenEXR file (see :mod:`mixmedia.engine.io.exr`).

Every output of every node the result depends on is one pass, named after its node (``paint0``,
``fuse1``, ``detail``; ``<node>_<output>`` for a node with several outputs), in evaluation order:
images in scene-linear light (as Blender expects of a float image), the detail map as its raw
values, a mask as 0 / 1, a level map as its level numbers. The last level map also gives one mask
per level (``<node>_level0`` …, exactly that level), and the result is the ``Combined`` pass (its
alpha the photo's, or 1), which a compositor Image node gives on its Image output.
"""

from __future__ import annotations

import numpy as np

from ..engine.color import srgb_to_linear
from ..engine.errors import MixmediaError
from ..engine.io.exr import COMBINED, encode_multilayer
from .executor import RunResult, upstream_of
from .graph import Graph
from .node_types import NODE_TYPES
from .sockets import DETAIL, IMAGE, LEVELS, MASK, LevelMap


def pass_value(socket_type, value) -> np.ndarray:
    """One socket value as the float32 pixels of its pass."""
    if socket_type == IMAGE:
        return srgb_to_linear(value)
    if socket_type == LEVELS:
        return value.labels.astype(np.float32)
    if socket_type in (DETAIL, MASK):
        return value.astype(np.float32)
    raise MixmediaError(f"no EXR pass for socket type {socket_type.name}")


def stage_passes(graph: Graph, result: RunResult, alpha: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Pass name -> pixels of every stage of ``result`` (a run that retained its results), ``Combined`` first.

    ``alpha`` (H×W in [0, 1]) is the result's alpha; none: opaque.
    """
    combined = np.dstack([srgb_to_linear(result.output), np.ones(result.output.shape[:2], np.float32) if alpha is None else alpha])
    passes = {COMBINED: combined.astype(np.float32)}
    needed = upstream_of(graph, [graph.output_node().id])
    last_levels: tuple[str, LevelMap] | None = None
    for node_id in (n for n in graph.order() if n in needed):
        outputs = NODE_TYPES[graph.nodes[node_id].type].outputs
        for socket in outputs:
            if socket.name not in result.results.get(node_id, {}):  # a muted node that passes nothing on to it
                continue
            value = result.results[node_id][socket.name]
            add_pass(passes, node_id if len(outputs) == 1 else f"{node_id}_{socket.name}", pass_value(socket.type, value))
            if socket.type == LEVELS:
                last_levels = (node_id, value)
    if last_levels is not None:
        node_id, levels = last_levels
        for level in range(levels.count):
            add_pass(passes, f"{node_id}_level{level}", (levels.labels == level).astype(np.float32))
    return passes


def add_pass(passes: dict, name: str, pixels: np.ndarray) -> None:
    if name in passes:
        raise MixmediaError(f"two stages would be the EXR pass {name!r}: rename the node {name!r}")
    passes[name] = pixels


def encode_stages(graph: Graph, result: RunResult, alpha: np.ndarray | None = None) -> bytes:
    """The multilayer OpenEXR of :func:`stage_passes`."""
    return encode_multilayer(stage_passes(graph, result, alpha))
