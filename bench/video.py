"""Temporal coherence of sequence renders, by Lai et al.'s warping error (``python bench/video.py``).

Two clips, both synthetic motion of real photos, 24 frames of 400×300 unless told otherwise: ``pan``, a camera
pan and zoom (3.5 px, 1.5 px and 0.5 % per frame, sub-pixel, bilinear) over skimage's astronaut; ``object``,
skimage's coffee cup (an elliptical cut-out) sliding 6 px per frame over scikit-learn's china.jpg, a still
background, so part of the frame is occluded and uncovered on every frame. E_warp uses DIS flow on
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
from mixmedia.nodes.node_types import NODE_TYPES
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


def moving_object(frames: int, width: int, height: int, step: float = 6.0) -> list[np.ndarray]:
    """The coffee cup (an ellipse cut from skimage's coffee) sliding left to right over china.jpg, which stays still."""
    import cv2

    from mixmedia.nodes.rendering import demo_photo

    background = cv2.imread(str(demo_photo()))[..., ::-1].astype(np.float32) / 255.0
    background = cv2.resize(background, (width, height), interpolation=cv2.INTER_AREA)
    cup = data.coffee()[40:340, 160:500].astype(np.float32) / 255.0
    cup = cv2.resize(cup, (int(height * 0.7 * cup.shape[1] / cup.shape[0]), int(height * 0.7)), interpolation=cv2.INTER_AREA)
    mask = np.zeros(cup.shape[:2], np.float32)
    cv2.ellipse(mask, (cup.shape[1] // 2, cup.shape[0] // 2), (cup.shape[1] // 2 - 2, cup.shape[0] // 2 - 2), 0, 0, 360, 1.0, -1)
    mask = cv2.GaussianBlur(mask, (0, 0), 1.0)
    views = []
    for t in range(frames):
        place = np.float32([[1, 0, 10 + step * t], [0, 1, height * 0.15]])
        layer = cv2.warpAffine(cup, place, (width, height), flags=cv2.INTER_LINEAR)
        alpha = cv2.warpAffine(mask, place, (width, height), flags=cv2.INTER_LINEAR)[..., None]
        views.append(np.clip(alpha * layer + (1 - alpha) * background, 0, 1).astype(np.float32))
    return views


CLIPS = {"pan": clip, "object": moving_object}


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
    parser.add_argument("--clips", nargs="+", choices=sorted(CLIPS), default=["pan", "object"])
    args = parser.parse_args()
    graph = presets.standard_graph(args.filters)
    for clip_name in args.clips:
        print(f"clip {clip_name!r}: {args.frames} frames of {args.size[0]}x{args.size[1]}; filters {', '.join(args.filters)}")
        table(graph, CLIPS[clip_name](args.frames, *args.size))
        print()


def table(graph, frames) -> None:
    floor = warping_error(frames, frames)
    print(f"{'mode':42s} {'E_warp':>9s} {'x input':>8s} {'x per-frame':>11s} {'SSIM to per-frame':>17s} {'s/frame':>8s} "
          f"{'x per-frame':>11s}")
    print(f"{'input frames (floor)':42s} {floor:9.5f} {1:8.2f}")
    reference, reference_error, reference_seconds = None, None, None
    rows = [("per-frame, new seeds every frame", NO_COHERENCE, True), *((name, mode, False) for name, mode in MODES.items())]
    for name, mode, new_seeds in rows:
        outputs, seconds = render_all(graph, frames, mode, new_seeds)
        error = warping_error(outputs, frames)
        if name == "per-frame (today)":
            reference, reference_error, reference_seconds = outputs, error, seconds
        versus = f"{error / reference_error:11.2f}" if reference_error else f"{'':>11s}"
        ssim = f"{mean_ssim(outputs, reference):17.3f}" if reference is not None else f"{'':>17s}"
        slower = f"{seconds / reference_seconds:11.2f}" if reference_seconds else ""
        print(f"{name:42s} {error:9.5f} {error / floor:8.2f} {versus} {ssim} {seconds:8.2f} {slower}")


if __name__ == "__main__":
    main()
