"""The Mixed Media editor in a real Blender window under Xvfb, used as a user does (tests/blender_window_session.py).

Blender is ``$MIXMEDIA_BLENDER`` or ``blender`` on PATH, the X server ``xvfb-run``; without either the
test skips with the reason, unless ``MIXMEDIA_REQUIRE_BLENDER=1`` (then it fails). The extension is
installed the way users install it, ``blender --command extension install-file``, from
``$MIXMEDIA_EXTENSION_ZIP`` or from a zip built with ``mixmedia.addon.build`` for that Blender's
Python. Screenshots and the session's report are kept in ``$MIXMEDIA_ARTEFACTS`` (else pytest's
temporary folder); the test prints where.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mixmedia import engine
from mixmedia.engine.io.images import Picture

ROOT = Path(__file__).resolve().parent.parent
SESSION = Path(__file__).with_name("blender_window_session.py")
EXAMPLES = sorted((ROOT / "blend_examples").glob("*.blend"))
#: Whole session: three examples, every node type, evaluations, auto update and the gallery (about 90 s measured).
TIMEOUT = 300


def tool(name: str, variable: str | None = None) -> str | None:
    return os.environ.get(variable) if variable and os.environ.get(variable) else shutil.which(name)


@pytest.fixture(scope="module")
def blender() -> str:
    found = {"Blender": tool("blender", "MIXMEDIA_BLENDER"), "xvfb-run": tool("xvfb-run"), "ImageMagick's import": tool("import")}
    missing = [name for name, path in found.items() if not path]
    if missing:
        reason = f"no {', no '.join(missing)} (set MIXMEDIA_BLENDER, or install them)"
        if os.environ.get("MIXMEDIA_REQUIRE_BLENDER") == "1":
            pytest.fail(reason)
        pytest.skip(reason)
    return found["Blender"]


def blender_python(blender: str, home: Path) -> str:
    done = subprocess.run([blender, "-b", "--factory-startup", "--python-expr", "import sys; print('PYTHON', *sys.version_info[:2])"],
                          capture_output=True, text=True, timeout=120, env=blender_env(home))
    return ".".join(re.search(r"^PYTHON (\d+) (\d+)$", done.stdout, re.M).groups())


def blender_env(home: Path) -> dict:
    """Blender's user folders (preferences, extensions) in a scratch home."""
    return {**os.environ, "HOME": str(home), "BLENDER_USER_RESOURCES": str(home / "blender")}


def extension_zip(blender: str, home: Path, folder: Path) -> Path:
    given = os.environ.get("MIXMEDIA_EXTENSION_ZIP")
    if given:
        return Path(given)
    from mixmedia.addon import build

    python = blender_python(blender, home)
    return build.build(folder, ("linux-x64",), (python,))["linux-x64", python]


@pytest.fixture(scope="module")
def installed(blender, tmp_path_factory) -> Path:
    """A scratch home whose Blender has the extension installed and enabled; returns the home."""
    home = tmp_path_factory.mktemp("blender-home")
    zip_path = extension_zip(blender, home, tmp_path_factory.mktemp("zip"))
    done = subprocess.run([blender, "--command", "extension", "install-file", "-r", "user_default", "-e", str(zip_path)],
                          capture_output=True, text=True, timeout=300, env=blender_env(home))
    assert done.returncode == 0, done.stdout + done.stderr
    return home


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory) -> Path:
    folder = Path(os.environ.get("MIXMEDIA_ARTEFACTS") or tmp_path_factory.mktemp("blender-window"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"\nscreenshots and report of the Blender window session: {folder}")
    return folder


@pytest.fixture(scope="module")
def photo(artefacts) -> Path:
    from skimage import data

    import cv2

    rgb = cv2.resize(data.coffee(), (360, 240), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    return engine.write(artefacts / "photo.png", Picture(rgb))


@pytest.fixture(scope="module")
def session(blender, installed, artefacts, photo) -> dict:
    """Run the session once; its report, with Blender's output and the tracebacks counted in it."""
    assert EXAMPLES, "no blend_examples/*.blend"
    command = ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", blender, "--python", str(SESSION), "--",
               str(artefacts), str(photo), *map(str, EXAMPLES)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT, env=blender_env(installed))
    log = done.stdout + done.stderr
    (artefacts / "blender.log").write_text(log)
    report_path = artefacts / "report.json"
    assert report_path.is_file(), f"the session wrote no report (exit status {done.returncode}):\n{log[-3000:]}"
    report = json.loads(report_path.read_text())
    report["log"], report["tracebacks"] = log, log.count("Traceback (most recent call last)")
    return report


def test_the_session_ran_every_step_with_no_traceback(session):
    assert session.get("registered_by") == "extension", session["problems"]
    assert session["steps"][-1] == "done", session["steps"]
    for example in EXAMPLES:
        steps = [s for s in session["steps"] if s.startswith(example.stem)]
        for what in ("evaluate", "every sidebar panel", "auto update arrived", "add every node type"):
            assert any(what in s for s in steps), (example.stem, what, steps)
    assert any("gallery {'FINISHED'}" in s for s in session["steps"]) and any("use a look" in s for s in session["steps"])
    assert session["tracebacks"] == 0, session["log"][-5000:]


def test_nodes_are_drawn_no_larger_than_the_layout_reserves_and_none_overlap(session):
    assert session["problems"] == []
    sizes = [size for where in session["sizes"].values() for size in where.values()]
    assert {size["type"] for size in sizes} >= {"image_input", "detail_map", "cluster", "close", "level_mask", "poisson_fuse",
                                                 "color_mix", "output"}
    assert all(size["drawn"][1] > 0 for size in sizes)  # drawn, so measured


def test_every_step_left_a_screenshot(session, artefacts):
    shots = [artefacts / name for name in session["screenshots"]]
    assert len(shots) >= 6 * len(EXAMPLES)
    for shot in shots:
        from mixmedia.engine import read

        picture = read(str(shot)).rgb
        assert picture.shape[:2] == (1000, 1600) and picture.std() > 0.02, shot  # not a black or blank capture
