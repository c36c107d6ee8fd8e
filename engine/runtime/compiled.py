"""numba as mixmedia uses it: kernels compiled on first use, cached on disk, run over row bands by two threads at once.

``import numba`` costs about half a second, so :func:`compiled` defers it: a kernel is a
:class:`LazyKernel` until the first call of any kernel of its module, which compiles (or loads
from numba's on-disk cache) every kernel of that module and puts the compiled functions in the
module's namespace, where kernels calling kernels find them. Listing nodes or printing help never
imports numba.

Kernels take ``first, last`` (a band of rows) as their last arguments and release the GIL, so
:func:`in_bands` can run two halves of an image at the same time on plain threads — no numba
threading layer to be missing or to abort on concurrent calls (Blender runs its own threads).

The cache: numba writes it into ``__pycache__`` beside the module when that folder is writable (an
editable install, a wheel installed by the user), else into its user-wide folder
(``~/.cache/numba``); ``$NUMBA_CACHE_DIR``, where set, is used instead of both. Either way the next session
loads the kernels instead of compiling them. The Blender extension ships that cache, compiled for numba's portable
CPU target (``generic``) and named in :data:`SHIPPED_TARGET_FILE`, so even its first render loads its kernels
(see ``mixmedia.nodes.apps.precompile``), also where ``$NUMBA_CACHE_DIR`` is set (the shipped files are copied there).
Blender unpacks the extension's wheels into the user's own extensions folder, never into a system repository's.

Faster still, once built: the library compiled ahead of time (:mod:`.ahead_of_time`) serves the kernels for the
signatures it holds without importing numba at all; numba serves a module as soon as one of its kernels is called
with a signature the library lacks.
"""

from __future__ import annotations

import os
import sys
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

from . import ahead_of_time, machine


class LazyKernel:
    """A kernel not compiled yet: calling it compiles its whole module's kernels, then runs the compiled one."""

    def __init__(self, function):
        self.function = function
        self.__name__ = function.__name__
        self.__doc__ = function.__doc__

    def __call__(self, *args):
        return compile_module(self.function.__globals__)[self.__name__](*args)


class AheadOfTimeKernel:
    """A kernel served by the library compiled ahead of time (:mod:`.ahead_of_time`) for the signatures it holds;
    a call with any other signature compiles the module with numba, which then serves every kernel of the module."""

    def __init__(self, function, by_signature: dict):
        self.function = function
        self.by_signature = by_signature
        self.__name__ = function.__name__
        self.__doc__ = function.__doc__

    def __call__(self, *args):
        compiled_function = self.by_signature.get(ahead_of_time.signature_key(args))
        if compiled_function is None:
            _ahead_of_time_misses.append(f"{self.function.__module__}.{self.__name__}")
            return compile_with_numba(self.function.__globals__)[self.__name__](*args)
        _ahead_of_time_calls[self.function.__module__ + "." + self.__name__] = True
        return compiled_function(*args)


_lock = threading.Lock()
#: The numba dispatchers compiled so far, in order (for :func:`cache_report`).
_dispatchers: list = []
#: Kernels called from the library compiled ahead of time, and kernels called with a signature it lacks.
_ahead_of_time_calls: dict[str, bool] = {}
_ahead_of_time_misses: list[str] = []


def compiled(function) -> LazyKernel:
    """Declare a numba kernel (``njit``, on-disk cache, no GIL); it is compiled on first use."""
    return LazyKernel(function)


def homed(kernel, namespace: dict) -> bool:
    """Whether ``kernel`` is defined in the module of ``namespace`` (not imported into it from another)."""
    return kernel.function.__globals__ is namespace


def compile_module(namespace: dict) -> dict:
    """Replace every LazyKernel in a module's ``namespace`` by the library's kernel when a library compiled ahead of
    time is installed, else by its numba dispatcher; the namespace."""
    with _lock:
        pending = {name: value for name, value in namespace.items() if isinstance(value, LazyKernel) and homed(value, namespace)}
        library = ahead_of_time.library() if pending else None
        if library is not None:
            for name, kernel in pending.items():
                namespace[name] = AheadOfTimeKernel(kernel.function, library.kernel(kernel.function.__module__, name))
    if pending and library is None:
        return compile_with_numba(namespace)
    return take_imported(namespace, compile_module)


def compile_with_numba(namespace: dict) -> dict:
    """Replace every kernel of a module's ``namespace`` not yet numba's by its numba dispatcher (numba's compiled code
    calls other kernels through the module's globals, so they must all be numba's); the namespace."""
    with _lock:
        pending = {name: value for name, value in namespace.items()
                   if isinstance(value, (LazyKernel, AheadOfTimeKernel)) and homed(value, namespace)}
        if pending:
            _use_shipped_target()
            from numba import njit

            for name, kernel in pending.items():
                namespace[name] = _njit(njit, kernel.function)
                _dispatchers.append(namespace[name])
    return take_imported(namespace, compile_with_numba)


def take_imported(namespace: dict, compile_home) -> dict:
    """Bind the kernels ``namespace`` imported from other modules to what ``compile_home`` made of them in their own
    module (whose globals their compiled code reads: compiled there, they call their neighbours)."""
    for name, value in list(namespace.items()):
        if isinstance(value, (LazyKernel, AheadOfTimeKernel)) and not homed(value, namespace):
            namespace[name] = compile_home(value.function.__globals__)[value.function.__name__]
    return namespace


def cache_report() -> dict[str, tuple[int, int]]:
    """Each kernel called so far through numba (``module.name``) with how many of its signatures numba loaded from its
    cache and how many it had to compile."""
    report = {}
    for dispatcher in _dispatchers:
        stats = dispatcher.stats
        if stats.cache_hits or stats.cache_misses:
            name = f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__name__}"
            report[name] = (sum(stats.cache_hits.values()), sum(stats.cache_misses.values()))
    return report


def ahead_of_time_report() -> tuple[list[str], list[str]]:
    """The kernels called so far from the library compiled ahead of time, and those called with a signature it lacks."""
    return sorted(_ahead_of_time_calls), sorted(set(_ahead_of_time_misses))


def dispatchers() -> list:
    """The numba dispatchers compiled so far (what :func:`.ahead_of_time.build` compiles)."""
    return list(_dispatchers)


#: Written by the extension build beside this module when it ships the kernels precompiled: the numba CPU target they
#: were compiled for (numba finds a cached kernel only for the target it was compiled for).
SHIPPED_TARGET_FILE = os.path.join(os.path.dirname(__file__), "precompiled_kernels.txt")


def _use_shipped_target() -> None:
    """Compile for the target the shipped kernels were compiled for, unless the user chose one (or numba runs already)."""
    if os.path.isfile(SHIPPED_TARGET_FILE) and "numba" not in sys.modules:
        with open(SHIPPED_TARGET_FILE, encoding="utf-8") as file:
            os.environ.setdefault("NUMBA_CPU_NAME", file.read().strip())
        _seed_numba_cache_dir()


def _seed_numba_cache_dir() -> None:
    """Where ``$NUMBA_CACHE_DIR`` is set (farms and containers set it to a writable cache), numba looks for kernels there
    only, never in the shipped cache beside the modules, so a fresh node would compile every kernel: copy the shipped
    files there first, each to the folder numba's user-provided locator gives its module's folder, where it then also
    keeps what it compiles. Files already there are left alone."""
    import hashlib
    import shutil
    from pathlib import Path

    root = os.environ.get("NUMBA_CACHE_DIR")
    if not root:
        return
    engine = Path(os.path.abspath(os.path.dirname(__file__))).parent  # the kernels live all over the engine's folders
    for cache in engine.rglob("__pycache__"):
        source_folder = str(cache.parent)
        target = Path(root) / f"{cache.parent.name}_{hashlib.sha1(source_folder.encode()).hexdigest()}"
        for shipped in cache.glob("*.nb[ic]"):
            if not (target / shipped.name).exists():
                target.mkdir(parents=True, exist_ok=True)
                partial = target / f".{shipped.name}.{os.getpid()}"
                shutil.copyfile(shipped, partial)
                machine.replace(partial, target / shipped.name)


def _njit(njit, function):
    try:
        return njit(cache=True, nogil=True, fastmath=False)(function)
    except RuntimeError as error:  # numba: "cannot cache function …: no locator available"
        warnings.warn(f"mixmedia: numba cannot cache {function.__name__} ({error}); compiling each session")
        return njit(cache=False, nogil=True, fastmath=False)(function)


#: Bands of at least this many rows are split in two halves run at once (:func:`in_bands`).
TWO_BANDS_ROWS = 128
#: The second thread (none on a single core).
_WORKER = ThreadPoolExecutor(1, thread_name_prefix="mixmedia-bands") if machine.usable_cores() > 1 else None
#: Whether work is split over the two threads: on more than one core, unless the process was given one core's share.
_split = [_WORKER is not None]


def use_threads(count: int) -> None:
    """Give the kernels ``count`` threads' share of the machine (a batch worker's share of its cores): with one, no
    work is split, so that two workers on two cores do not run four threads."""
    _split[0] = _WORKER is not None and count > 1


def two_threads() -> bool:
    """Whether the work asked for on this thread is split over two threads."""
    return _split[0] and not getattr(_alone, "on", False)


#: ``on`` for the threads within :func:`on_one_thread`
_alone = threading.local()


@contextmanager
def on_one_thread():
    """Within it, the work asked for on this thread is not split: a small picture gains less from a second thread than
    it costs in hand-overs, and a thread that computes behind an interface leaves the other core to its drawing."""
    before = getattr(_alone, "on", False)
    _alone.on = True
    try:
        yield
    finally:
        _alone.on = before


def at_once(first, second) -> tuple:
    """first() here and second() on the worker thread, at the same time; both results."""
    if not two_threads():
        return first(), second()
    pending = _WORKER.submit(second)
    return first(), pending.result()


def in_bands(kernel, first: int, last: int, *args) -> None:
    """kernel(*args, first, last) for a kernel whose rows first..last−1 are independent: in two
    halves at once if they are many."""
    if not two_threads() or last - first < TWO_BANDS_ROWS:
        kernel(*args, first, last)
    else:
        middle = (first + last) // 2
        at_once(lambda: kernel(*args, first, middle), lambda: kernel(*args, middle, last))
