"""Benchmark of the stage fusion: exact and fast modes against SuperLU, pyamg and cv2.seamlessClone.

    python bench/fuse.py --sizes 1 4        # megapixels; add 12 once at the end (slow)

For each size: one realistic stage (a stylised photo as base, its pencil sketch as source, the mask
a thresholded blurred detail map of the photo at 40 % coverage: many pieces, many holes), each
method timed (median of --runs), its max and RMS error against the reference (SuperLU where it
is feasible, else the exact mode run to a tight tolerance) and the pixels it changed outside the
mask. The fast and exact rows reuse the work arrays of the run before (as repeated previews
do); "fast, new work arrays" gets new ones each run (the first solve at a new size); "fast, after
another stage" runs each time after a solve on a smaller crop, as the stages of a graph do. Also times blend() at 1 MP and the
solver's first call in a fresh process (numba compiling into an empty cache, then loading from
it). Prints a markdown table.
"""

from __future__ import annotations

import argparse
import functools
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np
from sklearn.datasets import load_sample_image
from timing import time_runs

from mixmedia.engine import poisson
from mixmedia.engine.fusion.blend import blend
from mixmedia.engine.segment.detail import detail_map
from mixmedia.engine.fusion.fuse import fuse as staged_fuse

#: The bare Poisson stage (the node's texture fade, a guidance cross-fade before the solve, is left out of these timings).
fuse = functools.partial(staged_fuse, texture_fade=0.0)

#: Sizes up to this many megapixels get the SuperLU reference.
DIRECT_LIMIT_MP = 4.5


def realistic_stage(megapixels: float, coverage: float = 0.4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(base, src, mask) from china.jpg at about ``megapixels``: stylised base, pencil-sketch source, detail mask."""
    photo = load_sample_image("china.jpg")
    h = int(round((megapixels * 1e6 * photo.shape[0] / photo.shape[1]) ** 0.5))
    w = int(round(h * photo.shape[1] / photo.shape[0]))
    photo = cv2.resize(photo, (w, h), interpolation=cv2.INTER_CUBIC)
    small = cv2.resize(photo, (640, 427), interpolation=cv2.INTER_AREA)
    base = cv2.resize(cv2.stylization(small, sigma_s=60, sigma_r=0.45), (w, h), interpolation=cv2.INTER_CUBIC)
    _, pencil = cv2.pencilSketch(photo, sigma_s=40, sigma_r=0.07, shade_factor=0.05)
    detail = cv2.GaussianBlur(detail_map(photo.astype(np.float32) / 255), (0, 0), 2 * w / 1225)
    mask = detail > np.quantile(detail, 1 - coverage)
    return base.astype(np.float32) / 255, pencil.astype(np.float32) / 255, mask


def _pyamg(base: np.ndarray, src: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Ruge–Stüben AMG as a CG preconditioner (setup included), on the same masked system."""
    import pyamg

    out, omega = base.copy(), mask
    solver = pyamg.ruge_stuben_solver(poisson.laplacian_matrix(omega).tocsr())
    rhs = poisson.boundary_sum(base - src, omega)[omega].astype(np.float64)
    for c in range(3):
        d = solver.solve(rhs[:, c], tol=1e-8, accel="cg")
        out[..., c][omega] = src[..., c][omega] + d.astype(np.float32)
    return out


def _seamless_clone(base: np.ndarray, src: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """OpenCV's cloning on 8-bit images (its only correct input), centred so nothing moves."""
    to8 = lambda x: np.clip(x * 255 + 0.5, 0, 255).astype(np.uint8)  # noqa: E731
    ys, xs = np.nonzero(mask)
    centre = (int((xs.min() + xs.max() + 1) // 2), int((ys.min() + ys.max() + 1) // 2))
    cloned = cv2.seamlessClone(to8(src), to8(base), mask.astype(np.uint8) * 255, centre, cv2.NORMAL_CLONE)
    return cloned.astype(np.float32) / 255


def _timed(run, repeats: int, before=None) -> tuple[float, np.ndarray]:
    """Median seconds of ``run()`` over ``repeats`` runs (``before()``, untimed, ahead of each), and its last result."""
    timing = time_runs(run, repeats, before)
    return timing.median, timing.result


def bench_size(megapixels: float, runs: int) -> list[str]:
    base, src, mask = realistic_stage(megapixels)
    other_stage = mask.copy()
    other_stage[: mask.shape[0] // 10] = False
    mp = mask.size / 1e6
    methods = {
        "exact": (lambda: fuse(base, src, mask, "exact"), runs, None),
        "fast": (lambda: fuse(base, src, mask, "fast"), runs, None),
        # The first solve at a new size: its work arrays are new memory (the old ones freed untimed).
        "fast, new work arrays": (lambda: fuse(base, src, mask, "fast"), runs, poisson.release_scratch),
        # As a graph's stages do: each run after a solve on another (smaller) crop.
        "fast, after another stage": (lambda: fuse(base, src, mask, "fast"), runs, lambda: fuse(base, src, other_stage, "fast")),
        "cv2.seamlessClone": (lambda: _seamless_clone(base, src, mask), runs, None),
        "pyamg RS + CG": (lambda: _pyamg(base, src, mask), 1, None),
    }
    if mp <= DIRECT_LIMIT_MP:
        methods = {"SuperLU (direct)": (lambda: fuse(base, src, mask, "direct"), 1, None), **methods}
    results = {name: _timed(run, repeats, before) for name, (run, repeats, before) in methods.items()}
    if "SuperLU (direct)" in results:
        reference, ref_name = results["SuperLU (direct)"][1], "SuperLU"
    else:
        reference, ref_name = _tight_reference(base, src, mask), "exact, tol 2e-5"
    rows = []
    for name, (seconds, out) in results.items():
        err = (out - reference)[mask]
        changed = int(np.any(out[~mask] != base[~mask], axis=-1).sum())
        rows.append(
            f"| {mp:.1f} | {name} | {seconds:.3f} | {seconds * 1e3 / mp:.1f} | {seconds / results['exact'][0]:.2f} | "
            f"{np.abs(err).max() * 255:.3f} | {np.sqrt(np.mean(err ** 2)) * 255:.4f} | {ref_name} | {changed} |"
        )
    return rows


def _tight_reference(base: np.ndarray, src: np.ndarray, mask: np.ndarray) -> np.ndarray:
    original = poisson.membrane_multigrid.__defaults__
    poisson.membrane_multigrid.__defaults__ = (2e-5,) + original[1:]
    try:
        return fuse(base, src, mask, "exact")
    finally:
        poisson.membrane_multigrid.__defaults__ = original


def bench_blend(runs: int) -> str:
    base, src, mask = realistic_stage(1.0)
    fused = fuse(base, src, mask, "fast")
    seconds, _ = _timed(lambda: blend(base, src, fused, mask, 60.0), runs)
    return f"blend() at {mask.size / 1e6:.1f} MP, width 60 px: median {seconds * 1e3:.1f} ms"


_FIRST_CALL = """
import time, numpy as np
start = time.perf_counter()
from mixmedia.engine import poisson
omega = np.zeros((40, 40), bool); omega[5:30, 5:30] = True
poisson.membrane_multigrid(np.ones((40, 40, 3), np.float32), omega)
print(time.perf_counter() - start)
"""


def bench_first_call() -> str:
    """Import plus first solve in a new process: compiling into an empty numba cache, then from it."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        run = lambda: float(subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,  # noqa: E731
                                           capture_output=True, text=True).stdout)
        cold, warm = run(), run()
    return f"first call in a new process (import + tiny solve): compiling {cold:.1f} s, from the cache {warm:.2f} s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[1.0, 4.0], help="megapixels (12 is slow)")
    parser.add_argument("--runs", type=int, default=3, help="timed runs per fast method (median)")
    args = parser.parse_args()
    print("| MP | method | time s | ms/MP | × exact | max err /255 | RMS err /255 | reference | px changed outside mask |")
    print("|---|---|---|---|---|---|---|---|---|")
    for size in args.sizes:
        for row in bench_size(size, args.runs):
            print(row, flush=True)
    print()
    print("- " + bench_blend(args.runs))
    print("- " + bench_first_call())


if __name__ == "__main__":
    main()
