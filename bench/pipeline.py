"""Per-stage and whole-render times of the default preset at 1 MP and 12 MP, and peak memory.

    python bench/pipeline.py [--sizes 1,12] [--repeat 3] [--presets default,portrait] [--regions]

Each size runs in its own process so its peak RSS is its own. The reference row is one
cv2.GaussianBlur (sigma 5) of the same image, measured in the same process: ratios against it
are steadier than seconds on a shared machine. The whole render is also timed with its nodes
one at a time (no filter painting beside another node, :mod:`mixmedia.nodes.overlap`), in the
same runs, with the CPU seconds of both; stages overlap, so their times add up to more than the
whole. Further presets (``--presets``) are timed whole, against the default in the same run.

``--regions`` also prints, for each fusion stage of the first preset, how much of the frame its source medium would
have to paint were it painted only where the stage reads it: the stage's mask grown by what the fuse reads around it
(a pixel, and three sigmas of its texture fade's blur), and that grown further by a medium's own reach (a stroke
that starts outside the region and ends in it).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

from mixmedia.engine.runtime import machine
from timing import seconds_of, time_runs


def photo(megapixels: float):
    import cv2
    import numpy as np
    from sklearn.datasets import load_sample_image

    image = (load_sample_image("china.jpg") / 255.0).astype(np.float32)
    h, w = image.shape[:2]
    scale = (megapixels * 1e6 / (h * w)) ** 0.5
    return np.clip(cv2.resize(image, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_CUBIC), 0, 1)


def measure(megapixels: float, repeat: int, presets: list[str]) -> dict:
    import cv2

    from mixmedia import nodes
    from mixmedia.nodes import overlap

    image = photo(megapixels)
    graphs = {name: nodes.load_preset(name) for name in presets}
    stage_times: dict[str, list[float]] = {}
    times: dict[str, list[float]] = {}
    references = []
    overlapped = overlap.allowed

    def render(name: str, together: bool):
        overlap.allowed = overlapped if together else (lambda image, graph: False)
        cpu = machine.cpu_seconds()
        run = time_runs(lambda: nodes.Executor().run(graphs[name], image, retain=False), 1)  # as `mixmedia render` runs it
        key = name if together else f"{name}, one node at a time"
        times.setdefault(key, []).extend(run.seconds)
        times.setdefault(f"{key} (CPU s)", []).append(machine.cpu_seconds() - cpu)
        return run

    for name in presets:
        render(name, True)  # its kernels loaded before any run is timed
    for _ in range(repeat):
        references.append(seconds_of(lambda: cv2.GaussianBlur(image, (0, 0), 5)))
        for node_id, seconds in render(presets[0], True).result.seconds.items():
            stage_times.setdefault(node_id, []).append(seconds)
        render(presets[0], False)
        for name in presets[1:]:
            render(name, True)
    overlap.allowed = overlapped
    peak_mb = machine.peak_memory() / 2**20
    return {"mp": image.shape[0] * image.shape[1] / 1e6, "stages": {k: statistics.median(v) for k, v in stage_times.items()},
            "total": statistics.median(times[presets[0]]), "renders": {k: statistics.median(v) for k, v in times.items()},
            "reference": statistics.median(references), "peak_mb": peak_mb, "presets": presets}


#: A medium's own reach, px at 1 MP, for the ``--regions`` table: about a pencil stroke, a fine and a broad oil stroke.
REACHES = (32, 64, 128)


def regions(megapixels: float, preset: str) -> list[dict]:
    """For each Poisson fuse of ``preset`` on the photo: the share of the frame in its mask, in the region the fuse
    reads of its source, and in that grown by each of :data:`REACHES` (scaled to the photo), in that order."""
    import cv2
    import numpy as np

    from mixmedia import nodes
    from mixmedia.engine.fusion.fuse import TEXTURE_FADE
    from mixmedia.engine.params import length_scale, scale_lengths

    image = photo(megapixels)
    graph = nodes.load_preset(preset)
    run = nodes.Executor().run(graph, image)

    def grown(mask, px):
        radius = max(1, round(px))
        return cv2.dilate(mask.view(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1,) * 2)) > 0

    rows = []
    for node_id, node in graph.nodes.items():
        if node.type != "poisson_fuse":
            continue
        source, (mask_node, mask_output) = node.inputs["source"][0], node.inputs["mask"]
        mask = np.ascontiguousarray(run.value(mask_node, mask_output))
        fade = scale_lengths((TEXTURE_FADE,), {TEXTURE_FADE.name: graph.resolved_params(node_id)[TEXTURE_FADE.name]},
                             image.shape)[TEXTURE_FADE.name]
        read = grown(mask, 1 + 3 * 0.5 * fade) if fade > 0 else grown(mask, 1)
        reached = [float(grown(read, px * length_scale(image.shape)).mean()) for px in REACHES]
        rows.append({"stage": node_id, "source": source, "mask": float(mask.mean()), "read": float(read.mean()),
                     "reached": reached})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,12", help="megapixels, comma-separated")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--presets", default="default", help="the first is timed by stage, the others whole, comma-separated")
    parser.add_argument("--regions", action="store_true", help="also the share of the frame each fused medium is read over")
    parser.add_argument("--child", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--child-regions", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child_regions:
        print(json.dumps(regions(args.child_regions, args.presets.split(",")[0])))
        return
    if args.child:
        print(json.dumps(measure(args.child, args.repeat, args.presets.split(","))))
        return
    runs = {}
    for size in (float(s) for s in args.sizes.split(",")):
        done = subprocess.run([sys.executable, __file__, "--child", str(size), "--repeat", str(args.repeat), "--presets", args.presets],
                              capture_output=True, text=True, check=True)
        runs[size] = json.loads(done.stdout.strip().splitlines()[-1])
    report(runs)
    if args.regions:
        for size in runs:
            done = subprocess.run([sys.executable, __file__, "--child-regions", str(size), "--presets", args.presets],
                                  capture_output=True, text=True, check=True)
            report_regions(size, json.loads(done.stdout.strip().splitlines()[-1]))


def report_regions(size: float, rows: list[dict]) -> None:
    print(f"\nshare of the frame a fused medium is read over at {size:g} MP (its stage's mask; grown by what the fuse reads "
          "around it; and by a medium's own reach, px at 1 MP):\n")
    print("| stage | source | mask | read | " + " | ".join(f"+{px} px" for px in REACHES) + " |")
    print("|---" * (4 + len(REACHES)) + "|")
    for row in rows:
        print(f"| {row['stage']} | {row['source']} | {row['mask']:.0%} | {row['read']:.0%} | "
              + " | ".join(f"{share:.0%}" for share in row["reached"]) + " |")


def report(runs: dict) -> None:
    sizes = list(runs)
    print("| stage | " + " | ".join(f"{runs[s]['mp']:.1f} MP s" for s in sizes) + " | " + " | ".join(f"×ref @{s:g}MP" for s in sizes) + " |")
    print("|---" * (1 + 2 * len(sizes)) + "|")
    stages = list(runs[sizes[0]]["stages"])
    rows = [(k, [runs[s]["stages"].get(k, 0.0) for s in sizes]) for k in stages]
    segment = [sum(runs[s]["stages"].get(k, 0.0) for k in ("detail", "cluster", "close")) for s in sizes]
    rows += [("segment (detail+cluster+close)", segment)]
    rows += [(f"whole render: {key}", [runs[s]["renders"][key] for s in sizes]) for key in runs[sizes[0]]["renders"]]
    rows += [("reference: GaussianBlur σ5", [runs[s]["reference"] for s in sizes])]
    for name, values in rows:
        ratios = [v / runs[s]["reference"] for v, s in zip(values, sizes)]
        print(f"| {name} | " + " | ".join(f"{v:.3f}" for v in values) + " | " + " | ".join(f"{r:.1f}" for r in ratios) + " |")
    print()
    for s in sizes:
        print(f"- peak memory at {runs[s]['mp']:.1f} MP: {runs[s]['peak_mb']:.0f} MB")
    if 1.0 in runs:
        one = runs[1.0]
        seg = sum(one["stages"].get(k, 0.0) for k in ("detail", "cluster", "close"))
        ratio = one["total"] / one["reference"]
        print(f"- target segment ≤ 0.3 s @1MP: {seg:.3f} s {'ok' if seg <= 0.3 else 'OVER'}; "
              f"target whole ≤ 0.5 s and ≤ 10× the reference @1MP: {one['total']:.3f} s, {ratio:.1f}× "
              f"{'ok' if one['total'] <= 0.5 and ratio <= 10 else 'OVER'}")
        for name in one["presets"][1:]:
            times = one["renders"][name] / one["total"]
            print(f"- target {name} ≤ 1.5× {one['presets'][0]} @1MP: {times:.2f}× {'ok' if times <= 1.5 else 'OVER'}")
    if 12.0 in runs:
        peak = runs[12.0]["peak_mb"]
        print(f"- target peak ≤ 2048 MB @12MP: {peak:.0f} MB {'ok' if peak <= 2048 else 'OVER'}")


if __name__ == "__main__":
    main()
