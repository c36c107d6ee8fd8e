"""Evaluating a tree: one persistent Executor per tree, results into ``bpy.data.images``.

Everything volatile — executors (with their caches), last errors, node timings — lives in Python
dicts keyed by the tree's pointer, never in the .blend. Automatic re-evaluation is coalesced: a
change only marks the tree, and a timer evaluates once the edits stop, on a worker thread so the
editor stays responsive: Blender's data is read before (the photo's pixels, the graph) and written
after (the images), on Blender's own thread; only the executor runs on the worker. Timers never
fire headless, so :func:`flush_pending` and :func:`finish_background` are also plain calls.
"""

from __future__ import annotations

import threading
import traceback
from dataclasses import dataclass, field

import bpy
import numpy as np

from mixmedia.engine.errors import MixmediaError
from mixmedia.nodes import Executor, Graph, RunResult
from mixmedia.nodes.preview import to_picture
from mixmedia.nodes.registry import NODE_TYPES

from . import bridge, compositor, previews

PREVIEW_IMAGE = "MM Preview"
#: Seconds of quiet after an edit before an automatic evaluation.
UPDATE_DELAY = 0.3


@dataclass
class Prepared:
    """What a run needs from Blender, read on Blender's thread: the graph and the images it binds."""

    graph: Graph
    ids: dict[str, str]  # Blender node name -> graph id
    photo: np.ndarray | None
    images: dict[str, np.ndarray]
    viewed: str | None = None  # graph id of the node whose View is on
    show_previews: bool = True  # the tree's Previews toggle when the run was prepared
    unpictured: frozenset[str] = frozenset()  # graph ids of the nodes that had no preview then

    @property
    def names(self) -> dict[str, str]:
        return {graph_id: name for name, graph_id in self.ids.items()}

    @property
    def targets(self) -> list[str]:
        """What the executor runs besides the Output node's inputs: the viewed node, even if unconnected."""
        return [self.viewed] if self.viewed else []


@dataclass
class BackgroundRun:
    """An automatic evaluation running on a worker thread (kept in its tree's state: STATES is keyed
    by the tree's pointer, which a rename does not change)."""

    prepared: Prepared
    thread: threading.Thread | None = None
    result: RunResult | None = None
    pictures: dict[str, np.ndarray] | None = None  # the nodes' previews, made on the worker too
    error: Exception | None = None  # a MixmediaError for the panel, or a bug
    fraction: float = 0.0  # of the nodes done, shown in the panel

    def progress(self, done: int, total: int, node_id: str) -> None:
        self.fraction = done / max(total, 1)


@dataclass
class TreeState:
    executor: Executor = field(default_factory=Executor)
    error: str = ""
    seconds: dict[str, float] = field(default_factory=dict)  # Blender node name -> seconds of its last run
    running: BackgroundRun | None = None  # an automatic evaluation on the worker thread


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
    An automatic evaluation still running on the worker thread is finished first.
    """
    finish_background(tree)
    tree_state = state(tree)
    prepared = None
    try:
        prepared = prepare(tree)
        with Progress(context) as progress:
            result = tree_state.executor.run(prepared.graph, prepared.photo, progress.update, prepared.images, preview,
                                             targets=prepared.targets)
        return _finish(tree, prepared, result)
    except MixmediaError as error:
        tree_state.error = blender_names(str(error), prepared.names if prepared else {})
        raise MixmediaError(tree_state.error) from None


def prepare(tree) -> Prepared:
    """The tree's graph, validated, with the photo and painted images it binds (on Blender's thread)."""
    from .convert import tree_to_graph

    graph, ids = tree_to_graph(tree)
    try:
        graph.validate()
        absolute_paths(graph)
        viewed = next((ids[n.name] for n in tree.nodes if getattr(n, "mm_view", False) and n.name in ids), None)
        unpictured = frozenset(ids[n.name] for n in tree.nodes if n.name in ids and previews.get(n) is None)
        return Prepared(graph, ids, bound_photo(tree, graph, ids), painted_images(tree), viewed, tree.show_previews, unpictured)
    except MixmediaError as error:
        raise MixmediaError(blender_names(str(error), {graph_id: name for name, graph_id in ids.items()})) from None


def node_pictures(prepared: Prepared, result: RunResult) -> dict[str, np.ndarray]:
    """The previews of the nodes that ran or had none, if the tree shows previews (numpy only: any thread)."""
    if not prepared.show_previews:
        return {}
    return previews.pictures(prepared.graph, prepared.names, result, set(result.ran) | prepared.unpictured)


def _finish(tree, prepared: Prepared, result: RunResult, pictures: dict[str, np.ndarray] | None = None) -> RunResult:
    """Write a run's images, previews and timings (on Blender's thread)."""
    graph = prepared.graph
    output = graph.resolved_params(graph.output_node().id)
    bridge.write_image(output["name"], result.output)
    if output["layers"]:
        compositor.write_stages_image(f"{output['name']} Layers", graph, result)
    write_preview(prepared, result)
    previews.show(tree, node_pictures(prepared, result) if pictures is None else pictures)
    tree_state = state(tree)
    tree_state.error = ""
    tree_state.seconds = {prepared.names[graph_id]: s for graph_id, s in result.seconds.items()}
    return result


def blender_names(message: str, names: dict[str, str]) -> str:
    """``message`` with quoted graph ids replaced by the Blender node names they stand for."""
    for graph_id, name in names.items():
        if graph_id != name:
            message = message.replace(repr(graph_id), repr(name))
    return message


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
    flush_pending(background=True)
    return None


#: Seconds between looks at the worker thread while it runs.
POLL_INTERVAL = 0.1


def _on_poll():
    """Finish the runs the worker completed, start those asked for meanwhile, redraw the node
    editors (their panel shows the progress); stop once nothing runs."""
    finish_background(wait=False)
    flush_pending(background=True)
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "NODE_EDITOR":
                area.tag_redraw()
    return POLL_INTERVAL if any(s.running for s in STATES.values()) else None


def progress(tree) -> float | None:
    """How far the tree's automatic evaluation on the worker has come (0..1), or None if none runs."""
    tree_state = STATES.get(tree.as_pointer())
    run = tree_state.running if tree_state else None
    return run.fraction if run else None


def flush_pending(background: bool = False) -> list[str]:
    """Evaluate every tree marked for update (``background``: on the worker thread; a tree still
    running there stays marked); an error is kept for the panel, never raised. Returns the names started."""
    names = []
    for name in sorted(_pending):
        tree = bpy.data.node_groups.get(name)
        if tree is not None and background and state(tree).running:
            continue
        _pending.discard(name)
        if tree is None:
            continue
        names.append(name)
        try:
            if background:
                start_background(tree)
            else:
                evaluate(tree, preview=True)
        except MixmediaError:
            pass  # kept in the tree's state and shown in the panel
        except Exception as error:  # the other trees go on
            _report_bug(state(tree), error)
    return names


def _report_bug(tree_state: TreeState, error: Exception) -> None:
    """An error that is not bad input: in the panel, and in full on the console."""
    tree_state.error = f"internal error: {error.__class__.__name__}: {error} (see the console)"
    traceback.print_exception(error)


def start_background(tree) -> None:
    """Run an automatic (preview) evaluation of ``tree`` on a worker thread; :func:`finish_background` writes its images."""
    tree_state = state(tree)
    try:
        prepared = prepare(tree)
    except MixmediaError as error:
        tree_state.error = str(error)
        raise
    run = BackgroundRun(prepared)

    def work():
        try:
            run.result = tree_state.executor.run(prepared.graph, prepared.photo, run.progress, prepared.images, preview=True,
                                                 targets=prepared.targets)
            run.pictures = node_pictures(prepared, run.result)
        except Exception as error:  # reported on Blender's thread by finish_background
            run.error = error

    run.thread = threading.Thread(target=work, name=f"mixmedia-{tree.name}", daemon=True)
    tree_state.running = run
    run.thread.start()
    if not bpy.app.timers.is_registered(_on_poll):
        bpy.app.timers.register(_on_poll, first_interval=POLL_INTERVAL)


def finish_background(tree=None, wait: bool = True) -> list[str]:
    """Write the results of the worker's finished runs (of ``tree``, or all; ``wait`` for running ones).
    A failure is kept for the panel, never raised. Returns the names of the trees finished."""
    finished = []
    for key, tree_state in list(STATES.items()):
        run = tree_state.running
        if run is None or (tree is not None and key != tree.as_pointer()):
            continue
        if wait:
            run.thread.join()
        elif run.thread.is_alive():
            continue
        tree_state.running = None
        target = next((t for t in bpy.data.node_groups if t.as_pointer() == key), None)
        try:
            if run.error is not None:
                raise run.error
            if target is not None:
                _finish(target, run.prepared, run.result, run.pictures)
        except MixmediaError as error:
            tree_state.error = blender_names(str(error), run.prepared.names)
        except Exception as error:
            _report_bug(tree_state, error)
        if target is not None:
            finished.append(target.name)
    return finished


def pending() -> frozenset[str]:
    return frozenset(_pending)


@bpy.app.handlers.persistent
def forget_trees(*_args) -> None:
    """Before another file is loaded: let the worker finish, then forget every tree's state and
    pending update (their trees are gone; nothing is written into the new file)."""
    for tree_state in STATES.values():
        if tree_state.running is not None:
            tree_state.running.thread.join()
    STATES.clear()
    _pending.clear()
    previews.forget()
    for timer in (_on_timer, _on_poll):
        if bpy.app.timers.is_registered(timer):
            bpy.app.timers.unregister(timer)


def register() -> None:
    if forget_trees not in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.append(forget_trees)


def unregister() -> None:
    if forget_trees in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(forget_trees)
    forget_trees()
