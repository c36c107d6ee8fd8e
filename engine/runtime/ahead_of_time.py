"""The kernels compiled ahead of time into one extension module, so that a session's first render imports no numba.

A numba kernel loaded from numba's on-disk cache still costs a session about 0.7 s before its first call: numba's own
import and its typing and lowering registries, whatever the kernel. An extension module built by ``numba.pycc`` from
the same kernels imports in milliseconds and needs neither numba nor LLVM at run time, so
:mod:`mixmedia.engine.runtime.compiled` calls a kernel from this library when the library has the kernel's exact signature,
and numba's just-in-time kernel otherwise (a new signature, a library not built yet, or a platform without a C
compiler).

The library is built by the node layer's precompile command from every signature the bundled presets and the filters
call: by the install (setup.py runs ``precompile --into``), into the package's own folder :data:`SHIPPED_FOLDER`, which
the Blender extension's zips also fill; else, where the install could not build it, by ``precompile --ahead-of-time``,
which the command line starts through :func:`build_in_background` after a render that found no library, into the
user's cache folder. Either is named by a digest of the engine's sources, of the Python and of numpy's major version, so
an edited or upgraded install never loads a stale one. Its functions release the GIL, as the
just-in-time kernels do, so two row bands still run at once.

``MIXMEDIA_AHEAD_OF_TIME=off`` turns it off: kernels are numba's, and no library is built.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import shutil
import json
import os
import sys
import sysconfig
import time
from pathlib import Path

from . import machine

#: The environment variable that turns the library off (``off``) or names its folder (``MIXMEDIA_KERNEL_LIBRARY``).
SWITCH_VARIABLE = "MIXMEDIA_AHEAD_OF_TIME"
FOLDER_VARIABLE = "MIXMEDIA_KERNEL_LIBRARY"
#: The extension module's import name (``PyInit_<name>``), whatever its file is called.
MODULE_NAME = "mixmedia_kernels"
ENGINE = Path(__file__).resolve().parent.parent
#: The library an install or a zip ships, inside the package.
SHIPPED_FOLDER = Path(__file__).resolve().parent / "kernels"
#: Seconds after which a build that started and left no library is taken for dead and started again.
ABANDONED_AFTER = 3600
#: Seconds after which a build that failed is tried again (a compiler or setuptools may have been installed since).
RETRY_FAILED_AFTER = 7 * 24 * 3600
#: Seconds after which another digest's library that no process has loaded is deleted by the next build.
UNUSED_FOR = 30 * 24 * 3600


def enabled() -> bool:
    return os.environ.get(SWITCH_VARIABLE, "").strip().lower() not in ("off", "0", "false", "no")


def folder() -> Path:
    """Where libraries are kept: ``$MIXMEDIA_KERNEL_LIBRARY``, else the platform's user cache folder."""
    if os.environ.get(FOLDER_VARIABLE):
        return Path(os.environ[FOLDER_VARIABLE])
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "mixmedia" / "kernels"


def sources_digest() -> str:
    """A digest of everything a library's code depends on: the engine's sources, the Python, numpy's major version.

    Not numpy's full version: the install builds the library on the numpy pip picks for its build, and a Blender
    extension's on the build machine's, while the library then runs on the numpy of the user's environment (Blender
    brings its own). Its code calls numpy's C interface only through what numba's own compiled code uses, which numba
    keeps working across a major version's releases (its on-disk cache is not keyed by numpy's version at all)."""
    import numpy

    numpy_major = numpy.__version__.split(".")[0]
    digest = hashlib.sha256(f"{sys.implementation.cache_tag} {sysconfig.get_platform()} numpy {numpy_major}".encode())
    for path in sorted(ENGINE.rglob("*.py")):
        digest.update(path.relative_to(ENGINE).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:20]


def library_paths(digest: str, where: Path | None = None) -> tuple[Path, Path]:
    """The extension module and its manifest (which kernel each exported function is) for ``digest``, in ``where``
    (default: :func:`folder`)."""
    stem = (where or folder()) / f"kernels-{digest}"
    return stem.with_name(stem.name + importlib.machinery.EXTENSION_SUFFIXES[0]), stem.with_suffix(".json")


#: numba's names of the arrays seen so far, by dtype, dimensions and flags: a kernel is called with few kinds of array, and
#: naming one anew (numpy's ``dtype.name`` is slow Python) costs a small kernel's call more than its work.
_ARRAY_NAMES: dict[tuple, str | None] = {}
#: The same for numpy's scalars, by type.
_SCALAR_NAMES: dict[type, str] = {}


def type_name(value) -> str | None:
    """numba's name for the type of a kernel argument (``array(float32, 2d, C)``, ``int64``…), without numba; None for
    a value this library cannot tell (the call then goes to numba)."""
    import numpy as np

    if isinstance(value, np.ndarray):
        kind = (value.dtype, value.ndim, value.flags.num)  # the flags' bits: contiguity, alignment, writeability…
        if kind not in _ARRAY_NAMES:
            _ARRAY_NAMES[kind] = _array_name(value)
        return _ARRAY_NAMES[kind]
    if isinstance(value, (bool, np.bool_)):
        return "bool"
    if isinstance(value, int):
        return "int64"
    if isinstance(value, float):
        return "float64"
    if isinstance(value, np.generic):
        if type(value) not in _SCALAR_NAMES:
            _SCALAR_NAMES[type(value)] = value.dtype.name
        return _SCALAR_NAMES[type(value)]
    if isinstance(value, tuple) and value and all(type(item) is int for item in value):
        return f"UniTuple(int64 x {len(value)})"
    return None


def _array_name(value) -> str | None:
    flags = value.flags
    if not flags.aligned:
        return None
    layout = "C" if flags.c_contiguous else "F" if flags.f_contiguous else "A"
    name = f"array({value.dtype.name}, {value.ndim}d, {layout})"
    return name if flags.writeable else "readonly " + name


def signature_key(args) -> tuple | None:
    names = tuple(type_name(arg) for arg in args)
    return None if None in names else names


class Library:
    """A loaded library: each kernel (``module``, ``name``) with its compiled functions by signature."""

    def __init__(self, module, manifest: list[dict]):
        self.functions: dict[tuple[str, str], dict[tuple, object]] = {}
        for entry in manifest:
            kernel = self.functions.setdefault((entry["module"], entry["name"]), {})
            kernel[tuple(entry["args"])] = getattr(module, entry["export"])

    def kernel(self, module: str, name: str) -> dict[tuple, object]:
        return self.functions.get((module, name), {})


_loaded: list = []  # [Library | None] once looked for


def library() -> Library | None:
    """This install's library if it has been built (looked for once per session), else None."""
    if not _loaded:
        _loaded.append(_load() if enabled() else None)
    return _loaded[0]


def search_folders() -> list[Path]:
    """Where a library is looked for: ``$MIXMEDIA_KERNEL_LIBRARY`` alone where set, else the package's own folder, then
    the user's cache folder."""
    return [folder()] if os.environ.get(FOLDER_VARIABLE) else [SHIPPED_FOLDER, folder()]


def _load() -> Library | None:
    digest = sources_digest()
    found = [paths for paths in (library_paths(digest, where) for where in search_folders()) if all(p.is_file() for p in paths)]
    if not found:
        return None
    extension, manifest = found[0]
    try:
        entries = json.loads(manifest.read_text(encoding="utf-8"))
        spec = importlib.util.spec_from_file_location(MODULE_NAME, extension)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        library = Library(module, entries)
    except (OSError, ImportError, ValueError, KeyError, AttributeError):
        return None  # a damaged or foreign library: numba's kernels serve, as without one
    if time.time() - manifest.stat().st_mtime > UNUSED_FOR / 30:
        try:
            os.utime(manifest)  # in use: see prune()
        except OSError:
            pass  # a library shipped in a read-only install: no build prunes it
    return library


def export_name(module: str, name: str, index: int) -> str:
    return f"{module.rsplit('mixmedia.engine.', 1)[-1].replace('.', '_')}__{name}__{index}"


def build(dispatchers, digest: str) -> Path:
    """Compile every signature numba has compiled for ``dispatchers`` into this install's library; its path.

    Written beside its final name and renamed into place, manifest last, so a reader never loads half a library.
    """
    import warnings

    from numba.core.compiler import Flags
    import numba.pycc.compiler

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending-deprecation notice
        from numba.pycc import CC

    class GilFreeFlags(Flags):
        """pycc compiles with default flags, which hold the GIL; the kernels are declared ``nogil``."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.release_gil = True

    extension, manifest_path = library_paths(digest)
    extension.parent.mkdir(parents=True, exist_ok=True)
    scratch = extension.parent / f".build-{digest}-{os.getpid()}"
    scratch.mkdir(exist_ok=True)
    compiler = CC(MODULE_NAME)
    compiler.output_dir = str(scratch)
    compiler.verbose = False
    manifest = []
    for dispatcher in dispatchers:
        module, name = dispatcher.py_func.__module__, dispatcher.py_func.__name__
        for index, overload in enumerate(dispatcher.overloads.values()):
            symbol = export_name(module, name, index)
            compiler.export(symbol, overload.signature)(dispatcher.py_func)
            manifest.append({"module": module, "name": name, "args": [str(arg) for arg in overload.signature.args],
                             "export": symbol})
    original_flags = numba.pycc.compiler.Flags
    numba.pycc.compiler.Flags = GilFreeFlags
    try:
        compiler.compile()
    finally:
        numba.pycc.compiler.Flags = original_flags
    built = next(scratch.glob(MODULE_NAME + "*" + importlib.machinery.EXTENSION_SUFFIXES[0]))
    machine.replace(built, extension)
    partial = manifest_path.with_name(f".{manifest_path.name}.{os.getpid()}")
    partial.write_text(json.dumps(manifest, indent=1), encoding="utf-8")
    machine.replace(partial, manifest_path)
    shutil.rmtree(scratch, ignore_errors=True)
    prune(keep=digest)
    return extension


def prune(keep: str) -> list[Path]:
    """Delete the libraries of other digests (older sources, another Python or numpy) that no process has loaded for
    :data:`UNUSED_FOR` seconds; the files deleted. Loading a library refreshes its manifest's time (:func:`_load`), so
    another live install sharing the folder keeps its own."""
    deleted = []
    for manifest in folder().glob("kernels-*.json"):
        digest = manifest.stem.removeprefix("kernels-")
        try:
            if digest == keep or time.time() - manifest.stat().st_mtime < UNUSED_FOR:
                continue
            for path in folder().glob(f"kernels-{digest}*"):
                path.unlink()
                deleted.append(path)
        except OSError:
            continue  # loaded right now (Windows), or deleted by another process: kept, or gone anyway
    return deleted


def can_build() -> bool:
    """Whether numba.pycc can build here: it needs setuptools (or Python's old distutils) and a C compiler."""
    import subprocess  # here, not at the top: only a render that needed numba gets this far

    if not (importlib.util.find_spec("setuptools") or importlib.util.find_spec("distutils")):
        return False
    if sys.platform == "win32":
        return True  # MSVC is found by setuptools, not on PATH; a failed build is recorded
    if sys.platform == "darwin" and subprocess.run(["xcode-select", "-p"], capture_output=True).returncode != 0:
        return False  # /usr/bin/cc is then a stub that asks the user to install Apple's command line tools
    return any(shutil.which(name) for name in (os.environ.get("CC", "cc"), "gcc", "clang"))


def build_in_background(command: list[str]) -> bool:
    """Start ``command`` (the node layer's precompile, which runs every kernel and then :func:`build`) in a detached,
    low-priority process to build this install's library, unless it exists, is being built, failed to build here
    within :data:`RETRY_FAILED_AFTER`, or cannot be built here; whether one was started."""
    import subprocess

    if not enabled() or library() is not None or not can_build():
        return False
    digest = sources_digest()
    base = folder()
    marker = base / f"kernels-{digest}.started"
    failed = base / f"kernels-{digest}.failed"
    if failed.is_file() and time.time() - failed.stat().st_mtime < RETRY_FAILED_AFTER:
        return False
    try:
        base.mkdir(parents=True, exist_ok=True)
        if marker.is_file() and time.time() - marker.stat().st_mtime > ABANDONED_AFTER:
            marker.unlink()  # a build that died with its machine: try again
        with open(marker, "x", encoding="utf-8") as file:  # exclusive: one build per library, ever
            file.write(f"{os.getpid()}\n")
        log = open(base / f"kernels-{digest}.log", "w", encoding="utf-8")
    except OSError:
        return False
    failed.unlink(missing_ok=True)  # what failed may have been fixed since (a compiler or setuptools installed)
    options = {"stdin": subprocess.DEVNULL, "stdout": log, "stderr": subprocess.STDOUT, "cwd": str(base)}
    if sys.platform == "win32":
        options["creationflags"] = subprocess.DETACHED_PROCESS | subprocess.BELOW_NORMAL_PRIORITY_CLASS
    else:
        options["start_new_session"] = True  # the build lowers its own priority (precompile --ahead-of-time)
    with log:
        subprocess.Popen(command, **options)
    return True
