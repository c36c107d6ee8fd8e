"""What the nodes' previews cost a live slider: a colour-mix move in Blender (bpy) with previews on and off.

    python bench/node_previews.py [--runs 7] [--size 1200]

A move re-runs the Color Mix and Output nodes; with previews on, those two also get a new picture
(a downscale of their result). Reference: the same move with the tree's Previews toggle off, in this run.
"""

from __future__ import annotations

import argparse
import statistics

from addon_evaluate import china_tree  # the same tree and photo as the evaluation bench
from timing import markdown_table, time_runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--size", type=int, default=1200, help="long side of the photo in pixels")
    args = parser.parse_args()
    _, tree, rgb = china_tree(args.size)
    from mixmedia import addon
    from mixmedia.addon import evaluate

    height, width = rgb.shape[:2]

    def slider_moves(show: bool) -> float:
        tree.show_previews = show
        evaluate.evaluate(tree, preview=True)
        def move(k):
            tree.nodes["color"].mm_alpha = 0.3 + 0.05 * k
            evaluate.evaluate(tree, preview=True)

        return time_runs(move, args.runs, numbered=True).median

    evaluate.evaluate(tree, preview=True)  # every node once, and the kernels compiled
    off = [slider_moves(False), slider_moves(False)]
    on = [slider_moves(True), slider_moves(True)]
    reference = statistics.median(off)
    print(f"{width}×{height}, median of {args.runs} moves per row; reference: previews off, in this run\n")
    print(markdown_table(["previews", "ms per move", "ratio"],
                         [[label, f"{seconds * 1e3:.1f}", f"{seconds / reference:.2f}×"]
                          for label, seconds in (("off", reference), ("on", statistics.median(on)))]))
    addon.unregister()


if __name__ == "__main__":
    main()
