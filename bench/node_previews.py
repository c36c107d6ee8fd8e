"""What the nodes' previews cost a live slider: a colour-mix move in Blender (bpy) with previews on and off.

    python bench/node_previews.py [--runs 7] [--size 1200]

A move re-runs the Color Mix and Output nodes; with previews on, those two also get a new picture
(a downscale of their result). Reference: the same move with the tree's Previews toggle off, in this run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import cv2
import numpy as np
from sklearn.datasets import load_sample_image


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--size", type=int, default=1200, help="long side of the photo in pixels")
    args = parser.parse_args()
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="mixmedia-bench-"))
    import bpy

    from mixmedia import addon, nodes
    from mixmedia.addon import convert, evaluate

    china = load_sample_image("china.jpg")
    scale = args.size / max(china.shape[:2])
    rgb = cv2.resize(china, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    height, width = rgb.shape[:2]
    addon.register()
    image = bpy.data.images.new("photo", width, height)
    rgba = np.ones((height, width, 4), np.float32)
    rgba[..., :3] = rgb[::-1]
    image.pixels.foreach_set(rgba.ravel())
    tree = convert.new_tree(nodes.standard_graph(nodes.DEFAULT_FILTERS), "bench")
    tree.nodes["photo"].blender_image = image

    def slider_moves(show: bool) -> float:
        tree.show_previews = show
        evaluate.evaluate(tree, preview=True)
        times = []
        for k in range(args.runs):
            tree.nodes["color"].mm_alpha = 0.3 + 0.05 * k
            start = time.perf_counter()
            evaluate.evaluate(tree, preview=True)
            times.append(time.perf_counter() - start)
        return statistics.median(times)

    evaluate.evaluate(tree, preview=True)  # every node once, and the kernels compiled
    off = [slider_moves(False), slider_moves(False)]
    on = [slider_moves(True), slider_moves(True)]
    reference = statistics.median(off)
    print(f"{width}×{height}, median of {args.runs} moves per row; reference: previews off, in this run")
    print(f"{'previews':>9} {'ms per move':>12} {'ratio':>7}")
    for label, seconds in (("off", reference), ("on", statistics.median(on))):
        print(f"{label:>9} {seconds * 1e3:>12.1f} {seconds / reference:>6.2f}×")
    addon.unregister()


if __name__ == "__main__":
    main()
