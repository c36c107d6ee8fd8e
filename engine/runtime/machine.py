"""What mixmedia asks of the machine, asked the same way on Linux, Windows and macOS.

Memory, usable cores, processes, termination signals and file replacement are answered here
and nowhere else (tests/test_portable.py walks the source and fails on a Unix-only name outside this
module). psutil answers what it can, with wheels for every platform and Python the extension ships
on; the standard library answers the rest, with a fallback that works everywhere.
"""

from __future__ import annotations

import errno
import os
import signal
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import psutil

from ..errors import MixmediaError

#: On Windows a file another program holds open (an image viewer, Blender showing the image) cannot be replaced; the
#: holder often lets go within a moment, so a replacement is tried again this many times, this many seconds apart.
REPLACE_ATTEMPTS = 10
REPLACE_PAUSE = 0.2
#: File names Windows keeps for devices, whatever their extension (``CON.png`` is the console).
WINDOWS_DEVICE_NAMES = frozenset({"CON", "PRN", "AUX", "NUL", *(f"COM{n}" for n in range(1, 10)),
                                  *(f"LPT{n}" for n in range(1, 10))})


def on_windows() -> bool:
    return sys.platform == "win32"


def total_memory() -> int:
    """Bytes of physical memory."""
    return psutil.virtual_memory().total


def available_memory() -> int:
    """Bytes a new allocation can take without the machine swapping."""
    return psutil.virtual_memory().available


def usable_cores() -> int:
    """The cores this process may run on: its CPU affinity where the system has one (Linux, Windows), else all."""
    try:
        return max(1, len(psutil.Process().cpu_affinity()))
    except (AttributeError, NotImplementedError, psutil.Error, OSError):  # macOS has no affinity
        return os.cpu_count() or 1


def peak_memory() -> int:
    """Bytes of this process's largest resident set so far (since :func:`reset_peak_memory`, where it resets)."""
    try:
        with open("/proc/self/status") as status:  # Linux: the high-water mark, which reset_peak_memory resets
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    info = psutil.Process().memory_info()
    if hasattr(info, "peak_wset"):  # Windows
        return info.peak_wset
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # macOS counts bytes


def reset_peak_memory() -> bool:
    """Start :func:`peak_memory`'s count afresh from now where the system allows it (Linux); False where it cannot."""
    try:
        with open("/proc/self/clear_refs", "w") as refs:
            refs.write("5")
        return True
    except OSError:
        return False


def cpu_seconds(children: bool = False) -> float:
    """CPU seconds (user and system) this process has used, and with ``children`` those of its ended child processes
    (not counted on Windows)."""
    times = psutil.Process().cpu_times()
    total = times.user + times.system
    if children:
        total += getattr(times, "children_user", 0.0) + getattr(times, "children_system", 0.0)
    return total


def lower_priority() -> None:
    """Let every other process of the machine go first (a background build must not slow the user's render)."""
    process = psutil.Process()
    try:
        process.nice(psutil.BELOW_NORMAL_PRIORITY_CLASS if on_windows() else 10)
    except (psutil.Error, OSError):
        pass


#: glibc's mallopt parameters, and the largest block its adaptive threshold would serve from the heap (64-bit).
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD, ADAPTIVE_MMAP_MAX = -1, -3, 32 * 1024 * 1024


def reuse_freed_memory() -> bool:
    """Undo ``MALLOC_TRIM_THRESHOLD_`` in this process, as a ``dask worker``'s nanny sets it for its workers: it turns
    off glibc's adaptive mmap threshold, so that every block above 128 KiB is mapped afresh and unmapped when freed, and
    each image-sized array is then zeroed page by page again (a third more CPU per 1 MP photo). Blocks up to 32 MiB
    come from the heap again, as under glibc's defaults. Only on Linux with glibc, and only where that variable is set;
    whether anything was changed."""
    if not sys.platform.startswith("linux") or "MALLOC_TRIM_THRESHOLD_" not in os.environ:
        return False
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return False  # not glibc (musl): the variable means nothing there
    return bool(libc.mallopt(M_MMAP_THRESHOLD, ADAPTIVE_MMAP_MAX) and libc.mallopt(M_TRIM_THRESHOLD, 2 * ADAPTIVE_MMAP_MAX))


def resident_memory(pid: int | None = None) -> int:
    """Bytes resident now in process ``pid`` (default: this one)."""
    return psutil.Process(pid).memory_info().rss


def kill(pid: int) -> None:
    """Stop process ``pid`` at once, giving it no chance to clean up (SIGKILL; TerminateProcess on Windows)."""
    psutil.Process(pid).kill()


def termination_signals() -> tuple[signal.Signals, ...]:
    """The signals by which a user or a farm asks a render to stop: SIGTERM everywhere, SIGBREAK (Ctrl-Break) on
    Windows, SIGHUP (the terminal closed) where it exists."""
    names = ("SIGTERM", "SIGBREAK", "SIGHUP")
    return tuple(getattr(signal, name) for name in names if hasattr(signal, name))


@contextmanager
def on_termination(handler):
    """Call ``handler(signum, frame)`` when the process is asked to stop (:func:`termination_signals`) while inside;
    outside the main thread (where Python cannot take signals) nothing is installed."""
    previous = {}
    try:
        for number in termination_signals():
            try:
                previous[number] = signal.signal(number, handler)
            except ValueError:  # not the main thread
                break
        yield
    finally:
        for number, old in previous.items():
            signal.signal(number, old)


def replace(source, target) -> None:
    """Move file or folder ``source`` onto ``target`` in one step (:func:`os.replace`).

    On Windows, a target another program holds open refuses to be replaced; the move is tried again for a
    couple of seconds, then refused with an error that says so. Elsewhere a refusal is reported at once.
    """
    attempts = REPLACE_ATTEMPTS if on_windows() else 1
    for attempt in range(attempts):
        try:
            os.replace(source, target)
            return
        except PermissionError as refused:
            if attempt + 1 == attempts:
                held = " (another program may hold it open: close it and try again)" if on_windows() else ""
                raise MixmediaError(f"{target}: cannot replace it: {refused.strerror or refused}{held}") from refused
            time.sleep(REPLACE_PAUSE)


def name_problem(name: str) -> str | None:
    """Why ``name`` cannot be a file's name on Windows (a device name, a trailing dot or space), or None."""
    stem = name.split(".")[0].rstrip(" ").upper()
    if stem in WINDOWS_DEVICE_NAMES:
        return f"{stem} is a device name on Windows, not a file"
    if name.endswith((".", " ")):
        return "Windows drops a trailing dot or space from a file name"
    return None


#: The longest file name the file systems users write to hold (ext4, APFS, NTFS: 255 bytes or UTF-16 units).
NAME_MAX = 255


def check_output_name(path: Path) -> None:
    """Refuse an output whose name no file system holds (longer than :data:`NAME_MAX`), or, on Windows, a name Windows
    cannot hold as a file (:func:`name_problem`)."""
    name = Path(path).name
    length = len(name.encode("utf-16-le")) // 2 if on_windows() else len(os.fsencode(name))
    if length > NAME_MAX:
        raise MixmediaError(f"{path}: the file name is too long ({length} {'characters' if on_windows() else 'bytes'}; "
                            f"at most {NAME_MAX}); choose a shorter name")
    problem = name_problem(name) if on_windows() else None
    if problem:
        raise MixmediaError(f"{path}: {problem}; choose another name")


def case_collisions(paths) -> list[tuple[Path, Path]]:
    """Pairs of ``paths`` that differ only in letter case: one file on Windows and macOS, so one would overwrite
    the other."""
    seen: dict[str, Path] = {}
    pairs = []
    for path in map(Path, paths):
        key = str(path).casefold()
        if key in seen and seen[key] != path:
            pairs.append((seen[key], path))
        seen.setdefault(key, path)
    return pairs


def foreign_path_problem(path: str) -> str | None:
    """Why ``path`` cannot name a file here, having been written on Windows (``C:\\photos\\x.png``,
    ``\\\\server\\share\\x.png``) and read elsewhere, or None."""
    text = str(path)
    drive = len(text) > 2 and text[0].isalpha() and text[1] == ":" and text[2] in "\\/"
    if (drive or text.startswith("\\\\")) and not on_windows():
        return "is a Windows path, which this machine cannot open"
    return None


def is_full_disk(error: OSError) -> bool:
    """Whether ``error`` says the disk (or the user's quota) is full."""
    return error.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC))


def cpu_model() -> str:
    """The processor's name as its maker gives it, for reports (bench/): Linux says it in /proc/cpuinfo, macOS through
    sysctl, Windows through the platform module; elsewhere the architecture."""
    import platform
    import subprocess

    if sys.platform.startswith("linux"):
        try:
            names = [line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("model name")]
        except OSError:
            names = []
        if names:
            return names[0]
    elif sys.platform == "darwin":
        try:
            return subprocess.run(["sysctl", "-n", "machdep.cpu.brand_string"], capture_output=True, text=True,
                                  check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            pass
    return platform.processor() or platform.machine()


def run_on_a_terminal(argv: list[str], env: dict | None = None, columns: int = 100) -> int:
    """Run ``argv`` with its standard error on a pseudo-terminal ``columns`` wide, as in a user's terminal (where
    progress bars are drawn), what it writes read and dropped; its exit status. Where the system has no pseudo-terminals
    (Windows) its standard error goes nowhere, and no bar is drawn."""
    import subprocess

    try:
        import fcntl
        import pty
        import struct
        import termios
    except ImportError:
        return subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env).returncode
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    with subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=follower, env=env) as process:
        os.close(follower)
        try:
            while os.read(leader, 4096):
                pass
        except OSError:  # EIO: the process closed the terminal
            pass
    os.close(leader)
    return process.returncode


def process_tag(pid: int | None = None) -> str:
    """A name for process ``pid`` (default: this one) that no later process shares: its id and when it started (ms)."""
    process = psutil.Process(pid)
    return f"{process.pid}-{round(process.create_time() * 1000)}"


def is_running(tag: str) -> bool:
    """Whether the process :func:`process_tag` named is still running (not one that took its id after it ended)."""
    try:
        pid, started = (int(part) for part in tag.split("-"))
        return abs(int(process_tag(pid).split("-")[1]) - started) <= 1000
    except (ValueError, psutil.Error):
        return False
