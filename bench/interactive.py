"""What an edit costs with Auto update on, in Blender (the bpy module), at 1 MP: one edit per node type.

    python bench/interactive.py [--repeat 3] [--only oil,color_mix]
    python bench/interactive.py --window BLENDER [--seconds 4] [--before OTHER_CHECKOUT --rounds 3]

For every medium, a default tree with that medium on the middle level; for the other node types, the default tree.
Each tree is evaluated once; then one parameter of one node is moved ``--repeat`` times, each time as the interface
moves it (the node's Blender property, with the tree's Auto update on), and the add-on's own automatic evaluation is
driven as its timers drive it in a window (``auto_update.flush_pending`` and ``evaluate.finish_background`` in a loop):

* **first shown**: seconds from the edit until a result is in the Output node's image (the quick look at a reduced
  size, where the add-on makes one), the add-on's delay before an automatic evaluation included;
* **full size**: seconds until the full-size result is;
* **longest step**: the longest single call on Blender's thread (binding, publishing) — what drawing waits for;
* **wait for Python**: how much later than asked Blender's thread wakes from a short sleep while the worker runs,
  the median: what each of its calls into Python (a panel, a node drawn) waits for the interpreter.

Floors: first shown ≤ 0.1 s (the blend and colour sliders ≤ 30 ms), full size ≤ 0.5 s. The reference row is one
cv2.GaussianBlur (sigma 5) of the same image, in the same run.

``--window BLENDER``: the frames a real Blender window draws while a slider is dragged (floor: 30 a second). The
extension is built and installed into a scratch home, and tests/drag_window_session.py runs under Xvfb on this photo:
the Oil node's Brush moved at every frame for ``--seconds``, with the result in an Image Editor beside the node editor.
``--before`` builds and installs another checkout's extension too (its own addon/build.py) and runs the two in turns,
``--rounds`` times each: the table gives the medians of each and their ratio. Besides the frames: how much of Blender's
thread auto update's timers took, and how long the Image Editor took to draw a frame while a new result came in.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import statistics
import sys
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
#: Seconds Blender's thread sleeps between two looks at the worker (the bench's stand-in for its drawing).
PAUSE = 0.002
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
    seconds to the first result shown, to the full-size one, of the longest call on Blender's thread, and of its
    median wait for the interpreter while the worker runs (how late a 2 ms sleep of Blender's thread wakes)."""
    from mixmedia.addon import auto_update, evaluate, state

    delay = auto_update.UPDATE_DELAY
    first, full, longest, waits = [], [], [], []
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
            asleep = time.perf_counter()
            time.sleep(PAUSE)
            if tree_state.running is not None:
                waits.append(time.perf_counter() - asleep - PAUSE)
        first.append(delay + shown[0])
        full.append(delay + shown[-1])
        longest.append(max(steps))
    return statistics.median(first), statistics.median(full), statistics.median(longest), statistics.median(waits or [0.0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--only", default="", help="comma-separated node types (rows) to run; default: all")
    parser.add_argument("--window", metavar="BLENDER", help="a Blender binary: measure the frames its window draws during a drag")
    parser.add_argument("--seconds", type=float, default=4.0, help="with --window: how long the slider is dragged")
    parser.add_argument("--before", type=Path, help="with --window: another checkout (main, say) measured in turns with this one")
    parser.add_argument("--rounds", type=int, default=1, help="with --window: sessions per checkout")
    args = parser.parse_args()
    if args.window:
        return window(args.window, args.seconds, args.before, args.rounds)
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

        first, full, longest, wait = drive(tree, edit, args.repeat)
        rows.append((row, f"{param} {values[0]:g}↔{values[1]:g}", first, full, longest, wait))
        print(f"  {row}: {first:.3f} s, {full:.3f} s", flush=True)
        bpy.data.node_groups.remove(tree)
    reference = time_runs(lambda: cv2.GaussianBlur(rgb, (0, 0), 5), 7).median
    addon.unregister()
    print(f"\n1 MP ({rgb.shape[1]}×{rgb.shape[0]}), bpy {bpy.app.version_string}; medians of {args.repeat} edits; "
          f"reference GaussianBlur σ5 {reference * 1000:.1f} ms\n")
    print(markdown_table(["node type", "edit", "first shown s", "full size s", "longest step ms", "wait for Python ms",
                          "× reference (first, full)", "target"],
                         [[row, what, f"{first:.3f}", f"{full:.3f}", f"{longest * 1000:.1f}", f"{wait * 1000:.2f}",
                           f"{first / reference:.1f}, {full / reference:.1f}", verdict(row, first, full)]
                          for row, what, first, full, longest, wait in rows]))


#: The window session that drags a slider.
DRAG_SESSION = Path(__file__).resolve().parents[1] / "tests" / "drag_window_session.py"
#: What the window table shows of each session's report: (row, how it is read from the report, format).
WINDOW_ROWS = [
    ("node editor frames/s, nothing runs", lambda r: r["idle_fps"], "{:.1f}"),
    ("node editor frames/s, slider dragged (floor 30)", lambda r: r["node_editor_fps"], "{:.1f}"),
    ("  dragged / nothing runs", lambda r: r["node_editor_fps"] / r["idle_fps"], "{:.2f}"),
    ("longest wait between frames, dragged s", lambda r: r["node_editor_longest_gap"], "{:.3f}"),
    ("slider moves during the drag", lambda r: r["moves"], "{:.0f}"),
    ("quick looks during the drag", lambda r: r["paintings_dragged"][1] - r["paintings_before"][1], "{:.0f}"),
    ("full-size runs during the drag", lambda r: r["paintings_dragged"][0] - r["paintings_before"][0], "{:.0f}"),
    ("auto update's timers, share of Blender's thread", lambda r: r.get("timers_share", float("nan")), "{:.2f}"),
    ("auto update's longest timer call s", lambda r: r.get("timers_longest", float("nan")), "{:.3f}"),
    ("the slider's moves (property set, updates), share of Blender's thread", lambda r: r.get("moves_share", float("nan")),
     "{:.3f}"),
    ("image editor drawing one frame, dragged s", lambda r: r["dragged_drawing"]["IMAGE_EDITOR"], "{:.3f}"),
    ("settled after letting go s", lambda r: r["settle_seconds"], "{:.2f}"),
]


def installed(blender: str, checkout: Path | None) -> tuple[dict, Path]:
    """A scratch home with the extension built from ``checkout`` (None: this one) installed in ``blender``; its
    environment and folder."""
    home = Path(tempfile.mkdtemp(prefix="mixmedia-drag-"))
    env = {**os.environ, "HOME": str(home), "BLENDER_USER_RESOURCES": str(home / "blender")}
    version = subprocess.run([blender, "-b", "--factory-startup", "--python-expr", "import sys; print('PYTHON', *sys.version_info[:2])"],
                             capture_output=True, text=True, timeout=120, env=env).stdout
    python = ".".join(next(line for line in version.splitlines() if line.startswith("PYTHON ")).split()[1:])
    if checkout is None:
        from mixmedia.addon import build

        zip_path = build.build(home / "zip", ("linux-x64",), (python,))["linux-x64", python]
    else:  # the other checkout's own build script: its add-on and engine in its zip
        subprocess.run([sys.executable, str(checkout / "addon" / "build.py"), "--output-dir", str(home / "zip"),
                        "--platform", "linux-x64", "--python", python], check=True, capture_output=True, timeout=900, env=env)
        (zip_path,) = (home / "zip").glob("*.zip")
    subprocess.run([blender, "--command", "extension", "install-file", "-r", "user_default", "-e", str(zip_path)],
                   capture_output=True, check=True, timeout=300, env=env)
    return env, home


def drag_session(blender: str, env: dict, home: Path, seconds: float, run: int) -> dict:
    """One drag session in ``blender``'s window under Xvfb; its report."""
    photo_path = home / "china.png"
    cv2.imwrite(str(photo_path), cv2.cvtColor(np.round(photo() * 255).astype(np.uint8), cv2.COLOR_RGB2BGR))
    artefacts = home / f"artefacts-{run}"
    done = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", blender, "--python", str(DRAG_SESSION), "--",
                           str(artefacts), str(photo_path), str(seconds)], capture_output=True, text=True, timeout=600, env=env)
    report = json.loads((artefacts / "drag.json").read_text())
    if report["problems"] or "node_editor_fps" not in report:
        raise SystemExit(f"the drag session failed: {report['problems']}\n{(done.stdout + done.stderr)[-3000:]}")
    return report


def window(blender: str, seconds: float, before: Path | None, rounds: int) -> None:
    """The drag session in ``blender``'s window, the extension installed in a scratch home (``before``'s, then this
    checkout's, in turns, ``rounds`` times); the medians of their figures."""
    sides = {"before": installed(blender, before)} if before else {}
    sides["this checkout"] = installed(blender, None)
    reports = {side: [] for side in sides}
    for run in range(rounds):
        for side, (env, home) in sides.items():
            reports[side].append(drag_session(blender, env, home, seconds, run))
            print(f"  {side}, round {run + 1}: {reports[side][-1]['node_editor_fps']:.1f} frames/s dragged", flush=True)
    print(f"\nBlender window ({blender}, Xvfb), 1 MP photo, the Oil node's Brush moved every 1/60 s for {seconds:g} s; "
          f"medians of {rounds} sessions per side, taken in turns\n")
    header = ["", *sides] + (["after / before"] if before else [])
    rows = []
    for name, read, form in WINDOW_ROWS:
        medians = [statistics.median(read(r) for r in reports[side]) for side in sides]
        rows.append([name, *(form.format(m) for m in medians)] + ([f"{medians[1] / medians[0]:.2f}" if medians[0] else "–"]
                                                                   if before else []))
    print(markdown_table(header, rows))


def verdict(row: str, first: float, full: float) -> str:
    floor = 0.030 if row in SLIDERS else 0.1
    return (("ok" if first <= floor else "OVER") + f" (≤ {floor * 1000:.0f} ms) / " + ("ok" if full <= 0.5 else "OVER")
            + " (≤ 0.5 s)")


if __name__ == "__main__":
    main()
