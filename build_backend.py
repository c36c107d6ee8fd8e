"""setuptools' build backend, asking for the engine's dependencies while it builds a wheel (regular or editable): the
install compiles the kernels ahead of time by running the presets once (setup.py), which needs them. With
``MIXMEDIA_AHEAD_OF_TIME=off`` it asks for setuptools alone, as a pure-Python package would.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

from setuptools import build_meta
from setuptools.build_meta import *  # noqa: F403 — every hook not redefined below is setuptools' own

#: Dependencies the precompile run does not import (video and EXR files).
NOT_IMPORTED = ("av", "openexr")


def kernel_build_requirements() -> list[str]:
    """[project]'s dependencies that the precompile run imports, as pyproject.toml declares them, numpy pinned to the
    target environment's where it has one (the library is for one major version of numpy); none when it is off."""
    if os.environ.get("MIXMEDIA_AHEAD_OF_TIME", "").strip().lower() in ("off", "0", "false", "no"):
        return []
    project = tomllib.loads((Path(__file__).resolve().parent / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    wanted = [requirement for requirement in project["dependencies"] if not requirement.lower().startswith(NOT_IMPORTED)]
    numpy = target_numpy()
    return [f"numpy=={numpy}" if numpy and requirement.startswith("numpy") else requirement for requirement in wanted]


def target_numpy() -> str | None:
    """The numpy version installed where this build's wheel goes (the interpreter pip runs, seen without the build's
    own isolated environment), or None: a new environment, where pip will pick the same newest numpy for both."""
    import subprocess
    import sys

    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH", "PYTHONNOUSERSITE", "PYTHONHOME")}
    try:
        done = subprocess.run([sys.executable, "-c", "import importlib.metadata as m; print(m.version('numpy'))"], env=env,
                              capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return None
    version = done.stdout.strip()
    return version if done.returncode == 0 and version.replace(".", "").isdigit() else None


def get_requires_for_build_wheel(config_settings=None) -> list[str]:
    return build_meta.get_requires_for_build_wheel(config_settings) + kernel_build_requirements()


def get_requires_for_build_editable(config_settings=None) -> list[str]:
    return build_meta.get_requires_for_build_editable(config_settings) + kernel_build_requirements()
