"""Automatic re-evaluation, coalesced: an edit only marks its tree (:func:`request_update`); a timer evaluates once the
edits stop, with the run on the worker thread (:func:`.evaluate.start_background`), and another looks in on the worker
until nothing runs. Timers never fire headless, so :func:`flush_pending` and :func:`.evaluate.finish_background` are
also plain calls.
"""

from __future__ import annotations

import bpy

from mixmedia.nodes.host_api import MixmediaError

from . import thumbnails
from . import state as states
from .evaluate import evaluate, finish_background, report_bug, start_background

#: Seconds of quiet after an edit before an automatic evaluation.
UPDATE_DELAY = 0.3
#: Seconds between looks at the worker thread while it runs.
POLL_INTERVAL = 0.1

#: keys of the trees marked for an automatic evaluation
_pending: set[str] = set()


def request_update(tree) -> None:
    """Mark ``tree`` for an automatic evaluation once the edits stop; never evaluates here."""
    if not getattr(tree, "auto_update", False):
        return
    _pending.add(states.key(tree))
    if not bpy.app.timers.is_registered(_on_timer):
        bpy.app.timers.register(_on_timer, first_interval=UPDATE_DELAY)


def pending() -> frozenset[str]:
    """The names of the trees marked for an automatic evaluation."""
    return frozenset(tree.name for tree in map(states.tree_of, _pending) if tree is not None)


def _on_timer():
    flush_pending(background=True)
    return None


def _on_poll():
    """Finish the runs the worker completed, start those asked for meanwhile, redraw the node
    editors (their panel shows the progress); stop once nothing runs."""
    finish_background(wait=False)
    flush_pending(background=True)
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "NODE_EDITOR":
                area.tag_redraw()
    return POLL_INTERVAL if any(s.running for s in states.STATES.values()) else None


def flush_pending(background: bool = False) -> list[str]:
    """Evaluate every tree marked for update (``background``: on the worker thread; a tree still
    running there stays marked); an error is kept for the panel, never raised. Returns the names started."""
    marked = {}
    for tree_key in list(_pending):
        tree = states.tree_of(tree_key)
        if tree is None:  # deleted since
            _pending.discard(tree_key)
        else:
            marked[tree_key] = tree
    names = []
    for tree_key, tree in sorted(marked.items(), key=lambda item: item[1].name):
        if background and states.state(tree).running:
            continue
        _pending.discard(tree_key)
        names.append(tree.name)
        try:
            if background:
                start_background(tree)
                if not bpy.app.timers.is_registered(_on_poll):
                    bpy.app.timers.register(_on_poll, first_interval=POLL_INTERVAL)
            else:
                evaluate(tree, preview=True)
        except MixmediaError:
            pass  # kept in the tree's state and shown in the panel
        except Exception as error:  # the other trees go on
            report_bug(states.state(tree), error)
    return names


@bpy.app.handlers.persistent
def forget_trees(*_args) -> None:
    """Before another file is loaded: let the worker finish, then forget every tree's state and
    pending update (their trees are gone; nothing is written into the new file)."""
    for tree_state in states.STATES.values():
        if tree_state.running is not None:
            tree_state.running.thread.join()
    states.forget()
    _pending.clear()
    thumbnails.forget()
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
