"""A farm node's first render: the extension in a read-only system repository, a fresh home, Blender headless.

Run it as root where a ``blender`` binary is — here, in a Debian root of the support matrix:

    python tests/blender_matrix.py --cell debian-sid --exec "/v314/bin/python bench/farm.py --zip dist/mixmedia-0.1.0-linux_x64-python3.14.zip"

Each cold run is a new node: the zip unpacked once into ``$BLENDER_SYSTEM_EXTENSIONS/system/mixmedia/`` (bind-mounted
read-only, as tests/farm_node.py sets it up), an empty home, so Blender unpacks the extension's wheels and numba loads
the shipped kernels for the first time. The reference, measured in the same run: the same node's next render (warm).
Every figure is a whole Blender process (start, add-on, render of the example at 0.3 MP, exit). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
from timing import seconds_of

from mixmedia import engine
from mixmedia.engine.io.images import Picture

TESTS = Path(__file__).resolve().parent.parent / "tests"
_spec = importlib.util.spec_from_file_location("farm_node", TESTS / "farm_node.py")
farm = sys.modules["farm_node"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(farm)

EXAMPLE = TESTS.parent / "blend_examples" / "still_life.blend"


def node_render(blender: str, system: Path, extension: Path, home: Path, photo: Path, variables: dict) -> float:
    """Seconds of one whole Blender process that renders the example on ``photo`` on the node whose home is ``home``."""
    work = home.parent
    script = farm.render_script(photo, work / "out.png", work / "preset.json")
    command = farm.node_command(Path(blender), EXAMPLE, script, extension)
    env = farm.node_environment(home, system) | variables
    return seconds_of(lambda: subprocess.run(command, env=env, check=True, capture_output=True))


def one_node(blender: str, system: Path, extension: Path, photo: Path, folder: Path, variables: dict) -> tuple[float, float]:
    """A new node's first render, then its second; their seconds."""
    shutil.rmtree(folder, ignore_errors=True)
    home = folder / "home"
    home.mkdir(parents=True)
    cold = node_render(blender, system, extension, home, photo, variables)
    warm = node_render(blender, system, extension, home, photo, variables)
    return cold, warm


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--zip", type=Path, required=True, help="the linux-x64 extension zip for this Blender's Python")
    parser.add_argument("--blender", default=shutil.which("blender") or "blender")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    if reason := farm.can_mount():
        raise SystemExit(f"bench/farm.py: a read-only system repository needs private mounts: {reason}")
    from skimage import data

    version = subprocess.run([args.blender, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    with tempfile.TemporaryDirectory() as work:
        folder = Path(work)
        rgb = cv2.resize(data.astronaut(), (640, 480), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
        photo = engine.write(folder / "photo.png", Picture(rgb))
        system = folder / "system-extensions"
        extension = farm.install_system_extension(args.zip.resolve(), system)
        rows = {}
        for label, variables in (("numba's defaults", {}), ("NUMBA_CACHE_DIR in the node's cache",
                                                              {"NUMBA_CACHE_DIR": str(folder / "node" / "home" / "numba")})):
            runs = [one_node(args.blender, system, extension, photo, folder / "node", variables) for _ in range(args.runs)]
            rows[label] = [statistics.median(column) for column in zip(*runs)]
    print(f"{version}, the example still_life.blend on a 640×480 photo, median of {args.runs} nodes, whole Blender processes\n")
    print("| node | first render (cold node) | next render (warm) | cold / warm |")
    print("|---|---|---|---|")
    for label, (cold, warm) in rows.items():
        print(f"| {label} | {cold:.1f} s | {warm:.1f} s | {cold / warm:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
