"""The last step of an evaluation (:mod:`.evaluate`), on Blender's thread: a run's results handed to Blender — the
Output node's image, the stages as a multilayer image (:mod:`.compositor`), the viewed node's image, the nodes'
thumbnails (:mod:`.thumbnails`) and their timings."""

from __future__ import annotations

import numpy as np

from mixmedia.nodes import RunResult
from mixmedia.nodes.node_types import NODE_TYPES
from mixmedia.nodes.pictures import to_picture

from . import bridge, compositor, thumbnails
from .binding import Binding
from .state import state

#: The image that shows the node whose View is on.
PREVIEW_IMAGE = "MM Preview"


def publish(tree, binding: Binding, result: RunResult, pictures: dict[str, np.ndarray], ready: bridge.Pixels | None = None
            ) -> RunResult:
    """Write a run's images, thumbnails (``pictures``: node key -> rows, from :func:`.evaluate.run`) and timings, and
    clear the tree's error. ``ready``: the output's pixels made ready on the worker (:func:`output_pixels`)."""
    graph = binding.graph
    output = graph.resolved_params(graph.output_node().id)
    bridge.write_image(output["name"], result.output, ready=ready)
    if output["layers"]:
        compositor.write_stages_image(f"{output['name']} Layers", graph, result)
    write_viewed(binding, result)
    thumbnails.show(tree, pictures)
    tree_state = state(tree)
    tree_state.error = ""
    tree_state.seconds = {binding.keys[graph_id]: s for graph_id, s in result.seconds.items()
                          if graph_id in binding.keys}  # a node inside a group is not drawn in this tree
    return result


def publish_quick(tree, binding: Binding, pictures: dict[str, np.ndarray], ready: bridge.Pixels) -> None:
    """Write a quick look at an edit (:func:`.evaluate.run_quick`): the Output node's image (``ready``: its pixels,
    grown to the photo's size) and the thumbnails of the nodes it ran. The stages, the viewed node's image and the
    timings wait for the full-size run."""
    graph = binding.graph
    bridge.write_pixels(graph.resolved_params(graph.output_node().id)["name"], ready)
    thumbnails.show(tree, pictures)


def output_pixels(binding: Binding, result: RunResult, quick: bool = False) -> bridge.Pixels:
    """The Output node's image as Blender will store it, made on the worker thread: Blender's only copies it. A
    ``quick`` look's, made at its reduced size, then grown to the photo's."""
    pixels = bridge.blender_pixels(result.output, *binding.output_kind)
    return bridge.grown(pixels, binding.photo.shape[1], binding.photo.shape[0]) if quick else pixels


def write_viewed(binding: Binding, result: RunResult) -> None:
    """The result of the node whose View was on when the tree was bound, into the preview image."""
    if binding.viewed is None:
        return
    outputs = NODE_TYPES[binding.graph.nodes[binding.viewed].type].outputs
    if outputs:
        picture = to_picture(outputs[0].type, result.value(binding.viewed, outputs[0].name))
    else:  # the Output node shows the result itself
        picture = result.output
    bridge.write_image(PREVIEW_IMAGE, picture)
