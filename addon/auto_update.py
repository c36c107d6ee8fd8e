"""Automatic re-evaluation, coalesced: an edit only marks its tree (:func:`request_update`); a timer evaluates it at
once, with the run on the worker thread (:func:`.evaluate.start_background`), and another looks in on the worker every
frame (:func:`step`) until nothing runs or is owed.

Where an edit's nodes were slow at full size, the first run is a quick look (:mod:`mixmedia.nodes.proxy`): only what
the edit changed, at a reduced size; the full-size run of the same tree follows once no newer edit waits. Edits made
while a run goes on wait for it and are evaluated together, as the tree stands then: while a slider is dragged, quick
looks follow one another, each of the slider's latest value, and a full-size run under way is told to stop before its
next node (what it finished is kept). Timers never fire headless, so :func:`step`, :func:`flush_pending` and
:func:`.evaluate.finish_background` are also plain calls.
"""

from __future__ import annotations

import bpy

from mixmedia.nodes.host_api import MixmediaError

from . import thumbnails
from . import state as states
from .binding import bind
from .evaluate import evaluate, finish_background, hand_over_sooner, report_bug, start_background

#: Seconds after an edit before its automatic evaluation starts: at the next turn of the event loop, once the updates of
#: one edit (which arrive together) are in.
UPDATE_DELAY = 0.0
#: Seconds between looks at the worker thread while it runs: a frame of a 60 Hz display.
POLL_INTERVAL = 1 / 60

#: keys of the trees marked for an automatic evaluation
_pending: set[str] = set()


def request_update(tree) -> None:
    """Mark ``tree`` for an automatic evaluation; never evaluates here. A full-size run under way, whose edit already
    had its quick look, is told to stop before its next node: the newer edit comes first."""
    if not getattr(tree, "auto_update", False):
        return
    tree_key = states.key(tree)
    _pending.add(tree_key)
    running = states.STATES[tree_key].running if tree_key in states.STATES else None
    if running is not None and not running.quick and states.STATES[tree_key].proxy.recorded is not None:
        running.cancelled = True
    if not bpy.app.timers.is_registered(_on_timer):
        bpy.app.timers.register(_on_timer, first_interval=UPDATE_DELAY)


def pending() -> frozenset[str]:
    """The names of the trees marked for an automatic evaluation."""
    return frozenset(tree.name for tree in map(states.tree_of, _pending) if tree is not None)


def _on_timer():
    flush_pending(background=True)
    _keep_polling()
    return None


def _keep_polling() -> None:
    if not bpy.app.timers.is_registered(_on_poll) and any(s.running or s.owed for s in states.STATES.values()):
        bpy.app.timers.register(_on_poll, first_interval=POLL_INTERVAL)


def _on_poll():
    return POLL_INTERVAL if step() else None


def step() -> bool:
    """One look at the worker: publish the runs it finished, start the ones asked for meanwhile (a tree's newest edit,
    else the full-size run it owes), redraw the editors if anything was published or progressed. Whether anything
    still runs or is owed."""
    before = progress()
    finished = finish_background(wait=False)
    flush_pending(background=True)
    if finished or progress() != before:
        redraw_editors()
    return any(s.running or s.owed for s in states.STATES.values())


def progress() -> dict[str, tuple]:
    """What the panels show of the runs: for each tree, which run goes on and how far it has come."""
    return {key: (id(s.running), s.running.fraction if s.running else None) for key, s in states.STATES.items()}


def redraw_editors() -> None:
    """The node editors (their panel shows the progress, the nodes their thumbnails) and the image editors (the
    result)."""
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type in ("NODE_EDITOR", "IMAGE_EDITOR"):
                area.tag_redraw()


def flush_pending(background: bool = False) -> list[str]:
    """Evaluate every tree marked for update (``background``: on the worker thread, a quick look first where it is
    worth it; a tree still running there stays marked), then start the full-size runs owed by trees with no newer
    edit; an error is kept for the panel, never raised. Returns the names started."""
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
                start_edit(tree)
            else:
                evaluate(tree, preview=True)
        except MixmediaError:
            pass  # kept in the tree's state and shown in the panel
        except Exception as error:  # the other trees go on
            report_bug(states.state(tree), error)
    if background:
        names += start_owed()
    return names


def start_edit(tree) -> None:
    """Bind ``tree`` and start its run on the worker: a quick look if the edit's nodes were slow, else the full size."""
    tree_state = states.state(tree)
    try:
        binding = bind(tree)
    except MixmediaError as error:
        tree_state.error = str(error)
        raise
    quick = tree_state.proxy.worth_it(binding.graph, binding.photo, binding.images, binding.targets)
    start_background(tree, quick=quick, binding=binding)


def start_owed() -> list[str]:
    """Start the full-size runs owed by trees that have nothing running and no newer edit waiting."""
    names = []
    for tree_key, tree_state in list(states.STATES.items()):
        if not tree_state.owed or tree_state.running or tree_key in _pending:
            continue
        tree = states.tree_of(tree_key)
        if tree is None:  # deleted since
            tree_state.owed = None
            continue
        names.append(tree.name)
        start_background(tree, binding=tree_state.owed)
    return names


@bpy.app.handlers.persistent
def forget_trees(*_args) -> None:
    """Before another file is loaded: let the worker finish, then forget every tree's state and
    pending update (their trees are gone; nothing is written into the new file)."""
    for tree_state in states.STATES.values():
        if tree_state.running is not None:
            tree_state.running.thread.join()
    hand_over_sooner(False)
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
