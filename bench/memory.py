"""Peak memory of the default render against the photo's size: the MP-vs-seconds-and-peak-MB curve, and where the peak comes from.

    python bench/memory.py [--sizes 2,4,8] [--max-memory 2GB] [--nodes]

Each size renders once, in its own process, as ``mixmedia render`` runs it (``retain=False``), on
sklearn's china.jpg enlarged bicubically. Peak RSS is the kernel's high-water mark (VmHWM); with
``--nodes`` it is reset before each node (``/proc/self/clear_refs``), so each node's row is the
peak of the process while that node ran: what it held plus what was still alive upstream. The
reference row is one cv2.GaussianBlur (sigma 5) of the same image in the same process, for
ratios steadier than seconds on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from pipeline import photo
from timing import seconds_of


def high_water_mb() -> float:
    """This process's peak resident memory since the last reset, in MB."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmHWM in /proc/self/status (Linux only)")


def resident_mb() -> float:
    """This process's resident memory now, in MB."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status (Linux only)")


def reset_high_water() -> None:
    with open("/proc/self/clear_refs", "w") as refs:
        refs.write("5")


def measure(megapixels: float, per_node: bool, max_memory: str | None) -> dict:
    import cv2

    from mixmedia import nodes
    from mixmedia.engine import tiles

    image = photo(megapixels)
    reference = seconds_of(lambda: cv2.GaussianBlur(image, (0, 0), 5))
    graph = nodes.load_preset("default")
    node_peaks: dict[str, tuple[float, float]] = {}  # node id -> (resident MB when it started, peak MB while it ran)
    running = ["", 0.0]

    def progress(done, total, node_id):
        if running[0]:
            node_peaks[running[0]] = (running[1], high_water_mb())
        running[:] = [node_id, resident_mb()]
        if per_node:
            reset_high_water()

    budget = tiles.parse_memory(max_memory) if max_memory else None
    with tiles.memory_budget(budget):
        seconds = seconds_of(lambda: nodes.Executor().run(graph, image, retain=False, progress=progress))
    peak = max(p for _, p in node_peaks.values()) if per_node else high_water_mb()
    return {"mp": image.shape[0] * image.shape[1] / 1e6, "seconds": seconds, "reference": reference, "peak_mb": peak,
            "image_mb": image.nbytes / 2**20, "nodes": node_peaks if per_node else {}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="2,4,8", help="megapixels, comma-separated")
    parser.add_argument("--max-memory", help="the render's memory budget (e.g. 2GB); default: the engine's own")
    parser.add_argument("--nodes", action="store_true", help="also the peak while each node ran")
    parser.add_argument("--child", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(measure(args.child, args.nodes, args.max_memory)))
        return
    runs = []
    for size in (float(s) for s in args.sizes.split(",")):
        command = [sys.executable, __file__, "--child", str(size)] + (["--nodes"] if args.nodes else [])
        command += ["--max-memory", args.max_memory] if args.max_memory else []
        done = subprocess.run(command, capture_output=True, text=True, check=True)
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
        print(f"… {runs[-1]['mp']:.1f} MP: {runs[-1]['seconds']:.1f} s, {runs[-1]['peak_mb']:.0f} MB", file=sys.stderr)
    report(runs)


def report(runs: list[dict]) -> None:
    first = runs[0]
    first_rate = first["seconds"] / first["mp"] / first["reference"]
    print("| MP | seconds | s/MP | s/MP ÷ ref, vs first row | peak MB | MB/MP | peak ÷ image |")
    print("|---|---|---|---|---|---|---|")
    for run in runs:
        rate = run["seconds"] / run["mp"] / run["reference"]
        print(f"| {run['mp']:.1f} | {run['seconds']:.1f} | {run['seconds'] / run['mp']:.2f} | {rate / first_rate:.2f} | "
              f"{run['peak_mb']:.0f} | {run['peak_mb'] / run['mp']:.0f} | {run['peak_mb'] / run['image_mb']:.1f} |")
    for run in runs:
        if run["nodes"]:
            print(f"\nMB resident when each node started, and peak while it ran, {run['mp']:.1f} MP "
                  f"(the float32 photo is {run['image_mb']:.0f} MB):")
            for node_id, (start, peak) in run["nodes"].items():
                print(f"  {node_id:10s} {start:7.0f} {peak:7.0f}  +{peak - start:.0f}")


if __name__ == "__main__":
    main()
