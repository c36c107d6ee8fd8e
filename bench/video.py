"""Temporal coherence of sequence renders, by Lai et al.'s warping error (``python bench/video.py``).

The clip: a synthetic camera pan and zoom (3.5 px, 1.5 px and 0.5 % per frame, sub-pixel, bilinear) over
skimage's astronaut, a real photo — 24 frames of 400×300 unless told otherwise. E_warp uses DIS flow on
the *input* frames and Ruder et al.'s forward–backward mask (engine/temporal.py); the input's own E_warp
is the floor. Each mode is rendered once; its ratio to the input's and to the per-frame render's E_warp,
its mean SSIM to the per-frame renders (coherence must not come from blurring the painting away) and its
median seconds per frame are printed. The per-frame modes: today's (the graph's fixed seeds on every
frame) and one drawing new seeds on every frame (what part (b), keeping the seeds, prevents).
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import numpy as np
from skimage import data
from skimage.metrics import structural_similarity

from mixmedia.engine.temporal import camera_move, warping_error
from mixmedia.nodes import presets
from mixmedia.nodes.registry import NODE_TYPES
from mixmedia.nodes.sequence import COHERENT, NO_COHERENCE, Coherence, SequenceRenderer

MODES = {
    "per-frame (today)": NO_COHERENCE,
    "(a) thresholds carried": Coherence(levels=True, hysteresis=0.0, carry=False),
    "(a) + level hysteresis on flow": Coherence(levels=True, carry=False),
    "(a) + hysteresis + (c) render carried": COHERENT,
}


def clip(frames: int, width: int, height: int) -> list[np.ndarray]:
    photo = data.astronaut().astype(np.float32) / 255.0
    return camera_move(photo, frames, (width, height))


def reseeded(graph, frame: int):
    """``graph`` with every seed parameter set from the frame number (a new texture on every frame)."""
    graph = copy.deepcopy(graph)
    for node in graph.nodes.values():
        if any(p.name == "seed" for p in NODE_TYPES[node.type].params):
            node.params["seed"] = 1000 + frame
    return graph


def render_all(graph, frames, coherence, new_seeds=False):
    renderer = SequenceRenderer(graph, coherence)
    outputs, seconds = [], []
    for number, rgb in enumerate(frames):
        if new_seeds:
            renderer.graph = reseeded(graph, number)
        start = time.perf_counter()
        outputs.append(renderer.render(rgb))
        seconds.append(time.perf_counter() - start)
    return outputs, statistics.median(seconds)


def mean_ssim(a, b) -> float:
    return float(np.mean([structural_similarity(x, y, channel_axis=2, data_range=1.0) for x, y in zip(a, b)]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--size", type=int, nargs=2, default=(400, 300), metavar=("W", "H"))
    parser.add_argument("--filters", nargs="+", default=["watercolor", "oil", "pencil"], help="one filter per level")
    args = parser.parse_args()
    frames = clip(args.frames, *args.size)
    graph = presets.standard_graph(args.filters)
    floor = warping_error(frames, frames)
    print(f"clip: camera pan+zoom over skimage astronaut, {args.frames} frames of {args.size[0]}x{args.size[1]}; "
          f"filters {', '.join(args.filters)}")
    print(f"{'mode':42s} {'E_warp':>9s} {'x input':>8s} {'x per-frame':>11s} {'SSIM to per-frame':>17s} {'s/frame':>8s}")
    print(f"{'input frames (floor)':42s} {floor:9.5f} {1:8.2f} {'':>11s} {'':>17s} {'':>8s}")
    reference, reference_error = None, None
    rows = [("per-frame, new seeds every frame", NO_COHERENCE, True), *((name, mode, False) for name, mode in MODES.items())]
    for name, mode, new_seeds in rows:
        outputs, seconds = render_all(graph, frames, mode, new_seeds)
        error = warping_error(outputs, frames)
        if name == "per-frame (today)":
            reference, reference_error = outputs, error
        versus = f"{error / reference_error:11.2f}" if reference_error else f"{'':>11s}"
        ssim = f"{mean_ssim(outputs, reference):17.3f}" if reference is not None else f"{'':>17s}"
        print(f"{name:42s} {error:9.5f} {error / floor:8.2f} {versus} {ssim} {seconds:8.2f}")


if __name__ == "__main__":
    main()
