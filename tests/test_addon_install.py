"""The extension zip: built with Blender's builder, installed into a clean Blender, evaluated from the installed copy.

The installing Blender runs in a subprocess that sees only bpy and numpy (``python -S`` with a
PYTHONPATH of links to those two), so mixmedia, scipy, OpenCV and scikit-learn can only come from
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
from mixmedia.engine.imageio import Picture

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
    import mixmedia.nodes, scipy, cv2, sklearn
    from bl_ext.user_default.mixmedia import bridge, convert

    tree = convert.new_tree(mixmedia.nodes.standard_graph(filters), "painting")
    tree.nodes["photo"].blender_image = bpy.data.images.load(photo)
    result = bpy.ops.mixmedia.evaluate_tree(tree="painting")
    np.save(out, bridge.read_image(bpy.data.images["Mixed Media"], "result"))
    print("REPORT " + json.dumps({
        "result": sorted(result), "install_seconds": installed - start, "evaluate_seconds": time.perf_counter() - installed,
        "files": {name: module.__file__ for name, module in
                  [("extension", extension), ("mixmedia", mixmedia.nodes), ("scipy", scipy), ("cv2", cv2), ("sklearn", sklearn)]},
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
    from mixmedia.addon.build import build

    return build(tmp_path_factory.mktemp("dist"))


def test_the_zip_holds_the_addon_and_its_wheels(zip_path):
    with zipfile.ZipFile(zip_path) as archive:
        names = archive.namelist()
        manifest = archive.read("blender_manifest.toml").decode()
    assert "__init__.py" in names and "tree.py" in names
    wheels = [n for n in names if n.startswith("wheels/")]
    for package in ("mixmedia-", "scipy-", "opencv_contrib_python_headless-4.11.0.86", "scikit_learn-", "joblib-", "threadpoolctl-"):
        assert any(w.startswith("wheels/" + package) for w in wheels), package
    assert not any(w.startswith("wheels/numpy") for w in wheels)  # Blender ships numpy
    assert all(f'"./{w}"' in manifest for w in wheels)
    assert 'id = "mixmedia"' in manifest and 'blender_version_min = "4.2.0"' in manifest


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
    assert np.abs(np.load(tmp_path / "out.npy") - expected).max() < 1e-4
    print(f"install {report['install_seconds']:.1f} s, evaluate {report['evaluate_seconds']:.1f} s")
