"""What the window tests (tests/test_blender_window.py) read from a window session: its report and screenshots, and the
boxes of a screenshot that the report names (an image shown, a sidebar, the status bar)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np

#: Seconds a window session may take.
TIMEOUT = 300
#: Rows of the screen that Blender's status bar takes, at the bottom (UI scale 1).
STATUS_BAR_ROWS = 24


def window_session(script: Path, name: str, blender: str, env: dict, artefacts: Path, photo: Path, *flags: str) -> dict:
    """Run a window session; its report, with its screenshots read and the tracebacks in Blender's output counted."""
    command = ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", blender, *flags, "--python", str(script), "--", str(artefacts),
               str(photo)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT, env=env)
    log = done.stdout + done.stderr
    (artefacts / f"{name}.log").write_text(log)
    report_path = artefacts / f"{name}.json"
    assert report_path.is_file(), f"the {name} session wrote no report (exit status {done.returncode}):\n{log[-3000:]}"
    report = json.loads(report_path.read_text())
    report["log"], report["tracebacks"] = log, log.count("Traceback (most recent call last)")
    from mixmedia.engine import read

    report["pixels"] = {shot: read(str(artefacts / about["file"])).rgb for shot, about in report["screenshots"].items()}
    return report


def box(shot: dict, name: str) -> tuple[slice, slice]:
    """Rows and columns of a screenshot that a box of the report covers (an image's is cut to its editor's region)."""
    left, top, right, bottom = shot[name]
    if name == "image_box":
        region = shot["region_box"]
        left, top, right, bottom = max(left, region[0]), max(top, region[1]), min(right, region[2]), min(bottom, region[3])
    return slice(int(top), int(bottom)), slice(int(left), int(right))


def near(picture: np.ndarray, color, tolerance: float = 0.04) -> np.ndarray:
    return np.abs(picture - np.asarray(color, np.float32)).max(axis=2) < tolerance


def image_pixels(picture: np.ndarray, shot: dict) -> tuple[np.ndarray, np.ndarray]:
    """The screenshot sampled at the centre of each pixel of the image it shows (rows top-down), and which of them lie in the
    editor's region (the header may cover the image's top)."""
    width, height = shot["image_size"]
    left, top, right, bottom = shot["image_box"]
    xs = np.floor(left + (np.arange(width) + 0.5) / width * (right - left)).astype(int)
    ys = np.floor(top + (np.arange(height) + 0.5) / height * (bottom - top)).astype(int)
    def inside(box):
        return ((ys >= box[1]) & (ys < box[3]))[:, None] & ((xs >= box[0]) & (xs < box[2]))[None, :]

    seen = inside(shot["region_box"])
    for covered in shot["covered_boxes"]:
        seen &= ~inside(covered)
    return picture[np.clip(ys, 0, picture.shape[0] - 1)][:, np.clip(xs, 0, picture.shape[1] - 1)], seen


def changed(report: dict, first: str, second: str, name: str = "region_box", threshold: float = 0.1) -> np.ndarray:
    """Where two screenshots differ inside a box of the second's (a mask of the box)."""
    rows, columns = box(report["screenshots"][second], name)
    return np.abs(report["pixels"][second] - report["pixels"][first])[rows, columns].max(axis=2) > threshold


def status_bar(report: dict, shot: str) -> np.ndarray:
    return report["pixels"][shot][-STATUS_BAR_ROWS:, :-200]  # not its right end, where Blender's version stands
