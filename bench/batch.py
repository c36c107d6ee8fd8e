"""A batch of photos: the serial loop against an embedded Dask cluster of 2 workers (the floor: ≤ 0.6× the loop's time).

    python bench/batch.py [--photos 16] [--megapixels 1] [--workers 2] [--repeat 3] [--scheduler tcp://HOST:PORT]

Both run the default preset through ``nodes.render_batch`` into a fresh folder, the cluster's time
including its start and its stop (what ``mixmedia render … --workers 2`` costs). Wall and CPU
seconds (this process and its worker processes) are medians over the repeats, alternating loop and
cluster so that a neighbour's load falls on both; the ratio is against the loop of the same run. A last row is
the loop's CPU seconds spread over the workers' cores: the least time any split of the same work can take (the
loop's own kernels already keep more than one core busy, so the cluster's bound is above 1/N of the loop).
Every cluster output is checked to be the loop's bytes.

``--scheduler`` runs the cluster's rows on a running cluster instead (``dask scheduler`` and ``dask worker ADDRESS
--nthreads 1 --nworkers N``, started beforehand, on machines that see the same files): its workers are up already, so
the time is the batch's alone, and the CPU seconds are this process's and its workers' (each asked before and after).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from mixmedia.engine.runtime import machine
from timing import markdown_table


def write_photos(folder: Path, count: int, megapixels: float) -> list[Path]:
    """``count`` photos of about ``megapixels`` each, from the bundled photos (scikit-image, scikit-learn), flipped and
    rotated so that no two are the same."""
    import cv2
    from skimage import data
    from sklearn.datasets import load_sample_image

    sources = [data.astronaut(), data.coffee(), data.chelsea(), data.rocket(), load_sample_image("china.jpg"),
               load_sample_image("flower.jpg")]
    paths = []
    for index in range(count):
        image = sources[index % len(sources)]
        image = [image, image[:, ::-1], image[::-1], image[::-1, ::-1]][index // len(sources) % 4]
        h, w = image.shape[:2]
        scale = (megapixels * 1e6 / (h * w)) ** 0.5
        image = cv2.resize(image, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_CUBIC)
        paths.append(folder / f"photo{index:02d}.png")
        cv2.imwrite(str(paths[-1]), image[..., ::-1])
    return paths


def cpu_seconds() -> float:
    return machine.cpu_seconds(children=True)


def cluster_cpu_seconds(client) -> float:
    """The CPU seconds of this process, its children and the workers of ``client`` (if any) so far."""
    if client is None:
        return cpu_seconds()
    return cpu_seconds() + sum(client.run(machine.cpu_seconds).values())


def timed_batch(photos: list[Path], workers: int, root: Path, client=None) -> tuple[float, float, dict[str, bytes]]:
    from mixmedia import nodes

    folder = Path(tempfile.mkdtemp(dir=root))
    graph = nodes.load_preset("default")
    cpu, start = cluster_cpu_seconds(client), time.perf_counter()
    result = nodes.render_batch(graph, photos, folder, client, workers=workers)
    wall, cpu = time.perf_counter() - start, cluster_cpu_seconds(client) - cpu
    if result.failed:
        raise SystemExit(f"bench: {result.failed[0].error}")
    return wall, cpu, {p.name: p.read_bytes() for p in folder.iterdir()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--photos", type=int, default=16)
    parser.add_argument("--megapixels", type=float, default=1.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--scheduler", help="a running cluster's scheduler to time instead of an embedded one")
    args = parser.parse_args()
    client = None
    if args.scheduler:
        from distributed import Client

        client = Client(args.scheduler)
        args.workers = len(client.scheduler_info(n_workers=-1)["workers"])
    with tempfile.TemporaryDirectory(prefix="mixmedia-bench-batch-") as work:
        root = Path(work)
        (root / "photos").mkdir()
        photos = write_photos(root / "photos", args.photos, args.megapixels)
        timed_batch(photos[:1], 1, root)  # numba's compilations, once, before any timing
        if client is not None:
            timed_batch(photos[:args.workers], args.workers, root, client)  # each worker's first imports and kernels
        runs: dict[str, list[tuple[float, float]]] = {"loop": [], "cluster": []}
        for _ in range(args.repeat):
            wall, cpu, reference = timed_batch(photos, 1, root)
            runs["loop"].append((wall, cpu))
            wall, cpu, outputs = timed_batch(photos, args.workers, root, client)
            runs["cluster"].append((wall, cpu))
            if outputs != reference:
                raise SystemExit("bench: the cluster's outputs differ from the loop's")
    loop_wall = statistics.median(w for w, _ in runs["loop"])
    print(f"{args.photos} photos of {args.megapixels:g} MP, default preset, {os.cpu_count()} cores, median of {args.repeat}\n")
    rows = []
    cluster = f"Dask at {args.scheduler}, {args.workers} workers (running)" if client else f"Dask, {args.workers} local workers"
    for name, label in (("loop", "serial loop"), ("cluster", cluster)):
        wall = statistics.median(w for w, _ in runs[name])
        cpu = statistics.median(c for _, c in runs[name])
        rows.append([label, f"{wall:.2f}", f"{cpu:.2f}", f"{wall / args.photos:.2f}", f"{wall / loop_wall:.2f}"])
    cores = min(args.workers, machine.usable_cores())
    bound = statistics.median(c for _, c in runs["loop"]) / cores
    rows.append([f"the loop's CPU over {cores} cores (the least any split of this work can take)", f"{bound:.2f}", "",
                 f"{bound / args.photos:.2f}", f"{bound / loop_wall:.2f}"])
    print(markdown_table(["", "wall s", "CPU s", "s/photo", "× loop"], rows))
    print("every cluster output is byte-identical to the loop's", file=sys.stderr)


if __name__ == "__main__":
    main()
