"""What an edit costs with Auto update on, in Blender (the bpy module), at 1 MP: one edit per node type.

    python bench/interactive.py [--repeat 3] [--only oil,color_mix]
    python bench/interactive.py --window BLENDER [--seconds 4]

For every medium, a default tree with that medium on the middle level; for the other node types, the default tree.
Each tree is evaluated once; then one parameter of one node is moved ``--repeat`` times, each time as the interface
moves it (the node's Blender property, with the tree's Auto update on), and the add-on's own automatic evaluation is
driven as its timers drive it in a window (``auto_update.flush_pending`` and ``evaluate.finish_background`` in a loop):

* **first shown**: seconds from the edit until a result is in the Output node's image (the quick look at a reduced
  size, where the add-on makes one), the add-on's delay before an automatic evaluation included;
* **full size**: seconds until the full-size result is;
* **longest step**: the longest single call on Blender's thread (binding, publishing) — what drawing waits for.

Floors: first shown ≤ 0.1 s, full size ≤ 0.5 s; the blend and colour sliders ≤ 30 ms. The reference row is one
cv2.GaussianBlur (sigma 5) of the same image, in the same run.

``--window BLENDER``: the frames a real Blender window draws while a slider is dragged (floor: 30 a second). The
extension is built and installed into a scratch home, and tests/drag_window_session.py runs under Xvfb on this photo:
the Oil node's Brush moved at every frame for ``--seconds``, with the result in an Image Editor beside the node editor.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import statistics
import tempfile
import time

import cv2
import numpy as np
from pathlib import Path

from sklearn.datasets import load_sample_image
from timing import markdown_table, time_runs

#: (node type, node in the default tree, parameter, two values it moves between) for the node types that are not media.
OTHER_EDITS = [
    ("detail_map", "detail", "levels", (3, 5)),
    ("cluster", "cluster", "seed", (1, 2)),
    ("close", "close", "radius", (10, 14)),
    ("level_mask", "mask2", "level", (1, 2)),
    ("poisson_fuse", "fuse1", "texture_fade", (8.0, 16.0)),
    ("poisson_fuse (blend width)", "fuse2", "blend_width", (20.0, 60.0)),
    ("color_mix", "color", "alpha", (0.3, 0.7)),
]
#: The rows held to 30 ms: the sliders that re-run no painting.
SLIDERS = {"color_mix", "poisson_fuse (blend width)"}


def photo() -> np.ndarray:
    image = (load_sample_image("china.jpg") / 255.0).astype(np.float32)
    h, w = image.shape[:2]
    scale = (1e6 / (h * w)) ** 0.5
    return np.clip(cv2.resize(image, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_CUBIC), 0, 1)


def blender_photo(bpy, rgb: np.ndarray):
    """``rgb`` as a user brings a photo in: a PNG file opened as a Blender image."""
    path = os.path.join(tempfile.mkdtemp(prefix="mixmedia-bench-"), "china.png")
    cv2.imwrite(path, cv2.cvtColor(np.round(rgb * 255).astype(np.uint8), cv2.COLOR_RGB2BGR))
    return bpy.data.images.load(path)


def medium_edits() -> list[tuple[str, str, str, tuple]]:
    """One edit per medium: its first number parameter, moved between two values in its range."""
    from mixmedia.engine import filters

    edits = []
    for name, spec in filters.FILTERS.items():
        param = next(p for p in spec.params if p.kind in ("int", "float") and p.name != "seed")
        low, high = param.min if param.min is not None else 0, param.max if param.max is not None else 2 * param.default
        values = (min(max(param.default * 0.75, low), high), min(max(param.default * 1.25, low), high))
        if param.kind == "int":
            values = tuple(sorted({min(max(param.default - 1, low), high), min(param.default + 1, high)}))
        edits.append((f"filter.{name}", "paint1", param.name, values))
    return edits


def drive(tree, edit, repeat: int):
    """Make ``edit()`` ``repeat`` times and drive the automatic evaluation after each as the add-on's timers do; the
    seconds to the first result shown, to the full-size one, and of the longest call on Blender's thread."""
    from mixmedia.addon import auto_update, evaluate, state

    delay = auto_update.UPDATE_DELAY
    first, full, longest = [], [], []
    for k in range(repeat):
        edit(k)
        start, shown, steps = time.perf_counter(), [], []
        while True:
            running = state.state(tree).running
            begin = time.perf_counter()
            finished = evaluate.finish_background(wait=False)
            auto_update.flush_pending(background=True)
            steps.append(time.perf_counter() - begin)
            if finished:
                shown.append(time.perf_counter() - start)
            tree_state = state.state(tree)
            if finished and running is not None and not getattr(running, "quick", False) and not tree_state.running \
                    and not getattr(tree_state, "owed", None) and not auto_update.pending():
                break
            time.sleep(0.002)
        first.append(delay + shown[0])
        full.append(delay + shown[-1])
        longest.append(max(steps))
    return statistics.median(first), statistics.median(full), statistics.median(longest)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--only", default="", help="comma-separated node types (rows) to run; default: all")
    parser.add_argument("--window", metavar="BLENDER", help="a Blender binary: measure the frames its window draws during a drag")
    parser.add_argument("--seconds", type=float, default=4.0, help="with --window: how long the slider is dragged")
    args = parser.parse_args()
    if args.window:
        return window(args.window, args.seconds)
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="mixmedia-bench-"))
    import bpy

    from mixmedia import addon, nodes
    from mixmedia.addon import convert, evaluate

    rgb = photo()
    addon.register()
    image = blender_photo(bpy, rgb)
    edits = medium_edits() + OTHER_EDITS
    if args.only:
        edits = [e for e in edits if e[0] in args.only.split(",") or e[0].removeprefix("filter.") in args.only.split(",")]
    rows = []
    for row, node_name, param, values in edits:
        media = ("watercolor", row.removeprefix("filter."), "pencil") if row.startswith("filter.") else nodes.DEFAULT_FILTERS
        tree = convert.new_tree(nodes.standard_graph(media), "bench")
        tree.nodes["photo"].blender_image = image
        evaluate.evaluate(tree, preview=True)
        tree.auto_update = True

        def edit(k, node=tree.nodes[node_name]):
            setattr(node, f"mm_{param}", values[k % 2])

        first, full, longest = drive(tree, edit, args.repeat)
        rows.append((row, f"{param} {values[0]:g}↔{values[1]:g}", first, full, longest))
        print(f"  {row}: {first:.3f} s, {full:.3f} s", flush=True)
        bpy.data.node_groups.remove(tree)
    reference = time_runs(lambda: cv2.GaussianBlur(rgb, (0, 0), 5), 7).median
    addon.unregister()
    print(f"\n1 MP ({rgb.shape[1]}×{rgb.shape[0]}), bpy {bpy.app.version_string}; medians of {args.repeat} edits; "
          f"reference GaussianBlur σ5 {reference * 1000:.1f} ms\n")
    print(markdown_table(["node type", "edit", "first shown s", "full size s", "longest step ms", "× reference (first, full)",
                          "target"],
                         [[row, what, f"{first:.3f}", f"{full:.3f}", f"{longest * 1000:.1f}",
                           f"{first / reference:.1f}, {full / reference:.1f}", verdict(row, first, full)]
                          for row, what, first, full, longest in rows]))


#: The window session that drags a slider.
DRAG_SESSION = Path(__file__).resolve().parents[1] / "tests" / "drag_window_session.py"


def window(blender: str, seconds: float) -> None:
    """The drag session in ``blender``'s window under Xvfb, the extension installed in a scratch home; its figures."""
    from mixmedia.addon import build

    home = Path(tempfile.mkdtemp(prefix="mixmedia-drag-"))
    env = {**os.environ, "HOME": str(home), "BLENDER_USER_RESOURCES": str(home / "blender")}
    version = subprocess.run([blender, "-b", "--factory-startup", "--python-expr", "import sys; print('PYTHON', *sys.version_info[:2])"],
                             capture_output=True, text=True, timeout=120, env=env).stdout
    python = ".".join(next(line for line in version.splitlines() if line.startswith("PYTHON ")).split()[1:])
    zip_path = build.build(home / "zip", ("linux-x64",), (python,))["linux-x64", python]
    subprocess.run([blender, "--command", "extension", "install-file", "-r", "user_default", "-e", str(zip_path)],
                   capture_output=True, check=True, timeout=300, env=env)
    photo_path = home / "china.png"
    cv2.imwrite(str(photo_path), cv2.cvtColor(np.round(photo() * 255).astype(np.uint8), cv2.COLOR_RGB2BGR))
    artefacts = home / "artefacts"
    done = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", blender, "--python", str(DRAG_SESSION), "--",
                           str(artefacts), str(photo_path), str(seconds)], capture_output=True, text=True, timeout=600, env=env)
    report = json.loads((artefacts / "drag.json").read_text())
    if report["problems"] or "node_editor_fps" not in report:
        raise SystemExit(f"the drag session failed: {report['problems']}\n{(done.stdout + done.stderr)[-3000:]}")
    (full_before, quick_before), (full_dragged, quick_dragged), (full_settled, _) = (
        report[f"paintings_{when}"] for when in ("before", "dragged", "settled"))
    print(f"Blender window ({blender}, Xvfb), 1 MP photo, the Oil node's Brush moved every 1/60 s for {report['drag_seconds']:.1f} s "
          f"({report['moves']} moves); screenshots in {artefacts}\n")
    print(markdown_table(["while", "node editor frames/s", "longest wait between frames s", "target"], [
        ["nothing runs", f"{report['idle_fps']:.1f}", f"{report['idle_longest_gap']:.3f}", ""],
        ["the slider is dragged", f"{report['node_editor_fps']:.1f}", f"{report['node_editor_longest_gap']:.3f}",
         ("ok" if report["node_editor_fps"] >= 30 else "OVER") + " (≥ 30 frames/s)"]]))
    print(f"\nthe Oil node painted {quick_dragged - quick_before} quick looks and {full_dragged - full_before} times at full size "
          f"during the drag, {full_settled - full_dragged} at full size after letting go (settled in {report['settle_seconds']:.2f} s); "
          f"the image editor drew {report['image_editor_fps']:.1f} frames/s")


def verdict(row: str, first: float, full: float) -> str:
    if row in SLIDERS:
        return ("ok" if full <= 0.030 else "OVER") + " (≤ 30 ms)"
    return ("ok" if first <= 0.1 else "OVER") + " (≤ 0.1 s) / " + ("ok" if full <= 0.5 else "OVER") + " (≤ 0.5 s)"


if __name__ == "__main__":
    main()
