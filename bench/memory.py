"""Peak memory of the default render against the photo's size: the MP-vs-seconds-and-peak-MB curve, and where the peak comes from.

    python bench/memory.py [--sizes 2,4,8] [--max-memory 2GB] [--nodes] [--topological] [--filters] [--files]

Each size renders once, in its own process, as ``mixmedia render`` runs it (``retain=False``), on
sklearn's china.jpg enlarged bicubically. Peak RSS is the kernel's high-water mark (VmHWM); with
``--nodes`` it is reset before each node (``/proc/self/clear_refs``), so each node's row is the
peak of the process while that node ran: what it held plus what was still alive upstream. The
reference is the median of five cv2.GaussianBlur (sigma 5) of the same image in the same process: the
time per MP in those units, against the first size's, is steadier than seconds on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from pipeline import photo
from mixmedia.engine.runtime import machine
from timing import markdown_table, seconds_of, time_runs


def high_water_mb() -> float:
    """This process's peak resident memory since the last reset, in MB."""
    return machine.peak_memory() / 2**20


def resident_mb() -> float:
    """This process's resident memory now, in MB."""
    return machine.resident_memory() / 2**20


def reset_high_water() -> None:
    if not machine.reset_peak_memory():
        raise SystemExit("bench: this system cannot reset a process's peak memory (Linux can): no per-stage peaks here")


def measure(megapixels: float, per_node: bool, max_memory: str | None, topological: bool = False) -> dict:
    import cv2

    from mixmedia import nodes
    from mixmedia.engine.runtime import tiles
    from mixmedia.nodes import executor

    if topological:  # the order one-shot renders ran in before depth_first_order, for comparison
        executor.depth_first_order = lambda graph, roots: [n for n in graph.order() if n in executor.upstream_of(graph, roots)]

    graph = nodes.load_preset("default")
    nodes.Executor().run(graph, photo(0.1), retain=False)  # numba's kernels loaded before the clock starts
    image = photo(megapixels)
    reference = time_runs(lambda: cv2.GaussianBlur(image, (0, 0), 5), 5).median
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


def preset_filters() -> list[str]:
    from mixmedia import nodes
    from mixmedia.nodes.declaration import FILTER_PREFIX

    graph = nodes.load_preset("default")
    return [node.type[len(FILTER_PREFIX):] for node in graph.nodes.values() if node.type.startswith(FILTER_PREFIX)]


def filter_working_set(name: str, megapixels: float) -> float:
    """One filter alone on the photo (in a process of its own): its added peak, output included, in photo sizes."""
    from mixmedia.engine import filters

    filters.apply(name, photo(0.1))  # numba's kernels loaded first
    image = photo(megapixels)
    start = resident_mb()
    reset_high_water()
    filters.apply(name, image)
    return (high_water_mb() - start) / (image.nbytes / 2**20)


def file_working_set(megapixels: float) -> dict:
    """Reading and encoding the photo as a PNG (in a process of its own): the peak each adds beside what is resident
    before it, in MB, with the picture's own size (what ``mixmedia render`` adds around the graph's run)."""
    import tempfile

    from mixmedia.engine.io import images as imageio

    picture = imageio.Picture(photo(megapixels))
    start = resident_mb()
    reset_high_water()
    data = imageio.encode(picture, ".png")
    encoded = high_water_mb() - start
    with tempfile.TemporaryDirectory() as folder:
        path = f"{folder}/photo.png"
        with open(path, "wb") as handle:
            handle.write(data)
        del data, picture
        start = resident_mb()
        reset_high_water()
        read = imageio.read(path, bytes_per_pixel=1)
        return {"read": high_water_mb() - start, "encode": encoded, "picture": read.rgb.nbytes / 2**20}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="2,4,8", help="megapixels, comma-separated")
    parser.add_argument("--max-memory", help="the render's memory budget (e.g. 2GB); default: the engine's own")
    parser.add_argument("--nodes", action="store_true", help="also the peak while each node ran")
    parser.add_argument("--topological", action="store_true", help="also each size in the graph's topological order (the old one)")
    parser.add_argument("--filters", action="store_true", help="also each filter of the preset alone (at the first size)")
    parser.add_argument("--files", action="store_true", help="also reading and encoding the photo as a PNG (at the last size)")
    parser.add_argument("--child-files", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--child", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--child-filter", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child_files:
        print(json.dumps(file_working_set(float(args.sizes.split(",")[-1]))))
        return
    if args.child_filter:
        print(json.dumps(filter_working_set(args.child_filter, float(args.sizes.split(",")[0]))))
        return
    if args.child:
        run = measure(args.child, args.nodes, args.max_memory, args.topological)
        print(json.dumps(run | {"order": "topological" if args.topological else "depth-first"}))
        return
    runs = []
    for size in (float(s) for s in args.sizes.split(",")):
        for topological in (False, True) if args.topological else (False,):
            command = [sys.executable, __file__, "--child", str(size)] + (["--nodes"] if args.nodes else [])
            command += (["--max-memory", args.max_memory] if args.max_memory else []) + (["--topological"] if topological else [])
            done = subprocess.run(command, capture_output=True, text=True, check=True)
            runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
            print(f"… {runs[-1]['mp']:.1f} MP ({runs[-1]['order']}): {runs[-1]['seconds']:.1f} s, {runs[-1]['peak_mb']:.0f} MB", file=sys.stderr)
    report(runs)
    if args.files:
        size = args.sizes.split(",")[-1]
        done = subprocess.run([sys.executable, __file__, "--child-files", "--sizes", size], capture_output=True, text=True, check=True)
        added = json.loads(done.stdout.strip().splitlines()[-1])
        print(f"\nthe photo at {size} MP as a PNG file ({added['picture']:.0f} MB as a picture), MB added at the peak: "
              f"reading it {added['read']:.0f}, encoding it {added['encode']:.0f}")
    if args.filters:
        size = args.sizes.split(",")[0]
        print(f"\neach filter alone at {size} MP, memory added while it ran (its output included), in photo sizes:\n")
        rows = []
        for name in preset_filters():
            command = [sys.executable, __file__, "--child-filter", name, "--sizes", size]
            done = subprocess.run(command, capture_output=True, text=True, check=True)
            rows.append([name, f"{json.loads(done.stdout.strip().splitlines()[-1]):.1f}"])
        print(markdown_table(["filter", "added, photo sizes"], rows))


def report(runs: list[dict]) -> None:
    first = runs[0]
    first_rate = first["seconds"] / first["reference"]
    print("| MP | order | seconds | s/MP | s/MP vs first row, in reference units | peak MB | MB/MP | peak ÷ image |")
    print("|---|---|---|---|---|---|---|---|")
    for run in runs:
        rate = run["seconds"] / run["reference"]  # the render in blurs of the same image: the machine's speed now
        print(f"| {run['mp']:.1f} | {run['order']} | {run['seconds']:.1f} | {run['seconds'] / run['mp']:.2f} | {rate / first_rate:.2f} | "
              f"{run['peak_mb']:.0f} | {run['peak_mb'] / run['mp']:.0f} | {run['peak_mb'] / run['image_mb']:.1f} |")
    by_size = {round(run["mp"]): run for run in runs if run["order"] == "depth-first"}
    if 12 in by_size and 48 in by_size:
        twelve, big = by_size[12], by_size[48]
        ratio = (big["seconds"] / big["reference"]) / (twelve["seconds"] / twelve["reference"])  # the reference grows with the MP
        print(f"\ntarget 48 MP peak ≤ 2560 MB: {big['peak_mb']:.0f} MB {'ok' if big['peak_mb'] <= 2560 else 'OVER'}; "
              f"target time per MP ≤ 1.3× the 12 MP figure (in reference units): {ratio:.2f}× {'ok' if ratio <= 1.3 else 'OVER'} "
              f"(in seconds: {big['seconds'] / big['mp'] / (twelve['seconds'] / twelve['mp']):.2f}×)")
    for run in runs:
        if run["nodes"]:
            print(f"\nMB resident when each node started, and peak while it ran, {run['mp']:.1f} MP, {run['order']} "
                  f"(the float32 photo is {run['image_mb']:.0f} MB):\n")
            print(markdown_table(["node", "start MB", "peak MB", "added MB", "added ÷ photo"],
                                 [[node_id, f"{start:.0f}", f"{peak:.0f}", f"{peak - start:.0f}",
                                   f"{(peak - start) / run['image_mb']:.1f}"] for node_id, (start, peak) in run["nodes"].items()]))


if __name__ == "__main__":
    main()
