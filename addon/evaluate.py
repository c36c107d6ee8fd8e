"""Evaluating a tree on Blender's thread: one persistent Executor per tree (:mod:`.state`), the graph and images it
binds read from Blender (:mod:`.binding`), its results written into ``bpy.data.images`` (:mod:`.results`)."""

from __future__ import annotations

from mixmedia.nodes import RunResult
from mixmedia.nodes.host_api import MixmediaError

from .binding import blender_names, prepare
from .progress import Progress
from .results import write_results
from .state import state
from .worker import finish_background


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
        return write_results(tree, prepared, result)
    except MixmediaError as error:
        tree_state.error = blender_names(str(error), prepared.names if prepared else {})
        raise MixmediaError(tree_state.error) from None
