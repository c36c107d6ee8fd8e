"""Farms: the extension installed once into a read-only system repository renders from a fresh home directory in the
real Blender binary, with numba's cache and the compiled kernels in the node's own writable cache, never in the
extension's folder (tests/farm_node.py sets the node up).

Runs where a ``blender`` executable is and private mounts can be made (the Debian unstable cell of
tests/blender_matrix.py); elsewhere it skips, or fails under ``MIXMEDIA_REQUIRE_BLENDER=1``.
"""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from mixmedia import engine
from mixmedia.engine.io.images import Picture

_spec = importlib.util.spec_from_file_location("farm_node", Path(__file__).with_name("farm_node.py"))
farm = sys.modules["farm_node"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(farm)

EXAMPLE = Path(__file__).resolve().parent.parent / "blend_examples" / "still_life.blend"
TIMEOUT = 300
#: What Blender or numba print when something tried to write where it may not.
WRITE_FAILURES = ("Read-only file system", "Permission denied", "cannot cache", "NumbaWarning")


@pytest.fixture(scope="module")
def system_repository(blender_binary, extension_zip, tmp_path_factory):
    """The zip unpacked into a system repository, as an administrator does once for every node."""
    farm.require_private_mounts("a read-only system repository")
    system = tmp_path_factory.mktemp("system-extensions")
    return system, farm.install_system_extension(extension_zip, system)


@pytest.fixture(scope="module")
def photo(tmp_path_factory) -> Path:
    """A real portrait (skimage's astronaut) at 400×400, as a PNG."""
    from skimage import data

    rgb = cv2.resize(data.astronaut(), (400, 400), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    return engine.write(tmp_path_factory.mktemp("photo") / "astronaut.png", Picture(rgb))


def render_on_a_node(blender, system, folder, photo, work: Path, read_only: bool, variables=()) -> tuple[str, dict]:
    """One node's first render (fresh home) of the example; Blender's output and numba's cache report."""
    home = work / "home"
    home.mkdir()
    script = farm.render_script(photo, work / "out.png", work / "preset.json")
    env = farm.node_environment(home, system) | dict(variables)
    done = subprocess.run(farm.node_command(blender, EXAMPLE, script, folder, read_only), env=env, capture_output=True,
                          text=True, timeout=TIMEOUT)
    output = done.stdout + done.stderr
    assert done.returncode == 0 and "Traceback" not in output, output[-3000:]
    assert not [line for line in output.splitlines() if any(failure in line for failure in WRITE_FAILURES)], output[-3000:]
    kernels = ast.literal_eval(output.split("KERNELS=")[1].splitlines()[0])
    assert Path(output.split("ENGINE=")[1].splitlines()[0]).is_relative_to(home)  # the wheel Blender unpacked for the node
    return output, kernels


def test_a_read_only_system_extension_renders_from_a_fresh_home_with_numbas_cache_in_the_node_cache(
        blender_binary, system_repository, photo, tmp_path):
    system, folder = system_repository
    before = farm.files_under(folder)
    numba_cache = tmp_path / "node-cache" / "numba"  # what a farm's image sets NUMBA_CACHE_DIR to
    _, kernels = render_on_a_node(blender_binary, system, folder, photo, tmp_path, read_only=True,
                                  variables={"NUMBA_CACHE_DIR": str(numba_cache)})
    assert farm.files_under(folder) == before
    farm.assert_the_painting_is_the_presets(tmp_path, photo)
    # Every kernel came from the cache the zip ships, copied into the node's numba cache: the node compiled nothing.
    assert kernels and [name for name, (_, compiled) in kernels.items() if compiled] == [], kernels
    assert any(numba_cache.rglob("*.nbc"))


def test_a_writable_system_extension_gets_nothing_but_pythons_bytecode(blender_binary, system_repository, photo, tmp_path):
    """The same node with the repository writable and numba's defaults: nothing of ours is written into the extension's
    folder (Python keeps the add-on modules' bytecode there, as it does beside any module it may write beside)."""
    system, folder = system_repository
    before = farm.files_under(folder)
    _, kernels = render_on_a_node(blender_binary, system, folder, photo, tmp_path, read_only=False)
    after = farm.files_under(folder)
    assert {name: stat for name, stat in after.items() if name in before} == before
    added = sorted(set(after) - set(before))
    assert all(Path(name).parent.name == "__pycache__" and name.endswith(".pyc") for name in added), added
    assert kernels and [name for name, (_, compiled) in kernels.items() if compiled] == [], kernels
    farm.assert_the_painting_is_the_presets(tmp_path, photo)
