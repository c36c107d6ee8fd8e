"""Automatic evaluations on a worker thread, so the editor stays responsive: Blender's data is read before (the photo's pixels,
the graph) and written after (the images), on Blender's own thread; only the executor (and the previews' numpy) runs
on the worker. :mod:`.auto_update` starts them and looks in on them with a timer."""

from __future__ import annotations

import threading
import traceback
from dataclasses import dataclass

import numpy as np

from mixmedia.nodes import RunResult
from mixmedia.nodes.host_api import MixmediaError

from . import state as states
from .binding import Prepared, blender_names, prepare
from .results import node_pictures, write_results
from .state import TreeState

@dataclass
class BackgroundRun:
    """An automatic evaluation running on a worker thread (kept in its tree's state)."""

    prepared: Prepared
    thread: threading.Thread | None = None
    result: RunResult | None = None
    pictures: dict[str, np.ndarray] | None = None  # the nodes' previews, made on the worker too
    error: Exception | None = None  # a MixmediaError for the panel, or a bug
    fraction: float = 0.0  # of the nodes done, shown in the panel

    def progress(self, done: int, total: int, node_id: str) -> None:
        self.fraction = done / max(total, 1)


def start_background(tree) -> None:
    """Run an automatic (preview) evaluation of ``tree`` on a worker thread; :func:`finish_background` writes its images."""
    tree_state = states.state(tree)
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


def finish_background(tree=None, wait: bool = True) -> list[str]:
    """Write the results of the worker's finished runs (of ``tree``, or all; ``wait`` for running ones).
    A failure is kept for the panel, never raised. Returns the names of the trees finished."""
    finished = []
    for tree_key, tree_state in list(states.STATES.items()):
        run = tree_state.running
        if run is None or (tree is not None and tree_key != states.identifier(tree)):
            continue
        if wait:
            run.thread.join()
        elif run.thread.is_alive():
            continue
        tree_state.running = None
        target = states.tree_of(tree_key)
        try:
            if run.error is not None:
                raise run.error
            if target is not None:
                write_results(target, run.prepared, run.result, run.pictures)
        except MixmediaError as error:
            tree_state.error = blender_names(str(error), run.prepared.names)
        except Exception as error:
            report_bug(tree_state, error)
        if target is not None:
            finished.append(target.name)
    return finished


def report_bug(tree_state: TreeState, error: Exception) -> None:
    """An error that is not bad input: in the panel, and in full on the console."""
    tree_state.error = f"internal error: {error.__class__.__name__}: {error} (see the console)"
    traceback.print_exception(error)
