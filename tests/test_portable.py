"""No Unix-only name in mixmedia's code outside engine/runtime/machine.py, the one module that asks the machine.

Windows has no ``os.sysconf``, ``/proc``, ``fcntl``…; macOS has no ``/proc`` or ``sched_getaffinity``. A use of one
anywhere else crashes a render there (as ``os.sysconf`` once did on every Windows render), so the source is walked here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SOURCE = Path(__file__).resolve().parent.parent
LAYERS = ("engine", "nodes", "addon", "bench")
MACHINE = SOURCE / "engine" / "runtime" / "machine.py"

UNIX_ONLY_ATTRIBUTES = {
    "os": {"sysconf", "sysconf_names", "confstr", "sched_getaffinity", "sched_setaffinity", "fork", "forkpty", "getuid",
           "geteuid", "getgid", "getegid", "getloadavg", "killpg", "getpgid", "setsid", "kill", "replace", "wait4", "nice"},
    "signal": {"SIGKILL", "SIGHUP", "SIGALRM", "SIGQUIT", "SIGUSR1", "SIGUSR2", "SIGCHLD", "SIGPIPE", "alarm", "setitimer",
               "pthread_kill", "siginterrupt"},
}
UNIX_ONLY_MODULES = {"resource", "fcntl", "termios", "pwd", "grp", "pty", "posix"}
UNIX_ONLY_PATHS = ("/proc", "/dev/shm", "/tmp/", "/sys/fs")


def sources() -> list[Path]:
    return sorted(p for layer in LAYERS for p in (SOURCE / layer).rglob("*.py") if p != MACHINE)


def unix_only_uses(tree: ast.AST) -> list[tuple[int, str]]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            if node.attr in UNIX_ONLY_ATTRIBUTES.get(node.value.id, ()):
                found.append((node.lineno, f"{node.value.id}.{node.attr}"))
        elif isinstance(node, ast.ImportFrom) and node.module in UNIX_ONLY_ATTRIBUTES and node.level == 0:
            found += [(node.lineno, f"from {node.module} import {a.name}") for a in node.names
                      if a.name in UNIX_ONLY_ATTRIBUTES[node.module]]
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            modules = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            found += [(node.lineno, f"import {m}") for m in modules if m.split(".")[0] in UNIX_ONLY_MODULES
                      and getattr(node, "level", 0) == 0]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.startswith(UNIX_ONLY_PATHS):
            found.append((node.lineno, repr(node.value)))
    return found


@pytest.mark.parametrize("path", sources(), ids=lambda p: str(p.relative_to(SOURCE)))
def test_no_unix_only_name_outside_the_machine_module(path):
    uses = unix_only_uses(ast.parse(path.read_text(encoding="utf-8"), filename=str(path)))
    assert not uses, f"{path.relative_to(SOURCE)}: " + ", ".join(f"line {line}: {what}" for line, what in uses) + \
        " (ask engine/runtime/machine.py instead)"


def test_the_walk_finds_each_kind_of_unix_only_use():
    code = ("import os, signal, resource\nfrom os import sysconf\nos.sched_getaffinity(0)\nsignal.SIGKILL\n"
            "open('/proc/meminfo')\nos.replace('a', 'b')\n")
    found = {what for _, what in unix_only_uses(ast.parse(code))}
    assert found == {"import resource", "from os import sysconf", "os.sched_getaffinity", "signal.SIGKILL", "'/proc/meminfo'",
                     "os.replace"}
