"""What a slider costs after the first evaluation, at 1 MP: the colour α and the blend width.

    python bench/interactive.py [--repeat 7]

The default graph is evaluated once; then each slider is moved ``--repeat`` times and the whole
re-evaluation (executor, cache look-ups and the node's live part) is timed. Floors: ≤ 30 ms each.
The reference row is one cv2.GaussianBlur (sigma 5) of the same image, in the same run.
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np
from sklearn.datasets import load_sample_image
from timing import seconds_of, time_runs

from mixmedia import nodes


def photo() -> np.ndarray:
    image = (load_sample_image("china.jpg") / 255.0).astype(np.float32)
    h, w = image.shape[:2]
    scale = (1e6 / (h * w)) ** 0.5
    return np.clip(cv2.resize(image, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_CUBIC), 0, 1)


def timed(function, repeat: int) -> float:
    """The median seconds of ``function(i)`` for i = 0 … repeat − 1."""
    return time_runs(function, repeat, numbered=True).median


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    image = photo()
    graph = nodes.load_preset("default")
    executor = nodes.Executor()
    first = seconds_of(lambda: executor.run(graph, image))

    def move(node_id, param, values):
        def step(i):
            graph.nodes[node_id].params[param] = values[i % len(values)]
            ran = executor.run(graph, image).ran
            assert node_id in ran and "fuse1" not in ran or node_id == "fuse2", ran
        return step

    rows = [
        ("colour α (color_mix.alpha)", timed(move("color", "alpha", [0.1, 0.3, 0.7, 0.9]), args.repeat), 0.030),
        ("blend width (fuse2.blend_width)", timed(move("fuse2", "blend_width", [0.0, 20.0, 60.0, 200.0]), args.repeat), 0.030),
        ("reference: GaussianBlur σ5", timed(lambda i: cv2.GaussianBlur(image, (0, 0), 5), args.repeat), None),
    ]
    reference = rows[-1][1]
    print(f"1 MP ({image.shape[1]}×{image.shape[0]}), first evaluation {first:.2f} s; medians of {args.repeat}\n")
    print("| slider | ms | × reference | target |")
    print("|---|---|---|---|")
    for name, seconds, floor in rows:
        verdict = "" if floor is None else ("ok" if seconds <= floor else "OVER") + f" (≤ {floor * 1000:.0f} ms)"
        print(f"| {name} | {seconds * 1000:.1f} | {seconds / reference:.1f} | {verdict} |")


if __name__ == "__main__":
    main()
