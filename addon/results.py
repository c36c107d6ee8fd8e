"""Writing a run's results into Blender, on Blender's thread: the Output node's image, the viewed node's preview image,
the nodes' previews and timings."""

from __future__ import annotations

import numpy as np

from mixmedia.nodes import RunResult
from mixmedia.nodes.pictures import to_picture
from mixmedia.nodes.node_types import NODE_TYPES

from . import bridge, compositor, thumbnails
from .binding import Prepared
from .state import state

PREVIEW_IMAGE = "MM Preview"


def node_pictures(prepared: Prepared, result: RunResult) -> dict[str, np.ndarray]:
    """The previews of the nodes that ran or had none, if the tree shows previews (numpy only: any thread)."""
    if not prepared.show_previews:
        return {}
    return thumbnails.pictures(prepared.graph, prepared.keys, result, set(result.ran) | prepared.unpictured)


def write_results(tree, prepared: Prepared, result: RunResult, pictures: dict[str, np.ndarray] | None = None) -> RunResult:
    """Write a run's images, previews and timings (on Blender's thread)."""
    graph = prepared.graph
    output = graph.resolved_params(graph.output_node().id)
    bridge.write_image(output["name"], result.output)
    if output["layers"]:
        compositor.write_stages_image(f"{output['name']} Layers", graph, result)
    write_preview(prepared, result)
    thumbnails.show(tree, node_pictures(prepared, result) if pictures is None else pictures)
    tree_state = state(tree)
    tree_state.error = ""
    tree_state.seconds = {prepared.keys[graph_id]: s for graph_id, s in result.seconds.items()}
    return result


def write_preview(prepared: Prepared, result: RunResult) -> None:
    """The result of the node whose View was on when the run was prepared, into the preview image."""
    if prepared.viewed is None:
        return
    outputs = NODE_TYPES[prepared.graph.nodes[prepared.viewed].type].outputs
    if outputs:
        picture = to_picture(outputs[0].type, result.value(prepared.viewed, outputs[0].name))
    else:  # the Output node shows the result itself
        picture = result.output
    bridge.write_image(PREVIEW_IMAGE, picture)
