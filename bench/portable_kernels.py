"""The price of precompiled kernels: the default render with numba's portable CPU target against this machine's own.

    python bench/portable_kernels.py [--megapixels 1] [--repeat 3]

The extension zips ship numba's cache compiled for the portable target (``NUMBA_CPU_NAME=generic``: SSE2 on x86-64),
since a cached kernel is only found for the target it was compiled for. Each target runs in its own process with its
own cache folder, warmed by one render first; the rows are medians of the whole render's CPU time (user + system,
which a busy machine disturbs least) and wall time, and the ratio is against the host target in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

from timing import markdown_table

#: Run in a child process: warm render, then ``repeat`` timed renders; prints the times as JSON.
CHILD = """
import json, statistics, sys, time
import cv2, numpy as np
from mixmedia import nodes
from mixmedia.engine import read
from mixmedia.nodes.apps.rendering import demo_photo
megapixels, repeat = float(sys.argv[1]), int(sys.argv[2])
rgb = read(demo_photo()).rgb
h, w = rgb.shape[:2]
scale = (megapixels * 1e6 / (h * w)) ** 0.5
rgb = np.ascontiguousarray(cv2.resize(rgb, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_CUBIC))
graph = nodes.load_preset("default")
nodes.Executor().run(graph, rgb, retain=False)
cpu, wall = [], []
for _ in range(repeat):
    start_cpu, start = time.process_time(), time.perf_counter()
    nodes.Executor().run(graph, rgb, retain=False)
    cpu.append(time.process_time() - start_cpu)
    wall.append(time.perf_counter() - start)
print(json.dumps({"cpu": statistics.median(cpu), "wall": statistics.median(wall)}))
"""

TARGETS = {"this machine's CPU": {}, "portable (generic)": {"NUMBA_CPU_NAME": "generic"}}


def measure(extra_env: dict[str, str], megapixels: float, repeat: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory(prefix="mixmedia-numba-") as cache:
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")} | extra_env | {"NUMBA_CACHE_DIR": cache}
        done = subprocess.run([sys.executable, "-c", CHILD, str(megapixels), str(repeat)], env=env, check=True,
                              capture_output=True, text=True)
    return json.loads(done.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--megapixels", type=float, default=1.0)
    parser.add_argument("--repeat", type=int, default=3, help="timed renders per target (the median is shown)")
    args = parser.parse_args()
    rows = {label: measure(env, args.megapixels, args.repeat) for label, env in TARGETS.items()}
    reference = rows["this machine's CPU"]
    print(f"default render at {args.megapixels:g} MP, median of {args.repeat}\n")
    print(markdown_table(["numba CPU target", "CPU s", "wall s", "CPU ×"],
                         [[label, f"{row['cpu']:.2f}", f"{row['wall']:.2f}", f"{row['cpu'] / reference['cpu']:.2f}"]
                          for label, row in rows.items()]))


if __name__ == "__main__":
    main()
