"""Evaluating a tree: one persistent Executor per tree, results into ``bpy.data.images``.

Everything volatile — executors (with their caches), last errors, node timings — lives in Python
dicts keyed by the tree's pointer, never in the .blend. Automatic re-evaluation is coalesced: a
change only marks the tree, and a timer evaluates once the edits stop (timers never fire headless,
so :func:`flush_pending` is also a plain call).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import bpy

from mixmedia.engine.errors import MixmediaError
from mixmedia.nodes import Executor, RunResult
from mixmedia.nodes.preview import to_picture
from mixmedia.nodes.registry import NODE_TYPES

from . import bridge

PREVIEW_IMAGE = "MM Preview"
#: Seconds of quiet after an edit before an automatic evaluation.
UPDATE_DELAY = 0.3


@dataclass
class TreeState:
    executor: Executor = field(default_factory=Executor)
    error: str = ""
    seconds: dict[str, float] = field(default_factory=dict)  # Blender node name -> seconds of its last run


STATES: dict[int, TreeState] = {}
_pending: set[str] = set()


def state(tree) -> TreeState:
    return STATES.setdefault(tree.as_pointer(), TreeState())


def node_seconds(node) -> float | None:
    tree_state = STATES.get(node.id_data.as_pointer())
    return tree_state.seconds.get(node.name) if tree_state else None


def evaluate(tree, context=None, preview: bool = False) -> RunResult:
    """Run ``tree`` and write its result into the Output node's image; raise MixmediaError, touching nothing, on bad input.

    Error messages name nodes as Blender shows them. ``preview`` (auto update) fuses in the fast mode.
    """
    from .convert import tree_to_graph

    tree_state = state(tree)
    names: dict[str, str] = {}
    try:
        graph, ids = tree_to_graph(tree)
        names = {graph_id: name for name, graph_id in ids.items()}
        result = _run(tree, graph, ids, tree_state.executor, context, preview)
    except MixmediaError as error:
        tree_state.error = blender_names(str(error), names)
        raise MixmediaError(tree_state.error) from None
    tree_state.error = ""
    tree_state.seconds = {names[graph_id]: s for graph_id, s in result.seconds.items()}
    return result


def blender_names(message: str, names: dict[str, str]) -> str:
    """``message`` with quoted graph ids replaced by the Blender node names they stand for."""
    for graph_id, name in names.items():
        if graph_id != name:
            message = message.replace(repr(graph_id), repr(name))
    return message


def _run(tree, graph, ids, executor: Executor, context, preview: bool) -> RunResult:
    graph.validate()
    absolute_paths(graph)
    photo = bound_photo(tree, graph, ids)
    with Progress(context) as progress:
        result = executor.run(graph, photo, progress.update, painted_images(tree), preview)
    bridge.write_image(graph.resolved_params(graph.output_node().id)["name"], result.output)
    write_preview(tree, ids, result)
    return result


def absolute_paths(graph) -> None:
    """Blender's file-relative paths (``//photo.jpg``) as real paths, for the engine."""
    for node in graph.nodes.values():
        for name, value in node.params.items():
            if name.endswith("path") and isinstance(value, str) and value.startswith("//"):
                node.params[name] = bpy.path.abspath(value)


def bound_photo(tree, graph, ids):
    """The pixels of the Blender image chosen on the Image nodes (one photo per run), or None.

    A node showing a Blender image reads it rather than its path: the path leaves ``graph``.
    """
    photo, source = None, None
    for node in tree.nodes:
        if getattr(node, "mm_type", "") != "image_input":
            continue
        image = node.blender_image
        if image is None:
            if not node.mm_path:
                raise MixmediaError(f"node {ids[node.name]!r} (Image): choose an image or set a file path")
            continue
        graph.nodes[ids[node.name]].params.pop("path", None)
        if source is not None and image != source:
            raise MixmediaError(f"node {ids[node.name]!r} (Image): a tree takes one photo, but it shows {image.name!r} and another "
                                f"Image node {source.name!r}")
        if photo is None:
            photo, source = bridge.read_image(image, f"node {ids[node.name]!r} (Image)"), image
    return photo


def tree_photo(tree):
    """The tree's photo as the engine sees it: the Image node's Blender image, else its file."""
    from mixmedia import engine

    from .convert import tree_to_graph

    graph, ids = tree_to_graph(tree)
    absolute_paths(graph)
    photo = bound_photo(tree, graph, ids)
    if photo is not None:
        return photo
    paths = [n.params.get("path", "") for n in graph.nodes.values() if n.type == "image_input"]
    if not any(paths):
        raise MixmediaError(f"tree {tree.name!r}: no Image node shows a photo")
    return engine.read(next(p for p in paths if p)).rgb


PAINTED_LEVELS = "painted_levels"


def painted_images(tree) -> dict:
    """The pixels of the Blender images that the tree's Painted Levels nodes name, by name."""
    images = {}
    for node in tree.nodes:
        name = getattr(node, "mm_image", "") if getattr(node, "mm_type", "") == PAINTED_LEVELS else ""
        if name and name in bpy.data.images:
            images[name] = bridge.read_image(bpy.data.images[name], f"node {node.name!r} (Painted Levels)")
    return images


def write_preview(tree, ids, result: RunResult) -> None:
    viewed = next((n for n in tree.nodes if getattr(n, "mm_view", False)), None)
    if viewed is None:
        return
    outputs = NODE_TYPES[viewed.mm_type].outputs
    if outputs:
        picture = to_picture(outputs[0].type, result.value(ids[viewed.name], outputs[0].name))
    else:  # the Output node shows the result itself
        picture = result.output
    bridge.write_image(PREVIEW_IMAGE, picture)


class Progress:
    """The executor's progress callback as Blender's progress indicator (no-ops headless)."""

    def __init__(self, context):
        self.window_manager = (context or bpy.context).window_manager

    def __enter__(self):
        self.window_manager.progress_begin(0, 1)
        return self

    def update(self, done: int, total: int, node_id: str) -> None:
        self.window_manager.progress_update(done / max(total, 1))

    def __exit__(self, *exc):
        self.window_manager.progress_end()


def request_update(tree) -> None:
    """Mark ``tree`` for an automatic evaluation once the edits stop; never evaluates here."""
    if not getattr(tree, "auto_update", False):
        return
    _pending.add(tree.name)
    if not bpy.app.timers.is_registered(_on_timer):
        bpy.app.timers.register(_on_timer, first_interval=UPDATE_DELAY)


def _on_timer():
    flush_pending()
    return None


def flush_pending() -> list[str]:
    """Evaluate every tree marked for update; an error is kept for the panel, never raised. Returns the names evaluated."""
    names = sorted(_pending)
    _pending.clear()
    for name in names:
        tree = bpy.data.node_groups.get(name)
        if tree is None:
            continue
        try:
            evaluate(tree, preview=True)
        except MixmediaError:
            pass  # kept in the tree's state and shown in the panel
    return names


def pending() -> frozenset[str]:
    return frozenset(_pending)
