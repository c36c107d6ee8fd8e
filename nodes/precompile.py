"""Compile every numba kernel that the bundled presets and the filters use, so later sessions load them from the cache.

    python -m mixmedia.nodes.precompile

Runs each bundled preset (a final render and an interactive preview) and every filter once on a small photo. numba
keeps what it compiles in ``__pycache__`` beside each module; the extension build runs this with the target
Blender's Python on the zip's own wheels and ships those files, so a fresh install's first render loads its kernels
instead of compiling them. Prints each kernel with how many signatures it compiled and how many it found cached.
"""

from __future__ import annotations

import sys

import numpy as np

#: Long side of the photo the kernels are compiled on: big enough that every code path runs (the Poisson stages'
#: multigrid, two row bands at once), small enough to be quick.
PHOTO_SIZE = 480
#: Filters per graph when every filter is run: a standard graph of three levels.
LEVELS = 3


def photo() -> np.ndarray:
    """The demo photo (scikit-learn's china.jpg) at PHOTO_SIZE, float32 RGB."""
    import cv2

    from ..engine import read
    from .rendering import demo_photo

    rgb = read(demo_photo()).rgb
    h, w = rgb.shape[:2]
    scale = PHOTO_SIZE / max(h, w)
    return np.ascontiguousarray(cv2.resize(rgb, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA))


def graphs() -> list:
    """Every bundled preset, then standard graphs that between them run every filter."""
    from ..engine.filters import FILTERS
    from .presets import load_preset, preset_names, standard_graph

    names = sorted(FILTERS)
    chunks = [names[i:i + LEVELS] for i in range(0, len(names), LEVELS)]
    return [load_preset(name) for name in preset_names()] + [standard_graph(chunk) for chunk in chunks]


def precompile() -> dict[str, tuple[int, int]]:
    """Run every graph of :func:`graphs` on :func:`photo`, final and preview; each kernel's (cached, compiled) counts."""
    from ..engine.compiled import cache_report
    from .executor import Executor

    rgb = photo()
    for graph in graphs():
        for preview in (False, True):
            Executor().run(graph, rgb, preview=preview, retain=False)
    return cache_report()


def main() -> int:
    report = precompile()
    for name, (cached, compiled) in sorted(report.items()):
        print(f"{name:60s} {compiled:3d} compiled {cached:3d} cached")
    print(f"{len(report)} kernels: {sum(c for _, c in report.values())} signatures compiled, "
          f"{sum(c for c, _ in report.values())} loaded from the cache")
    return 0


if __name__ == "__main__":
    sys.exit(main())
