"""A new user's first minute in a real Blender: install the extension zip, then the first render of an example at 0.3 MP
and the first Evaluate of the default tree at 1 MP.

Run it where a ``blender`` binary is — here, in the Debian 13 root of the support matrix (Debian's Blender 4.3.2):

    python tests/blender_matrix.py --exec "/v313/bin/python bench/blender_binary.py --zip dist/mixmedia-0.1.0-linux-x64.zip"
    python bench/blender_binary.py --bpy-python BEFORE/bin/python --bpy-python AFTER/bin/python

``--bpy-python`` times instead the first Evaluate in the bpy module (Blender as a Python module) of each Python given,
each a new process with empty numba, user and Blender folders (mixmedia as that Python's environment installed it).

Each run starts from an empty user folder, so every install and every render is a first one. Prints medians and the
ratio of Blender's first render to the same render by ``mixmedia render`` as a whole process, measured in the same run.
The first Evaluate is timed inside Blender (the operator as the Evaluate button runs it headless: the default tree of
watercolour, oil and pencil on a 1 MP photo in a new file), and reports whether numba was imported for it.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from timing import markdown_table, seconds_of

from mixmedia import engine
from mixmedia.engine.io.images import Picture

EXAMPLE = Path(__file__).resolve().parent.parent / "blend_examples" / "still_life.blend"


#: Run by ``blender -b --python``: the default tree on a 1 MP photo, then its first Evaluate, timed.
FIRST_EVALUATE = """
import sys, time
import bpy
import numpy as np
from mixmedia import nodes
from mixmedia.addon import convert

h, w = 817, 1224  # 1 MP
rgb = np.load(sys.argv[sys.argv.index("--") + 1])
image = bpy.data.images.new("photo", w, h)
rgba = np.ones((h, w, 4), np.float32)
rgba[..., :3] = rgb[::-1]
image.pixels.foreach_set(rgba.ravel())
if not hasattr(bpy.types, "MIXMEDIA_OT_evaluate_tree"):  # the bpy module: the add-on is not an enabled extension there
    from mixmedia import addon
    addon.register()
tree = convert.new_tree(nodes.standard_graph(nodes.DEFAULT_FILTERS), "first")
tree.nodes["photo"].blender_image = image
start = time.perf_counter()
assert bpy.ops.mixmedia.evaluate_tree(tree=tree.name) == {"FINISHED"}
print(f"FIRST_EVALUATE {time.perf_counter() - start:.3f} NUMBA {'numba' in sys.modules}", flush=True)
for name, module in list(sys.modules.items()):  # the add-on's state, whichever package Blender loaded it as
    if name.endswith(".state") and isinstance(getattr(module, "STATES", None), dict):
        module.STATES.clear()  # the same tree evaluated again from scratch: the first Evaluate less what only a first one costs
start = time.perf_counter()
assert bpy.ops.mixmedia.evaluate_tree(tree=tree.name) == {"FINISHED"}
print(f"AGAIN {time.perf_counter() - start:.3f}", flush=True)
"""


def first_evaluate(blender: str, env: dict[str, str], photo_array: Path, folder: Path) -> tuple[float, float, bool]:
    """The first Evaluate's seconds in a new Blender process, a second one's from scratch, and whether numba was
    imported for the first."""
    script = folder / "first_evaluate.py"
    script.write_text(FIRST_EVALUATE, encoding="utf-8")
    done = subprocess.run([blender, "-b", "--python", str(script), "--", str(photo_array)], env=env,
                          check=True, capture_output=True, text=True)
    found = re.search(r"^FIRST_EVALUATE ([\d.]+) NUMBA (\w+)$", done.stdout, re.M)
    again = re.search(r"^AGAIN ([\d.]+)$", done.stdout, re.M)
    if found is None or again is None:
        raise SystemExit(f"the first Evaluate did not run:\n{done.stdout[-2000:]}{done.stderr[-2000:]}")
    return float(found.group(1)), float(again.group(1)), found.group(2) == "True"


def timed(command: list[str], env: dict[str, str]) -> float:
    return seconds_of(lambda: subprocess.run(command, env=env, check=True, capture_output=True))


def one_run(blender: str, zip_path: Path, photo: Path, folder: Path) -> tuple[float, float, float, float, float, bool]:
    user = folder / "user"
    shutil.rmtree(user, ignore_errors=True)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")} | {"BLENDER_USER_RESOURCES": str(user), "HOME": str(user)}
    install = timed([blender, "--command", "extension", "install-file", "-r", "user_default", "-e", str(zip_path)], env)
    expr = f"import bpy; bpy.ops.mixmedia.render(input={str(photo)!r}, output={str(folder / 'blender.png')!r})"
    render = timed([blender, "-b", str(EXAMPLE), "--python-expr", expr], env)
    mixmedia = str(Path(sys.executable).with_name("mixmedia"))
    reference = timed([mixmedia, "render", str(photo), "-o", str(folder / "mixmedia.png")], env)
    shutil.rmtree(user, ignore_errors=True)  # a fresh Blender again: installed, nothing run yet
    timed([blender, "--command", "extension", "install-file", "-r", "user_default", "-e", str(zip_path)], env)
    evaluate, again, numba = first_evaluate(blender, env, folder / "photo_1mp.npy", folder)
    return install, render, reference, evaluate, again, numba


def bpy_first_evaluates(pythons: list[str], runs: int) -> None:
    """The first Evaluate's median seconds in the bpy module of each of ``pythons``, each run in new cache folders."""
    from skimage import data

    rows = []
    with tempfile.TemporaryDirectory() as work:
        folder = Path(work)
        np.save(folder / "photo_1mp.npy", cv2.resize(data.astronaut(), (1224, 817), interpolation=cv2.INTER_AREA).astype(np.float32) / 255)
        for python in pythons:
            seconds, numba = [], set()
            for run in range(runs):
                caches = folder / f"caches-{len(rows)}-{run}"
                env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "NUMBA_", "MIXMEDIA_"))} | {
                    "XDG_CACHE_HOME": str(caches / "user"), "NUMBA_CACHE_DIR": str(caches / "numba"),
                    "BLENDER_USER_RESOURCES": str(caches / "blender")}
                script = folder / "first_evaluate.py"
                script.write_text(FIRST_EVALUATE, encoding="utf-8")
                start = time.perf_counter()
                done = subprocess.run([python, str(script), "--", str(folder / "photo_1mp.npy")], env=env, check=True,
                                      capture_output=True, text=True)
                whole = time.perf_counter() - start
                found = re.search(r"^FIRST_EVALUATE ([\d.]+) NUMBA (\w+)$", done.stdout, re.M)
                again = re.search(r"^AGAIN ([\d.]+)$", done.stdout, re.M)
                seconds.append((float(found.group(1)), float(again.group(1)), whole))
                numba.add(found.group(2))
            evaluate, again, whole = (statistics.median(column) for column in zip(*seconds))
            rows.append([python, f"{evaluate:.2f}", f"{again:.2f}", f"{whole:.2f}", ", ".join(sorted(numba)),
                         f"3.0 {'ok' if evaluate <= 3 else 'OVER'}"])
    print(markdown_table([f"bpy module's Python (median of {runs})", "first Evaluate, 1 MP s", "again, same process s",
                          "whole process s", "numba imported", "target s"], rows))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--zip", type=Path, help="the linux-x64 extension zip")
    parser.add_argument("--bpy-python", action="append", help="time the first Evaluate in this Python's bpy module (repeatable)")
    parser.add_argument("--blender", default=shutil.which("blender") or "blender")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    if args.bpy_python:
        bpy_first_evaluates(args.bpy_python, args.runs)
        return 0
    if args.zip is None:
        parser.error("give --zip or --bpy-python")
    from skimage import data

    with tempfile.TemporaryDirectory() as work:
        folder = Path(work)
        rgb = cv2.resize(data.astronaut(), (640, 480), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
        photo = engine.write(folder / "photo.png", Picture(rgb))
        np.save(folder / "photo_1mp.npy", cv2.resize(data.astronaut(), (1224, 817), interpolation=cv2.INTER_AREA).astype(np.float32) / 255)
        runs = [one_run(args.blender, args.zip.resolve(), photo, folder) for _ in range(args.runs)]
    install, render, reference, evaluate, again = (statistics.median(column) for column in list(zip(*runs))[:5])
    numba = sorted({run[5] for run in runs})
    print(markdown_table([f"step (0.31 MP, median of {args.runs})", "s"],
                         [["`blender --command extension install-file`", f"{install:.1f}"],
                          ["`blender -b still_life.blend`: first render", f"{render:.1f}"],
                          ["install + first render", f"{install + render:.1f}"],
                          ["`mixmedia render` (whole process, reference)", f"{reference:.1f}"],
                          [f"first Evaluate of the default tree at 1 MP (numba imported: {numba})", f"{evaluate:.2f}"],
                          ["the same Evaluate again from scratch, same process", f"{again:.2f}"]]))
    print(f"first render / mixmedia render: {render / reference:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
