"""Run one bench and print its tables in Markdown, under the date and the machine they were measured on.

    python -m bench NAME [ARGS]      e.g. python -m bench interactive --repeat 9
    python -m bench                  the benches, each with its first docstring line

NAME is a script of this folder (``fuse`` is bench/fuse.py), run as ``python bench/NAME.py ARGS`` would run it, so
each bench also runs on its own. docs/benchmarks.md is made of what these print.
"""

from __future__ import annotations

import ast
import platform
import runpy
import sys
import time
from pathlib import Path

FOLDER = Path(__file__).resolve().parent
#: Modules of this folder that are helpers, not benches.
HELPERS = {"__main__", "timing"}


def benches() -> dict[str, str]:
    """Each bench's name and the first line of its docstring."""
    found = {}
    for path in sorted(FOLDER.glob("*.py")):
        if path.stem not in HELPERS:
            doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
            found[path.stem] = doc.splitlines()[0] if doc else ""
    return found


def machine_line() -> str:
    """When and on what: the date, the CPU model, its usable cores, the memory, the system, Python and the libraries
    whose versions move the figures most."""
    from importlib.metadata import version

    from mixmedia.engine.runtime import machine

    libraries = ", ".join(f"{name} {version(name)}" for name in ("numpy", "numba", "opencv-contrib-python-headless"))
    return (f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {machine.cpu_model()}, "
            f"{machine.usable_cores()} usable cores, {machine.total_memory() / 2**30:.1f} GB of memory; "
            f"{platform.system()} {platform.release()}, Python {platform.python_version()}, {libraries}.")


def main(argv: list[str]) -> int:
    found = benches()
    if not argv or argv[0] not in found:
        if argv and argv[0] not in ("-h", "--help"):
            print(f"bench: no bench {argv[0]!r}", file=sys.stderr)
        print(__doc__.split("\n\n")[0] + "\n")
        for name, line in found.items():
            print(f"  {name:18s} {line}")
        return 0 if not argv or argv[0] in ("-h", "--help") else 2
    name, args = argv[0], argv[1:]
    print(f"`python -m bench {' '.join(argv)}`\n\n{machine_line()}\n", flush=True)
    sys.path.insert(0, str(FOLDER))  # the benches import their helper as ``timing``
    sys.argv = [str(FOLDER / f"{name}.py"), *args]
    runpy.run_path(sys.argv[0], run_name="__main__")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
