"""The install's library of kernels compiled ahead of time (setup.py, build_backend.py): asked for only when wanted, looked for
in the package before the user's cache, and never failing an install on a machine without a C compiler."""

from __future__ import annotations

import importlib.util
import sys
import tomllib
from pathlib import Path

import numpy

from mixmedia.engine.runtime import ahead_of_time

ROOT = Path(__file__).resolve().parents[1]


def load_root_module(name: str):
    spec = importlib.util.spec_from_file_location(f"mixmedia_root_{name}", ROOT / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_build_asks_for_the_engines_dependencies_only_when_the_kernels_are_compiled(monkeypatch):
    backend = load_root_module("build_backend")
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["dependencies"]
    monkeypatch.delenv(ahead_of_time.SWITCH_VARIABLE, raising=False)
    asked = backend.kernel_build_requirements()
    assert f"numpy=={numpy.__version__}" in asked  # this environment's numpy, which the library must be built on
    assert set(asked) - {f"numpy=={numpy.__version__}"} < set(declared)
    assert any(r.startswith("numba") for r in asked) and any(r.startswith("opencv") for r in asked)
    assert not [r for r in asked if r.lower().startswith(("av", "openexr"))]
    monkeypatch.setenv(ahead_of_time.SWITCH_VARIABLE, "off")
    assert backend.kernel_build_requirements() == []


def test_without_a_c_compiler_the_install_goes_on_and_says_why(tmp_path, monkeypatch):
    setup = load_root_module("setup")
    bare = tmp_path / "bin"  # a PATH with Python and no C compiler
    bare.mkdir()
    (bare / "python3").symlink_to(sys.executable)
    monkeypatch.setenv("PATH", str(bare))
    monkeypatch.delenv("CC", raising=False)
    why_not = setup.build_library(tmp_path / "kernels")
    assert why_not is not None and "no C compiler" in why_not, why_not
    assert not list((tmp_path / "kernels").glob("kernels-*"))


def test_the_packages_own_library_is_looked_for_before_the_users_and_an_explicit_folder_alone(tmp_path, monkeypatch):
    monkeypatch.delenv(ahead_of_time.FOLDER_VARIABLE, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert ahead_of_time.search_folders() == [ahead_of_time.SHIPPED_FOLDER, tmp_path / "mixmedia" / "kernels"]
    monkeypatch.setenv(ahead_of_time.FOLDER_VARIABLE, str(tmp_path / "mine"))
    assert ahead_of_time.search_folders() == [tmp_path / "mine"]



def test_enabling_the_add_on_without_a_library_starts_its_build_once_with_blenders_own_path(tmp_path, monkeypatch):
    import subprocess

    from mixmedia import addon

    monkeypatch.setenv(ahead_of_time.SWITCH_VARIABLE, "auto")
    monkeypatch.setenv(ahead_of_time.FOLDER_VARIABLE, str(tmp_path))  # no library there
    monkeypatch.setattr(ahead_of_time, "_loaded", [])
    monkeypatch.setattr(ahead_of_time, "can_build", lambda: True)
    started = []
    monkeypatch.setattr(subprocess, "Popen", lambda command, **options: started.append(command))
    assert addon.start_kernel_library()
    assert not addon.start_kernel_library()  # under way: not twice
    ((python, flag, code),) = started
    assert python == sys.executable and flag == "-c" and "main(['--ahead-of-time'])" in code
    assert repr([entry for entry in sys.path if entry]) in code  # the wheels' folder Blender put on its path
