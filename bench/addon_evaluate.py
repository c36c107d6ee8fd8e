"""What Blender adds to a run: evaluate a tree in bpy against the headless executor on the same graph.

    python bench/addon_evaluate.py [--runs 3] [--size 512]

Rows: a full run from scratch, and a re-run after the colour slider moves (only the Color Mix
node and below run again). Reference = the headless Executor on the exported graph in this run.
"""

from __future__ import annotations

import argparse
import os
import tempfile

import cv2
import numpy as np
from sklearn.datasets import load_sample_image
from timing import markdown_table, median_seconds


def china_tree(size: int):
    """bpy with the add-on registered and the default tree on sklearn's china.jpg (long side ``size`` px) as a Blender image;
    returns (bpy, tree, rgb)."""
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="mixmedia-bench-"))
    import bpy

    from mixmedia import addon, nodes
    from mixmedia.addon import convert

    china = load_sample_image("china.jpg")
    scale = size / max(china.shape[:2])
    rgb = cv2.resize(china, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    h, w = rgb.shape[:2]
    addon.register()
    image = bpy.data.images.new("photo", w, h)
    rgba = np.ones((h, w, 4), np.float32)
    rgba[..., :3] = rgb[::-1]
    image.pixels.foreach_set(rgba.ravel())
    tree = convert.new_tree(nodes.standard_graph(nodes.DEFAULT_FILTERS), "bench")
    tree.nodes["photo"].blender_image = image
    return bpy, tree, rgb


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--size", type=int, default=512, help="long side of the photo in pixels")
    args = parser.parse_args()
    _, tree, rgb = china_tree(args.size)
    from mixmedia import addon, nodes
    from mixmedia.addon import convert, evaluate, state

    h, w = rgb.shape[:2]
    graph = convert.tree_to_graph(tree)[0]

    def fresh_blender():
        state.STATES.clear()
        evaluate.evaluate(tree)

    def slider(run):
        alphas = iter(np.linspace(0.1, 0.9, args.runs * 2))
        return lambda: run(float(next(alphas)))

    def blender_slider(alpha):
        tree.nodes["color"].mm_alpha = alpha
        evaluate.evaluate(tree)

    executor = nodes.Executor()

    def headless_slider(alpha):
        graph.nodes["color"].params["alpha"] = alpha
        executor.run(graph, rgb)

    rows = [("full run", median_seconds(lambda: nodes.Executor().run(graph, rgb), args.runs), median_seconds(fresh_blender, args.runs))]
    executor.run(graph, rgb)
    rows.append(("colour slider re-run", median_seconds(slider(headless_slider), args.runs), median_seconds(slider(blender_slider), args.runs)))
    addon.unregister()
    print(f"{w}×{h} px, filters {', '.join(nodes.DEFAULT_FILTERS)}, median of {args.runs}\n")
    print(markdown_table(["case", "headless s", "Blender s", "ratio"],
                         [[name, f"{reference:.3f}", f"{blender:.3f}", f"{blender / reference:.2f}"]
                          for name, reference, blender in rows]))


if __name__ == "__main__":
    main()
