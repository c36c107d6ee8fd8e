"""The benches' one way of timing: wall-clock seconds of each of a number of runs, with their median and floor.

The benches run as scripts (``python -m bench fuse``, or ``python bench/fuse.py``), so they import this as ``timing``.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from typing import Any, Callable


@dataclass
class Timing:
    """The seconds of each run and what the last run returned."""

    seconds: list[float]
    result: Any = None

    @property
    def median(self) -> float:
        return statistics.median(self.seconds)

    @property
    def floor(self) -> float:
        """The fastest run: the cost with the least interference from the rest of the machine."""
        return min(self.seconds)


def time_runs(run: Callable[[int], Any] | Callable[[], Any], runs: int, before: Callable[[], Any] | None = None,
              numbered: bool = False) -> Timing:
    """Time ``runs`` calls of ``run`` (``run(k)`` for the k-th if ``numbered``), ``before()`` untimed ahead of each."""
    seconds, result = [], None
    for k in range(runs):
        if before:
            before()
        start = time.perf_counter()
        result = run(k) if numbered else run()
        seconds.append(time.perf_counter() - start)
    return Timing(seconds, result)


def median_seconds(run: Callable[[], Any], runs: int, before: Callable[[], Any] | None = None) -> float:
    """The median wall-clock seconds of ``runs`` calls of ``run`` (``before()`` untimed ahead of each)."""
    return time_runs(run, runs, before).median


def seconds_of(run: Callable[[], Any]) -> float:
    """The wall-clock seconds of one call of ``run``."""
    return time_runs(run, 1).seconds[0]


def markdown_table(header: list[str], rows: list[list[Any]]) -> str:
    """``rows`` under ``header`` as a Markdown table, every cell as given (format numbers before)."""
    lines = [header, ["---"] * len(header), *rows]
    return "\n".join("| " + " | ".join(str(cell) for cell in line) + " |" for line in lines)
