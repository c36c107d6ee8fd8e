"""The extension zip: built with Blender's builder, installed into a clean Blender, evaluated from the installed copy.

The installing Blender runs in a subprocess that sees only bpy and numpy (``python -S`` with a
PYTHONPATH of links to those two), so mixmedia, scipy, OpenCV and numba can only come from
the wheels inside the zip.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest

from mixmedia import engine, nodes
from mixmedia.addon.build import ADDON_DIR
from mixmedia.engine.io.images import Picture

pytest.importorskip("bpy")

FILTERS = ["oil", "watercolor"]

INSTALL_AND_EVALUATE = textwrap.dedent("""
    import json, sys, time
    import numpy as np
    import bpy

    zip_path, photo, out = sys.argv[1:4]
    filters = json.loads(sys.argv[4])
    start = time.perf_counter()
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    installed = time.perf_counter()
    extension = sys.modules["bl_ext.user_default.mixmedia"]
    import mixmedia.nodes, scipy, cv2, numba
    from bl_ext.user_default.mixmedia import bridge, convert

    tree = convert.new_tree(mixmedia.nodes.standard_graph(filters), "painting")
    tree.nodes["photo"].blender_image = bpy.data.images.load(photo)
    result = bpy.ops.mixmedia.evaluate_tree(tree="painting")
    np.save(out, bridge.read_image(bpy.data.images["Mixed Media"], "result"))
    print("REPORT " + json.dumps({
        "result": sorted(result), "install_seconds": installed - start, "evaluate_seconds": time.perf_counter() - installed,
        "files": {name: module.__file__ for name, module in
                  [("extension", extension), ("mixmedia", mixmedia.nodes), ("scipy", scipy), ("cv2", cv2), ("numba", numba)]},
        "preset": convert.tree_to_graph(tree)[0].to_json()}))
""")


def only_bpy_and_numpy(folder: Path) -> Path:
    """A folder of links to the bpy and numpy packages and nothing else."""
    folder.mkdir()
    for name in ("bpy", "numpy", "numpy.libs"):
        spec = importlib.util.find_spec(name.split(".")[0])
        source = Path(spec.submodule_search_locations[0]).parent / name
        if source.exists():
            (folder / name).symlink_to(source)
    return folder


@pytest.fixture(scope="module")
def zip_path(tmp_path_factory):
    """The zip for the platform and Python this test runs on (tests/test_extension_wheels.py checks all of them)."""
    from mixmedia.addon.build import build, this_platform

    platform, python = this_platform(), f"{sys.version_info.major}.{sys.version_info.minor}"
    return build(tmp_path_factory.mktemp("dist"), (platform,), (python,))[platform, python]


def test_the_zip_holds_the_addon_and_wheels_for_this_python(zip_path):
    with zipfile.ZipFile(zip_path) as archive:
        names = archive.namelist()
    assert sorted(p.name for p in ADDON_DIR.glob("*.py")) == sorted(n for n in names if "/" not in n and n.endswith(".py"))
    this_python = f"-cp{sys.version_info.major}{sys.version_info.minor}-"
    for package in ("scipy-", "numba-", "llvmlite-", "xxhash-", "openexr-"):
        assert any(n.startswith("wheels/" + package) and this_python in n for n in names), package
    for package in ("opencv_contrib_python_headless-", "psutil-", "av-"):  # one wheel for every Python
        assert any(n.startswith("wheels/" + package) and "-abi3-" in n for n in names), package
    assert not any(n.startswith("wheels/numpy") for n in names)  # Blender ships numpy


def test_the_installed_extension_evaluates_a_tree_with_its_own_copy(zip_path, tmp_path):
    from skimage import data

    rgb = cv2.resize(data.astronaut(), (80, 80), interpolation=cv2.INTER_AREA)
    photo = engine.write(tmp_path / "astronaut.png", Picture(rgb.astype(np.float32) / 255))
    user = tmp_path / "user"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env.update(BLENDER_USER_RESOURCES=str(user), PYTHONPATH=str(only_bpy_and_numpy(tmp_path / "path")))
    run = subprocess.run([sys.executable, "-S", "-c", INSTALL_AND_EVALUATE, str(zip_path), str(photo), str(tmp_path / "out.npy"),
                          json.dumps(FILTERS)], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr[-3000:]
    report = json.loads(next(line for line in run.stdout.splitlines() if line.startswith("REPORT "))[7:])
    assert report["result"] == ["FINISHED"]
    for name, path in report["files"].items():
        assert Path(path).resolve().is_relative_to(user.resolve()), (name, path)
    expected = nodes.Executor().run(nodes.loads(report["preset"]), engine.read(photo).rgb).output
    # Within a level of 8 bits: the installed copy runs the zip's own OpenCV and SciPy (4.11, 1.16), which need not be the
    # versions of this environment (the Debian cell has OpenCV 5.1 and SciPy 1.18), as tests/test_blender_binary.py allows.
    assert np.abs(np.load(tmp_path / "out.npy") - expected).max() <= 1 / 255
    print(f"install {report['install_seconds']:.1f} s, evaluate {report['evaluate_seconds']:.1f} s")
