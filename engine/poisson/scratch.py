"""The memory of the multigrid solver: the work arrays of past solves, kept and lent to the next ones."""

from __future__ import annotations

import threading


class Scratch:
    """The levels of past solves, one per depth of the hierarchy, lent to the next solves.

    Fresh memory is slow: the first write to each page of a new array costs more than a pass over
    it, so a solve on new arrays takes markedly longer (``bench/fuse.py``: "new work arrays").
    Previews re-fuse the stages of one graph over and over, each stage on its own crop, so the level
    at each depth is kept at the largest size seen and cut down for smaller solves (its ``fit``):
    one hierarchy's worth of memory (about 13 bytes a pixel of the largest solve) stays alive until
    :meth:`clear`, or until :data:`MAX_IDLE` solves in a row have used less than a quarter of it (the
    photo got smaller: the big arrays are let go). Thread-safe: a solve that finds a depth's level
    lent out, or too small, makes a new one.

    A level is anything with ``depth``, ``cells`` (in use) and ``capacity`` (kept) — the
    multigrid's levels (:class:`~.multigrid.Grid`).
    """

    #: Solves in a row that may leave a kept level three-quarters unused before it is let go.
    MAX_IDLE = 8

    def __init__(self) -> None:
        self._free: dict = {}  # depth -> the level kept there
        self._idle: dict[int, int] = {}  # depth -> solves in a row that used < 1/4 of its kept level
        self._lock = threading.Lock()

    def lend(self, depth: int):
        """The level kept at ``depth``, taken out of the pool (None if there is none)."""
        with self._lock:
            return self._free.pop(depth, None)

    def give_back(self, levels: list) -> None:
        """Keep these levels (a finished solve's) where they are bigger than those kept; let a kept
        level go once it has been mostly idle for MAX_IDLE solves."""
        with self._lock:
            used = {level.depth: level for level in levels}
            for depth in set(used) | set(self._free):  # a depth this solve did not reach was idle too
                level = used.get(depth)
                busy = level is not None and 4 * level.cells >= level.capacity
                self._idle[depth] = 0 if busy else self._idle.get(depth, 0) + 1
                kept = self._free.get(depth)
                if level is not None and (kept is None or kept.capacity < level.capacity):
                    self._free[depth] = kept = level
                if self._idle[depth] > self.MAX_IDLE and kept is not None:
                    del self._free[depth]  # the next solve makes one of its own size
                    self._idle[depth] = 0

    def clear(self) -> None:
        with self._lock:
            self._free, self._idle = {}, {}


#: The pool every multigrid solve borrows from.
SCRATCH = Scratch()


def release_scratch() -> None:
    """Free the work arrays kept from the last multigrid solves (see :class:`Scratch`)."""
    SCRATCH.clear()
