"""A small picture of each node's result, drawn in the node itself (as the compositor's previews are).

The pictures are ``bpy.utils.previews`` ImagePreviews — icons, not images: nothing is added to
``bpy.data`` or saved in the .blend. After a run, only the nodes that ran get a new picture, made by
:func:`pictures` from a downscale of their result (numpy only, so the run step of an evaluation makes
them, on the worker thread for an automatic one); :func:`show`, in the publish step, hands them to
Blender on Blender's thread (see :mod:`.evaluate`).
"""

from __future__ import annotations

import bpy
import bpy.utils.previews
import numpy as np

from mixmedia.nodes import RunResult
from mixmedia.nodes.pictures import thumbnail
from mixmedia.nodes.node_types import NODE_TYPES

from . import state

#: Longer side of a preview, in pixels (drawn at 120 editor units in the node, 200 in the sidebar).
PREVIEW_SIZE = 128

_collection = None


def key(tree, node_key: str) -> str:
    """The preview's name: the tree's key and the node's (:func:`state.node_keys`; "" for a tree or node never keyed)."""
    return f"{state.identifier(tree)}/{node_key}"


def pictures(graph, keys: dict[str, str], result: RunResult, graph_ids) -> dict[str, np.ndarray]:
    """Node key (``keys``: graph id -> node key) -> the RGBA float rows (bottom-up, as Blender stores pixels) of the
    preview of each of ``graph_ids`` (graph ids); the Output node shows the final result."""
    made, by_value = {}, {}  # by_value: id of a value -> its preview (the Output node shows the last node's result)
    for graph_id in sorted(graph_ids):
        values = result.results.get(graph_id)
        outputs = NODE_TYPES[graph.nodes[graph_id].type].outputs
        if values is None or (outputs and outputs[0].name not in values):  # not run, or muted with nothing to pass on
            continue
        if graph_id not in keys:  # a node inside a node group: the tree shows the group node, which has no preview
            continue
        socket_type, value = (outputs[0].type, values[outputs[0].name]) if outputs else (None, result.output)
        if id(value) not in by_value:
            rgb = thumbnail(socket_type, value, PREVIEW_SIZE)
            rgba = np.ones((*rgb.shape[:2], 4), np.float32)
            rgba[..., :3] = rgb[::-1]
            by_value[id(value)] = rgba
        made[keys[graph_id]] = by_value[id(value)]
    return made


def show(tree, made: dict[str, np.ndarray]) -> None:
    """Hand the pictures of ``tree``'s nodes (node key -> rows) to Blender's icons (on Blender's thread)."""
    state.key(tree)
    for node_key, rgba in made.items():
        preview = _collection.get(key(tree, node_key)) or _collection.new(key(tree, node_key))
        height, width = rgba.shape[:2]
        preview.image_size = (width, height)
        preview.image_pixels_float.foreach_set(rgba.ravel())


def get(node):
    """The node's ImagePreview, or None if it has none yet."""
    node_key = state.identifier(node)
    return _collection.get(key(node.id_data, node_key)) if _collection is not None and node_key else None


def icon_id(node) -> int:
    """The icon of the node's preview to draw, or 0 (none yet; or headless, where Blender makes no icons)."""
    preview = get(node)
    return preview.icon_id if preview is not None else 0


def forget(tree=None) -> None:
    """Drop the previews of ``tree`` (or of every tree: another file is loading)."""
    if _collection is None:
        return
    if tree is None:
        _collection.clear()
        return
    prefix = key(tree, "")
    for name in [k for k in _collection.keys() if k.startswith(prefix)]:
        del _collection[name]


def register() -> None:
    global _collection
    _collection = bpy.utils.previews.new()


def unregister() -> None:
    global _collection
    if _collection is not None:
        bpy.utils.previews.remove(_collection)
        _collection = None
