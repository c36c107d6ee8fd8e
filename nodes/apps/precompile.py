"""Compile every numba kernel that the bundled presets and the filters use, so later sessions load them from the cache.

    python -m mixmedia.nodes.apps.precompile [--ahead-of-time | --into FOLDER]

Runs each bundled preset (a final render and an interactive preview) and every filter once on a small photo. numba
keeps what it compiles in ``__pycache__`` beside each module; the extension build runs this with the target
Blender's Python on the zip's own wheels and ships those files, so a fresh install's first render loads its kernels
instead of compiling them. Prints each kernel with how many signatures it compiled and how many it found cached.

``--ahead-of-time`` then compiles every signature called into this install's library of kernels compiled ahead of
time (``mixmedia.engine.runtime.ahead_of_time``), at low priority: the command line starts it in the background after a
render that found no library. A machine where it cannot be built (no C compiler) is marked so, and not asked again.
``--into FOLDER`` builds the library into that folder at normal priority and marks nothing: the install runs it (setup.py)
to put the library into the package, and the extension build into each zip.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

#: Long side of the photo the kernels are compiled on: big enough that every code path runs (the Poisson stages'
#: multigrid, two row bands at once), small enough to be quick.
PHOTO_SIZE = 480
#: Filters per graph when every filter is run: a standard graph of three levels.
LEVELS = 3


def photo() -> np.ndarray:
    """The demo photo (nodes/astronaut.jpg) at PHOTO_SIZE, float32 RGB."""
    import cv2

    from ...engine import read
    from .rendering import demo_photo

    rgb = read(demo_photo()).rgb
    h, w = rgb.shape[:2]
    scale = PHOTO_SIZE / max(h, w)
    return np.ascontiguousarray(cv2.resize(rgb, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA))


def graphs() -> list:
    """Every bundled preset, then standard graphs that between them run every filter."""
    from ...engine.filters import FILTERS
    from ..presets import load_preset, preset_names, standard_graph

    names = sorted(FILTERS)
    chunks = [names[i:i + LEVELS] for i in range(0, len(names), LEVELS)]
    return [load_preset(name) for name in preset_names()] + [standard_graph(chunk) for chunk in chunks]


def precompile() -> dict[str, tuple[int, int]]:
    """Run every graph of :func:`graphs` on :func:`photo`, final and preview; each kernel's (cached, compiled) counts."""
    from ...engine.runtime.compiled import cache_report
    from ..executor import Executor

    rgb = photo()
    for graph in graphs():
        for preview in (False, True):
            Executor().run(graph, rgb, preview=preview, retain=False)
    return cache_report()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mixmedia.nodes.apps.precompile", description=__doc__.split("\n\n")[0])
    parser.add_argument("--ahead-of-time", action="store_true",
                        help="then build the library of kernels compiled ahead of time, at low priority")
    parser.add_argument("--into", metavar="FOLDER", type=Path,
                        help="build the library of kernels compiled ahead of time into FOLDER, now (an install's build)")
    args = parser.parse_args(argv)
    if args.into:
        return build_library_into(args.into)
    if args.ahead_of_time:
        return build_library()
    report = precompile()
    for name, (cached, compiled) in sorted(report.items()):
        print(f"{name:60s} {compiled:3d} compiled {cached:3d} cached")
    print(f"{len(report)} kernels: {sum(c for _, c in report.values())} signatures compiled, "
          f"{sum(c for c, _ in report.values())} loaded from the cache")
    return 0


def build_library() -> int:
    """Every kernel through numba (the library is built from numba's dispatchers), then the library; a failure is
    written beside it as ``kernels-<digest>.failed`` so that no later render starts another build."""
    from ...engine.runtime import ahead_of_time, machine

    machine.lower_priority()
    os.environ[ahead_of_time.SWITCH_VARIABLE] = "off"
    digest = ahead_of_time.sources_digest()
    try:
        precompile()
        from ...engine.runtime.compiled import dispatchers

        path = ahead_of_time.build(dispatchers(), digest)
    except Exception as error:  # noqa: BLE001 — whatever stops the build (no compiler, no setuptools) is recorded
        failed = ahead_of_time.folder() / f"kernels-{digest}.failed"
        failed.write_text(f"{type(error).__name__}: {error}\n", encoding="utf-8")
        print(f"mixmedia: the kernels could not be compiled ahead of time ({error}); numba's serve", file=sys.stderr)
        return 1
    (ahead_of_time.folder() / f"kernels-{digest}.started").unlink(missing_ok=True)
    print(path)
    return 0


def start_background_build(python: str, path: list[str]) -> bool:
    """For a host whose Python finds mixmedia only through its own ``sys.path`` (Blender, which installs an extension's
    wheels into a folder of its own): start building this install's library in a background process with ``python``
    on ``path``, unless it exists, is being built or cannot be built here (see ``ahead_of_time.build_in_background``);
    whether one was started."""
    from ...engine.runtime import ahead_of_time

    code = (f"import sys; sys.path[:0] = {path!r}; from mixmedia.nodes.apps.precompile import main; "
            "sys.exit(main(['--ahead-of-time']))")
    return ahead_of_time.build_in_background([python, "-c", code])


def build_library_into(folder: Path) -> int:
    """Every kernel through numba, then the library into ``folder``; a failure is reported on one line, not recorded."""
    from ...engine.runtime import ahead_of_time

    os.environ[ahead_of_time.SWITCH_VARIABLE] = "off"
    os.environ[ahead_of_time.FOLDER_VARIABLE] = str(folder)
    try:
        if not ahead_of_time.can_build():
            raise RuntimeError("no C compiler, or no setuptools")
        precompile()
        from ...engine.runtime.compiled import dispatchers

        print(ahead_of_time.build(dispatchers(), ahead_of_time.sources_digest()))
    except Exception as error:  # noqa: BLE001 — whatever stops the build leaves numba's kernels serving
        print(f"mixmedia: the kernels could not be compiled ahead of time ({type(error).__name__}: {error})", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
