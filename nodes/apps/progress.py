"""Long work shown on the terminal, as tqdm draws it there (and only there: on no terminal, nothing): the nodes of a
render as they run (:class:`ProgressBar`), the photos of a batch or the frames of a sequence as they are done
(:class:`CountBar`)."""

from __future__ import annotations

import sys


class ProgressBar:
    """A ``progress(done, total, label)`` callback as a terminal bar (tqdm; silent when stderr is no terminal, or with
    ``shown=False``). ``labels`` names what it is called with (:func:`node_labels` for the executor's node ids; a label
    it does not name shows as "done"); without them a label shows as it is. ``title`` heads the bar."""

    def __init__(self, labels: dict[str, str] | None = None, title: str = "", shown: bool = True):
        self._bar = None  # tqdm's own rule, a bar on a terminal only, without importing tqdm where it would be silent
        if shown and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=len(labels) if labels else None, file=sys.stderr, leave=False)
        self._labels = labels
        self._title = f"{title} " if title else ""

    def update(self, done: int, total: int, label: str) -> None:
        if self._bar is None:
            return
        self._bar.total = total
        self._bar.n = done
        self._bar.set_description(self._title + (label if self._labels is None else self._labels.get(label, "done")))
        self._bar.refresh()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.close()


class CountBar:
    """One bar over ``total`` things (``unit``: photo, frame) done one after another, with the failures counted."""

    def __init__(self, total: int | None, unit: str, leave: bool = True):
        from tqdm import tqdm

        self._bar = tqdm(total=total, unit=unit, file=sys.stderr, disable=None, desc=f"{unit}s", leave=leave)
        self._failed = 0

    def count(self, failed: bool = False) -> None:
        self._failed += failed
        if self._failed:
            self._bar.set_postfix(failed=self._failed)
        self._bar.update(1)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._bar.close()
