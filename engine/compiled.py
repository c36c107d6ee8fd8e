"""numba as mixmedia uses it: kernels cached on disk, run over row bands by two threads at once.

Kernels take ``first, last`` (a band of rows) as their last arguments and release the GIL, so
:func:`in_bands` can run two halves of an image at the same time on plain threads — no numba
threading layer to be missing or to abort on concurrent calls (Blender runs its own threads).
"""

from __future__ import annotations

import os
import warnings
from concurrent.futures import ThreadPoolExecutor

from numba import njit


def compiled(function):
    """``njit`` with an on-disk cache; without one (no writable cache folder) it compiles on every start."""
    try:
        return njit(cache=True, nogil=True, fastmath=False)(function)
    except RuntimeError as error:  # numba: "cannot cache function …: no locator available"
        warnings.warn(f"mixmedia: numba cannot cache {function.__name__} ({error}); compiling each session")
        return njit(cache=False, nogil=True, fastmath=False)(function)


#: Bands of at least this many rows are split in two halves run at once (:func:`in_bands`).
TWO_BANDS_ROWS = 128
#: The second thread (none on a single core).
_WORKER = ThreadPoolExecutor(1, thread_name_prefix="mixmedia-bands") if (os.cpu_count() or 1) > 1 else None


def two_threads() -> bool:
    return _WORKER is not None


def at_once(first, second) -> tuple:
    """first() here and second() on the worker thread, at the same time; both results."""
    if _WORKER is None:
        return first(), second()
    pending = _WORKER.submit(second)
    return first(), pending.result()


def in_bands(kernel, first: int, last: int, *args) -> None:
    """kernel(*args, first, last) for a kernel whose rows first..last−1 are independent: in two
    halves at once if they are many."""
    if _WORKER is None or last - first < TWO_BANDS_ROWS:
        kernel(*args, first, last)
    else:
        middle = (first + last) // 2
        at_once(lambda: kernel(*args, first, middle), lambda: kernel(*args, middle, last))
