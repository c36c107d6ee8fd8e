"""One evaluation of a Mixed Media tree in Blender, in three steps, each written once:

1. **bind** (:func:`.binding.bind`, on Blender's thread): the tree and the Blender images its nodes show become a
   graph, validated (:mod:`.convert`), and the pictures it binds (:mod:`.bridge`);
2. **run** (:func:`run`, on any thread): the tree's executor (:mod:`.state` keeps it, with its caches, between runs;
   the same Executor the command line uses) runs the graph, then the nodes that ran get their thumbnails' pixels
   (numpy only);
3. **publish** (:func:`.publish.publish`, on Blender's thread): the Output node's image, the stages' multilayer
   image, the viewed node's image, the nodes' thumbnails and timings go into Blender.

:func:`evaluate` takes the three in a row on Blender's thread (Evaluate called from Python, Bake Levels). Evaluate
pressed in the interface and auto update (:mod:`.auto_update`) take the same three with the run on a worker thread, so
that the editor stays responsive: :func:`start_background` binds and starts the run, :func:`finish_background` publishes
it; a run asked to stop (``cancelled``) stops before its next node. Either way an error names the nodes as Blender shows
them.

Auto update may start a *quick* run first (:class:`mixmedia.nodes.proxy.Proxy`): only what the edit changed, at a
reduced size, on the last full-size run's outputs. Its result is published into the Output node's image, grown to full
size, with the thumbnails of the nodes it ran; the tree then owes the full-size run of the same binding
(``TreeState.owed``), which auto update starts once no newer edit waits.
"""

from __future__ import annotations

import sys
import threading
import traceback
from dataclasses import dataclass

import numpy as np

from mixmedia.nodes import Executor, RunResult
from mixmedia.nodes.host_api import MixmediaError
from mixmedia.nodes.proxy import Proxy

from . import state as states
from . import thumbnails
from .binding import Binding, bind, blender_names
from .progress import Progress
from .bridge import Pixels
from .publish import output_pixels, publish, publish_quick


def evaluate(tree, context=None, preview: bool = False) -> RunResult:
    """Run ``tree`` and write its result into the Output node's image; raise MixmediaError, touching nothing, on bad input.

    ``preview`` (auto update) fuses in the fast mode. An automatic evaluation still running on the worker thread is
    finished first.
    """
    finish_background(tree)
    tree_state = states.state(tree)
    tree_state.owed = None
    binding = None
    try:
        binding = bind(tree)
        with Progress(context) as progress:
            result, pictures = run(tree_state.executor, binding, progress.update, preview)
        tree_state.proxy.record(binding.graph, binding.photo, binding.images, result)
        return publish(tree, binding, result, pictures)
    except MixmediaError as error:
        tree_state.error = blender_names(str(error), binding.names if binding else {})
        raise MixmediaError(tree_state.error) from None


def run(executor: Executor, binding: Binding, progress, preview: bool) -> tuple[RunResult, dict[str, np.ndarray]]:
    """The tree's executor on the bound graph, and the thumbnails' pixels (node key -> rows) of the nodes that ran or had
    none, if the tree shows thumbnails. Reads nothing of Blender's: any thread."""
    result = executor.run(binding.graph, binding.photo, progress, binding.images, preview, targets=binding.targets)
    return result, pictures_of(binding, result)


def run_quick(proxy: Proxy, binding: Binding, progress) -> tuple[RunResult, dict[str, np.ndarray]]:
    """The quick look at the bound graph's edit (:meth:`Proxy.run`), and the thumbnails of the nodes it ran. Any thread."""
    result = proxy.run(binding.graph, binding.photo, binding.images, progress, targets=binding.targets)
    return result, pictures_of(binding, result)


def pictures_of(binding: Binding, result: RunResult) -> dict[str, np.ndarray]:
    pictured = set(result.ran) | binding.unpictured if binding.show_previews else set()
    return thumbnails.pictures(binding.graph, binding.keys, result, pictured)


@dataclass
class BackgroundRun:
    """An automatic evaluation running on a worker thread (kept in its tree's state)."""

    binding: Binding
    thread: threading.Thread | None = None
    result: RunResult | None = None
    pictures: dict[str, np.ndarray] | None = None  # the nodes' thumbnails, made on the worker too
    ready: Pixels | None = None  # the Output node's pixels as Blender stores them, made on the worker too
    error: Exception | None = None  # a MixmediaError for the panel, or a bug
    fraction: float = 0.0  # of the nodes done, shown in the panel
    node: str = ""  # the graph id of the node running
    cancelled: bool = False  # asked to stop (Esc): the run stops before its next node
    quick: bool = False  # a quick look at an edit (reduced size), its full-size run to follow

    def progress(self, done: int, total: int, node_id: str) -> None:
        if self.cancelled:
            raise MixmediaError(CANCELLED)
        self.fraction, self.node = done / max(total, 1), node_id


#: The interpreter's switch interval while a run goes on the worker thread. Blender's thread calls into Python many times
#: a frame (panels, nodes, polls, timers), each time waiting for the worker to let go of the interpreter: up to 5 ms
#: with Python's usual interval, so a few calls take a frame's time.
SWITCH_INTERVAL = 0.0005
#: the interval to restore once no run goes on (None: none changed)
_usual_interval: list[float | None] = [None]


def hand_over_sooner(running: bool) -> None:
    """The short switch interval while a run goes on the worker (``running``), the usual one once none does."""
    if running and _usual_interval[0] is None:
        _usual_interval[0] = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL)
    elif not running and _usual_interval[0] is not None:
        sys.setswitchinterval(_usual_interval[0])
        _usual_interval[0] = None


#: The error a cancelled run ends with (the tree keeps the result it had).
CANCELLED = "Evaluate cancelled: the previous result is kept"


def start_background(tree, preview: bool = True, quick: bool = False, binding: Binding | None = None) -> BackgroundRun:
    """Bind ``tree`` (unless given its ``binding``) and run it (as a preview, for auto update; ``quick``: its quick look)
    on a worker thread; :func:`finish_background` publishes the result."""
    tree_state = states.state(tree)
    try:
        binding = binding or bind(tree)
    except MixmediaError as error:
        tree_state.error = str(error)
        raise
    background = BackgroundRun(binding, quick=quick)
    tree_state.owed = None

    def work():
        try:
            if quick:
                background.result, background.pictures = run_quick(tree_state.proxy, binding, background.progress)
            else:
                background.result, background.pictures = run(tree_state.executor, binding, background.progress, preview)
                tree_state.proxy.record(binding.graph, binding.photo, binding.images, background.result)
            background.ready = output_pixels(binding, background.result, quick)
        except Exception as error:  # reported on Blender's thread by finish_background
            background.error = error

    background.thread = threading.Thread(target=work, name=f"mixmedia-{tree.name}", daemon=True)
    tree_state.running = background
    hand_over_sooner(True)
    background.thread.start()
    return background


def finish_background(tree=None, wait: bool = True) -> list[str]:
    """Publish the worker's finished runs (of ``tree``, or all; ``wait`` for running ones).
    A failure is kept for the panel, never raised. Returns the names of the trees finished."""
    finished = []
    for tree_key, tree_state in list(states.STATES.items()):
        background = tree_state.running
        if background is None or (tree is not None and tree_key != states.identifier(tree)):
            continue
        if wait:
            background.thread.join()
        elif background.thread.is_alive():
            continue
        tree_state.running = None
        target = states.tree_of(tree_key)
        try:
            if background.error is not None:
                raise background.error
            if target is not None and background.quick:
                publish_quick(target, background.binding, background.pictures, background.ready)
                tree_state.owed = background.binding
            elif target is not None:
                publish(target, background.binding, background.result, background.pictures, background.ready)
        except MixmediaError as error:
            tree_state.error = "" if str(error) == CANCELLED else blender_names(str(error), background.binding.names)
        except Exception as error:
            report_bug(tree_state, error)
        if target is not None:
            finished.append(target.name)
    hand_over_sooner(any(s.running is not None for s in states.STATES.values()))
    return finished


def report_bug(tree_state: states.TreeState, error: Exception) -> None:
    """An error that is not bad input: in the panel, and in full on the console."""
    tree_state.error = f"internal error: {error.__class__.__name__}: {error} (see the console)"
    traceback.print_exception(error)
