"""A new user's first minute in a real Blender: install the extension zip, then the first render of an example at 0.3 MP.

Run it where a ``blender`` binary is — here, in the Debian 13 root of the support matrix (Debian's Blender 4.3.2):

    python tests/blender_matrix.py --exec "/v313/bin/python bench/blender_binary.py --zip dist/mixmedia-0.1.0-linux-x64.zip"

Each run starts from an empty user folder, so every install and every render is a first one. Prints medians and the
ratio of Blender's first render to the same render by ``mixmedia render`` as a whole process, measured in the same run.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
from timing import markdown_table, seconds_of

from mixmedia import engine
from mixmedia.engine.io.images import Picture

EXAMPLE = Path(__file__).resolve().parent.parent / "blend_examples" / "still_life.blend"


def timed(command: list[str], env: dict[str, str]) -> float:
    return seconds_of(lambda: subprocess.run(command, env=env, check=True, capture_output=True))


def one_run(blender: str, zip_path: Path, photo: Path, folder: Path) -> tuple[float, float, float]:
    user = folder / "user"
    shutil.rmtree(user, ignore_errors=True)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")} | {"BLENDER_USER_RESOURCES": str(user), "HOME": str(user)}
    install = timed([blender, "--command", "extension", "install-file", "-r", "user_default", "-e", str(zip_path)], env)
    expr = f"import bpy; bpy.ops.mixmedia.render(input={str(photo)!r}, output={str(folder / 'blender.png')!r})"
    render = timed([blender, "-b", str(EXAMPLE), "--python-expr", expr], env)
    mixmedia = str(Path(sys.executable).with_name("mixmedia"))
    reference = timed([mixmedia, "render", str(photo), "-o", str(folder / "mixmedia.png")], env)
    return install, render, reference


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--zip", type=Path, required=True, help="the linux-x64 extension zip")
    parser.add_argument("--blender", default=shutil.which("blender") or "blender")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    from skimage import data

    with tempfile.TemporaryDirectory() as work:
        folder = Path(work)
        rgb = cv2.resize(data.astronaut(), (640, 480), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
        photo = engine.write(folder / "photo.png", Picture(rgb))
        runs = [one_run(args.blender, args.zip.resolve(), photo, folder) for _ in range(args.runs)]
    install, render, reference = (statistics.median(column) for column in zip(*runs))
    print(markdown_table([f"step (0.31 MP, median of {args.runs})", "s"],
                         [["`blender --command extension install-file`", f"{install:.1f}"],
                          ["`blender -b still_life.blend`: first render", f"{render:.1f}"],
                          ["install + first render", f"{install + render:.1f}"],
                          ["`mixmedia render` (whole process, reference)", f"{reference:.1f}"]]))
    print(f"first render / mixmedia render: {render / reference:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
