"""How long a command takes as a user meets it: whole processes, start-up included.

    python bench/startup.py [--repeat 5] [--mixmedia PATH]

Each row is the median of ``--repeat`` runs of a fresh process; the ratio is against ``python -c pass``
measured in the same run (the machine is shared, so absolute times wander; the ratios less), and the CPU time
(user + system) of the process, which a busy machine disturbs least. The floors are
issue 11's: ``--help`` 0.3 s, ``nodes`` 0.5 s, a 0.3 MP default render 1.5 s. Two render rows tell numba's
cache apart: one with an empty cache folder (the first render after an install), one with the warm cache.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from timing import time_runs


def mixmedia_command(script: str | None) -> list[str]:
    script = script or shutil.which("mixmedia")
    return [script] if script else [sys.executable, "-m", "mixmedia.nodes.cli"]


def median_seconds(argv: list[str], repeat: int, env: dict | None = None, before=None) -> tuple[float, float]:
    """Medians of the wall-clock time and of the CPU time (user + system) of ``repeat`` runs of ``argv``."""
    cpu = []

    def run() -> None:
        used = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        now = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(now.ru_utime - used.ru_utime + now.ru_stime - used.ru_stime)

    return time_runs(run, repeat, before).median, statistics.median(cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per row (the median is shown)")
    parser.add_argument("--mixmedia", metavar="PATH", help="the mixmedia script to time, e.g. a fresh venv's (default: the one on PATH)")
    args = parser.parse_args()

    import cv2
    from skimage import data

    work = Path(tempfile.mkdtemp(prefix="mixmedia-startup-"))
    photo = work / "photo.png"
    cv2.imwrite(str(photo), cv2.resize(data.astronaut(), (640, 480))[..., ::-1])  # 0.3 MP
    mixmedia = mixmedia_command(args.mixmedia)
    print(f"timing {' '.join(mixmedia)}")
    cold_cache = work / "numba-cache"

    def empty_the_cache() -> None:
        shutil.rmtree(cold_cache, ignore_errors=True)

    render = [*mixmedia, "render", str(photo), "-o", str(work / "out.png")]
    rows = [
        ("python -c pass (reference)", [sys.executable, "-c", "pass"], None, None, None),
        ("python -c 'import numpy, cv2'", [sys.executable, "-c", "import numpy, cv2"], None, None, None),
        ("mixmedia --help", [*mixmedia, "--help"], None, None, 0.3),
        ("mixmedia presets", [*mixmedia, "presets"], None, None, None),
        ("mixmedia nodes", [*mixmedia, "nodes"], None, None, 0.5),
        ("mixmedia render 0.3 MP, numba cache empty", render, {**os.environ, "NUMBA_CACHE_DIR": str(cold_cache)}, empty_the_cache, None),
        ("mixmedia render 0.3 MP, cache warm", render, None, None, 1.5),
    ]
    subprocess.run(render, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # the warm cache
    reference = None
    print(f"{'command':46s} {'median s':>9s} {'× python':>9s} {'cpu s':>7s} {'floor s':>9s}")
    for label, argv, env, before, floor in rows:
        seconds, cpu = median_seconds(argv, args.repeat, env, before)
        reference = reference or seconds
        mark = "" if floor is None else f"{floor:.1f} {'ok' if seconds <= floor else 'OVER'}"
        print(f"{label:46s} {seconds:9.3f} {seconds / reference:9.1f} {cpu:7.2f} {mark:>9s}", flush=True)
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
