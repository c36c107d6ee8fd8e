"""The volatile state of each Mixed Media tree: its executor (with the caches), last error, node timings, the run on
the worker thread, the quick looks at its edits (:mod:`mixmedia.nodes.proxy`), and whether it is being built. None of it goes into the .blend.

A tree is known by one key, the persistent identifier property ``mm_identifier`` (Animation Nodes keys its trees
the same way): given the first time the tree is evaluated or built, saved with the file and unchanged by a rename,
unlike the tree's memory address or name. A duplicated tree carries its original's identifier; whichever of the
two asks second is given a new one. Reading (:func:`identifier`, :func:`lookup`) never writes the tree, so panels and
node drawing may call it.

A node's thumbnail and timing are keyed the same way, by the node's own ``mm_identifier`` (:func:`node_keys`), so a
renamed node keeps them and a node given another's old name does not take them over.
"""

from __future__ import annotations

import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import bpy

from mixmedia.nodes import Executor
from mixmedia.nodes.proxy import Proxy

#: The tree's and each node's property that holds its key (declared with their other properties).
IDENTIFIER = "mm_identifier"


@dataclass
class TreeState:
    executor: Executor = field(default_factory=Executor)
    error: str = ""
    seconds: dict[str, float] = field(default_factory=dict)  # node key -> seconds of its last run
    running: Any = None  # an evaluate.BackgroundRun while an automatic evaluation runs on the worker thread
    proxy: Proxy = field(default_factory=Proxy)  # quick looks at the edits, at a reduced size (auto update)
    owed: Any = None  # the binding.Binding a quick look was shown for, whose full-size run is still to come


#: tree key -> its state
STATES: dict[str, TreeState] = {}
#: tree key -> memory address of the tree last seen with it, to tell a duplicated tree from its original
_holders: dict[str, int] = {}
#: keys of the trees being built (their update waits for the end)
_building: set[str] = set()


def identifier(holder) -> str:
    """The key of a tree or node as stored ("" if it never had one); writes nothing."""
    return getattr(holder, IDENTIFIER, "")


def key(tree) -> str:
    """The tree's key, first given one if it has none or holds a duplicated tree's (writes the tree: not while drawing)."""
    current = identifier(tree)
    holder = _holders.get(current)
    if not current or (holder not in (None, tree.as_pointer()) and _held_by_another(current, holder)):
        current = uuid.uuid4().hex
        setattr(tree, IDENTIFIER, current)
    _holders[current] = tree.as_pointer()
    return current


def _held_by_another(tree_key: str, pointer: int) -> bool:
    return any(t.as_pointer() == pointer and identifier(t) == tree_key for t in bpy.data.node_groups)


def tree_of(tree_key: str):
    """The tree whose key is ``tree_key``, or None (deleted, or another file loaded)."""
    return next((t for t in bpy.data.node_groups if identifier(t) == tree_key), None)


def state(tree) -> TreeState:
    return STATES.setdefault(key(tree), TreeState())


def lookup(tree) -> TreeState | None:
    """The tree's state if it has one; writes nothing."""
    return STATES.get(identifier(tree)) if identifier(tree) else None


def node_keys(tree) -> dict[str, str]:
    """Blender node name -> the node's key, for every node with one to hold; a node is first given one if it has none or
    shares one with a node before it (its copy: Shift+D and paste copy properties, and put the copy last). Writes the
    nodes: not while drawing."""
    keys: dict[str, str] = {}
    taken: set[str] = set()
    for node in tree.nodes:
        if not hasattr(node, IDENTIFIER):  # frames, reroutes
            continue
        current = identifier(node)
        if not current or current in taken:
            current = uuid.uuid4().hex
            setattr(node, IDENTIFIER, current)
        keys[node.name] = current
        taken.add(current)
    return keys


def node_seconds(node) -> float | None:
    tree_state = lookup(node.id_data)
    return tree_state.seconds.get(identifier(node)) if tree_state and identifier(node) else None


def progress(tree) -> float | None:
    """How far the tree's automatic evaluation on the worker has come (0..1), or None if none runs."""
    tree_state = lookup(tree)
    run = tree_state.running if tree_state else None
    return run.fraction if run else None


@contextmanager
def building(tree):
    """Create many nodes and links in ``tree`` without the tree's update running after each of them (Blender runs it
    after every node, socket and link, and it looks at every link: quadratic); it runs once at the end."""
    tree_key = key(tree)
    _building.add(tree_key)
    try:
        yield tree
    finally:
        _building.discard(tree_key)
        tree.update()


def is_building(tree) -> bool:
    return identifier(tree) in _building


def forget() -> None:
    """Forget every tree (another file is loading)."""
    STATES.clear()
    _holders.clear()
    _building.clear()
