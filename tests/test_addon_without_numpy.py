"""A Blender without numpy (Debian's ``blender`` package does not depend on python3-numpy): installing and enabling the
extension prints one message naming what to install, not a traceback, at the install and at every later start.

numpy is hidden from the real Blender binary by an empty folder bind-mounted over it in a mount namespace of the run's
own (Python then finds an empty namespace package of that name, which the add-on tells from numpy). Runs in the Debian
unstable cell of tests/blender_matrix.py; elsewhere it skips, or fails under ``MIXMEDIA_REQUIRE_BLENDER=1``.
"""

from __future__ import annotations

import importlib.util
import os
import shlex
import subprocess
import sys
from pathlib import Path


_spec = importlib.util.spec_from_file_location("farm_node", Path(__file__).with_name("farm_node.py"))
farm = sys.modules["farm_node"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(farm)

TIMEOUT = 300
MESSAGE = "Mixed Media needs numpy"
STATE = ("import bpy, importlib; print('NUMPY_FOUND=' + str(hasattr(importlib.import_module('numpy'), 'ndarray'))); "
         "print('ENABLED=' + str('bl_ext.user_default.mixmedia' in bpy.context.preferences.addons))")


def without_numpy(blender: Path, numpy_folder: Path, empty: Path, *args: str) -> list[str]:
    mount = f"mount --bind {shlex.quote(str(empty))} {shlex.quote(str(numpy_folder))}"
    return ["unshare", "--mount", "--propagation", "unchanged", "sh", "-c", mount + " && exec " + shlex.join([str(blender), *args])]


def test_without_numpy_the_extension_says_what_to_install_instead_of_a_traceback(blender_binary, extension_zip, tmp_path):
    farm.require_private_mounts("hiding numpy from Blender")
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "LANG": "C.UTF-8", "HOME": str(tmp_path / "home")}
    found = subprocess.run([str(blender_binary), "-b", "--python-expr", "import numpy; print('NUMPY=' + numpy.__path__[0])"],
                           env=env, capture_output=True, text=True, timeout=TIMEOUT)
    numpy_folder = Path(found.stdout.split("NUMPY=")[1].split()[0])
    (tmp_path / "empty").mkdir()
    for args in (("--command", "extension", "install-file", "-r", "user_default", "-e", str(extension_zip)),
                 ("-b", "--python-expr", STATE)):
        done = subprocess.run(without_numpy(blender_binary, numpy_folder, tmp_path / "empty", *args), env=env,
                              capture_output=True, text=True, timeout=TIMEOUT)
        output = done.stdout + done.stderr
        assert done.returncode == 0, output[-3000:]
        assert "Traceback" not in output and "incompatible" not in output, output[-3000:]
        assert output.count(MESSAGE) == 1, output[-3000:]
        line = next(line for line in output.splitlines() if MESSAGE in line)
        assert "python3-numpy" in line and "-m pip install numpy" in line, line
    assert "NUMPY_FOUND=False" in output and "ENABLED=True" in output, output[-3000:]
