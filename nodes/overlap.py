"""Two nodes of a one-shot run at once: a filter paints while the rest of the graph goes on.

A render's nodes use both cores only in parts (a medium's strokes, a solver's passes, in two bands); in between one
core waits. The media of a graph depend on the photo alone, so while one node runs, the next filter in the run's order
whose inputs are made may paint beside it. At most two run at once, and at most one of them is not a filter (a
filter is an array-in/array-out function; other nodes may keep work arrays across calls, such as the Poisson
solver's). A node starts in the run's order, as soon as its inputs are made, so the images alive at once are those
of the order plus at most the one painting made ahead of its turn; and only where two paintings' working sets fit
well within the memory budget (:func:`allowed`): a large photo runs one node at a time, as before.
"""

from __future__ import annotations

import contextvars
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from typing import Any, Callable

from ..engine.runtime import tiles
from ..engine.runtime.compiled import two_threads
from .graph import Graph
from .node_types import NODE_TYPES

#: The working set of a medium painting a photo, bytes a pixel, generously (the default preset's whole render peaks
#: at about 100 bytes a pixel): two run at once only while twice this times the pixels fits in a quarter of the budget.
PAINTING_BYTES_PER_PIXEL = 200

Job = Callable[[], tuple[dict[str, Any], float]]


#: The tag of a node type that runs only on the host's own thread (Blender's compositor): a graph with one runs a node
#: at a time, on the caller's thread.
HOST_THREAD = "host_thread"


def allowed(image, graph: Graph) -> bool:
    """Whether a run of ``graph`` on ``image`` (the photo bound to it; None: not known) may overlap its nodes: two
    threads' worth of cores, two paintings of it well within the memory budget, and no node that needs the host's
    thread."""
    if image is None or not two_threads():
        return False
    if any(HOST_THREAD in NODE_TYPES[node.type].tags for node in graph.nodes.values()):
        return False
    return 2 * PAINTING_BYTES_PER_PIXEL * image.shape[0] * image.shape[1] <= tiles.current_budget() / 4


def run_overlapped(order: list[str], graph: Graph, begin: Callable[[str], Job | None],
                   end: Callable[[str, dict[str, Any], float], None], progress=None) -> None:
    """Run ``order``'s nodes, two at once where :mod:`this module <.overlap>` allows: ``begin(node)`` (on this thread,
    once its inputs are made) gives the job that evaluates it, or None when its outputs are in place already;
    ``end(node, outputs, seconds)`` (on this thread too) takes what the job gave. A job's error is raised once the
    other running job has finished."""
    pending, made = list(order), set()
    running: dict[Future, tuple[str, bool]] = {}
    with ThreadPoolExecutor(2, thread_name_prefix="mixmedia-nodes") as pool:
        while pending or running:
            while (node_id := _startable(pending, made, running, graph)) is not None:
                pending.remove(node_id)
                if progress:
                    progress(len(made), len(order), node_id)
                job = begin(node_id)
                if job is None:
                    made.add(node_id)
                    continue
                running[pool.submit(contextvars.copy_context().run, job)] = (node_id, _is_filter(graph, node_id))
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                node_id, _ = running.pop(future)
                if future.exception() is not None:
                    wait(running)
                    raise future.exception()
                end(node_id, *future.result())
                made.add(node_id)


def _startable(pending: list[str], made: set, running: dict, graph: Graph) -> str | None:
    """The first of ``pending`` in order that may start now (its inputs made, a thread free, and not a second
    non-filter), or None."""
    if len(running) >= 2:
        return None
    others_running = any(not is_filter for _, is_filter in running.values())
    for node_id in pending:
        if all(src in made for src, _ in graph.nodes[node_id].inputs.values()):
            if not (others_running and not _is_filter(graph, node_id)):
                return node_id
    return None


def _is_filter(graph: Graph, node_id: str) -> bool:
    node = graph.nodes[node_id]
    return not node.muted and "filter" in NODE_TYPES[node.type].tags
