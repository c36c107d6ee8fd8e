"""Make mixmedia run in this Python as it runs on Windows or macOS (``MIXMEDIA_PLATFORM_SHAPE=windows|macos``).

Put this folder first on ``PYTHONPATH``: in every Python started with it (the CLI, Dask's workers, bpy's render),
mixmedia's code finds missing what that platform lacks. Windows: ``os.sysconf``, ``sched_getaffinity``, ``fork``,
``getuid``, ``getloadavg``, ``killpg`` and their kin, the ``resource``, ``fcntl``, ``termios``, ``pwd`` and ``grp`` modules,
and ``/proc``; macOS: ``sched_getaffinity`` and ``/proc``. Both start processes by ``spawn``; on Windows ``os.sep`` is a
backslash.

What is taken away is taken away from mixmedia's code (the files under ``$MIXMEDIA_PLATFORM_SOURCE``), reached directly
or through the standard library: the libraries it uses pick their backend for the machine they run on (locket takes
msvcrt where fcntl is missing, psutil calls each system's API), and on Linux their Linux backend stands in for it.
"""

import builtins
import os
import sys
import sysconfig

SHAPE = os.environ.get("MIXMEDIA_PLATFORM_SHAPE", "")
SOURCES = tuple(os.path.join(os.environ.get("MIXMEDIA_PLATFORM_SOURCE", "/nonexistent"), layer) + os.path.sep
                for layer in ("engine", "nodes", "addon"))
STANDARD_LIBRARY = sysconfig.get_paths()["stdlib"] + os.path.sep

MISSING = {
    "windows": ("sysconf", "sysconf_names", "sched_getaffinity", "sched_setaffinity", "fork", "forkpty", "getuid", "geteuid",
                "getgid", "getegid", "getloadavg", "killpg", "getpgid", "setsid", "getppid_unix"),
    "macos": ("sched_getaffinity", "sched_setaffinity"),
}
MISSING_MODULES = {"windows": {"resource", "fcntl", "termios", "pwd", "grp"}, "macos": set()}


def asked_by_mixmedia(depth: int) -> bool:
    """Whether the code asking (past the standard library's frames) is mixmedia's own."""
    frame = sys._getframe(depth + 1)
    while frame is not None:
        filename = frame.f_code.co_filename
        if filename.startswith(SOURCES):
            return True
        standard = filename.startswith(STANDARD_LIBRARY) and not any(f"{os.path.sep}{folder}{os.path.sep}" in filename
                                                                      for folder in ("site-packages", "dist-packages"))
        if not (standard or filename.startswith("<frozen") or filename == __file__):
            return False
        frame = frame.f_back
    return False


def remove_names(names) -> None:
    """Take ``names`` out of ``os``; only mixmedia's code finds them missing (module ``__getattr__``, PEP 562)."""
    removed = {name: getattr(os, name) for name in names if hasattr(os, name)}
    for name in removed:
        delattr(os, name)

    def lookup(name):
        if name in removed and not asked_by_mixmedia(1):
            return removed[name]
        raise AttributeError(f"module 'os' has no attribute {name!r}")

    os.__getattr__ = lookup
    if "sched_getaffinity" in removed and hasattr(os, "process_cpu_count"):
        os.process_cpu_count = os.cpu_count  # Python 3.13+ on a system without affinity (its os module defines it so)


def remove_modules(names) -> None:
    real_import = builtins.__import__

    def shaped_import(name, globals=None, locals=None, fromlist=(), level=0):
        if level == 0 and name.split(".")[0] in names and asked_by_mixmedia(1):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return real_import(name, globals, locals, fromlist, level)

    builtins.__import__ = shaped_import


def hide_proc() -> None:
    import io

    real_open, real_os_open, real_listdir, real_scandir, real_stat = builtins.open, os.open, os.listdir, os.scandir, os.stat

    def refused(path) -> bool:
        if isinstance(path, int):
            return False
        try:
            text = os.fsdecode(path)
        except TypeError:
            return False
        return (text == "/proc" or text.startswith("/proc/")) and asked_by_mixmedia(2)

    def guarded(function):
        def shaped(path=".", *args, **kwargs):
            if refused(path):
                raise FileNotFoundError(2, f"No such file or directory (no /proc on {SHAPE})", os.fsdecode(path))
            return function(path, *args, **kwargs)
        return shaped

    builtins.open = io.open = guarded(real_open)
    os.open, os.listdir, os.scandir, os.stat = (guarded(real_os_open), guarded(real_listdir), guarded(real_scandir),
                                                guarded(real_stat))


def shape(name: str) -> None:
    import multiprocessing

    remove_names(MISSING[name])
    remove_modules(MISSING_MODULES[name])
    hide_proc()
    if name == "windows":
        os.sep = "\\"
    multiprocessing.set_start_method("spawn", force=True)


if SHAPE:
    shape(SHAPE)
