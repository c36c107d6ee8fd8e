"""The install builds the library of kernels compiled ahead of time, so that the first render after ``pip install``
imports no numba and compiles nothing (``mixmedia.engine.runtime.ahead_of_time``).

Everything else is declared in pyproject.toml. After setuptools' own ``build_py``, the precompile command
(``python -m mixmedia.nodes.apps.precompile --into FOLDER``) runs every bundled preset once on a copy of the sources and
compiles every kernel signature it called into one extension module: into the wheel (``pip install .``) or beside the
sources (``pip install -e .``, as ``build_ext --inplace`` would). Where it cannot be built (no C compiler) the install
goes on without it and says so in one line: numba then compiles the kernels on the first render, and that render
starts the same build in the background, as it did before.

``MIXMEDIA_AHEAD_OF_TIME=off`` skips the build (the install is then as quick as a pure-Python one).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.dist import Distribution

HERE = Path(__file__).resolve().parent
#: Where the library goes inside the package (``mixmedia.engine.runtime.ahead_of_time.SHIPPED_FOLDER``).
LIBRARY_FOLDER = Path("mixmedia", "engine", "runtime", "kernels")
#: The layers the precompile command imports, by their folder here (pyproject.toml's package-dir).
LAYERS = {"engine": "engine", "nodes": "nodes"}


def wanted() -> bool:
    return os.environ.get("MIXMEDIA_AHEAD_OF_TIME", "").strip().lower() not in ("off", "0", "false", "no")


def build_library(into: Path) -> str | None:
    """Build the library into ``into`` from a copy of the sources; None once built, else why not (one line)."""
    with tempfile.TemporaryDirectory(prefix="mixmedia-kernels-") as work:
        site = Path(work) / "site"
        for layer, folder in LAYERS.items():
            shutil.copytree(HERE / folder, site / "mixmedia" / layer, ignore=shutil.ignore_patterns("__pycache__", "kernels"))
        code = (f"import sys; sys.path.insert(0, {str(site)!r}); import mixmedia.engine as engine; "
                f"assert engine.__file__.startswith({str(site)!r}), engine.__file__; "
                f"from mixmedia.nodes.apps.precompile import main; sys.exit(main(['--into', {str(into)!r}]))")
        done = subprocess.run([sys.executable, "-c", code], env={**os.environ, "NUMBA_CACHE_DIR": str(Path(work) / "numba")},
                              cwd=work, capture_output=True, text=True)
    if done.returncode == 0:
        return None
    lines = (done.stderr or done.stdout).strip().splitlines()
    return lines[-1] if lines else f"exit status {done.returncode}"


class BuildWithKernels(build_py):
    """setuptools' build_py, then the library of kernels (never failing the install)."""

    def run(self) -> None:
        super().run()
        if not wanted():
            return
        into = HERE / "engine" / "runtime" / "kernels" if self.editable_mode else Path(self.build_lib).resolve() / LIBRARY_FOLDER
        print("mixmedia: compiling the kernels ahead of time (minutes; MIXMEDIA_AHEAD_OF_TIME=off skips it)", flush=True)
        why_not = build_library(into)
        if why_not:
            print(f"mixmedia: the kernels were not compiled ahead of time ({why_not}); numba compiles them on the first "
                  "render instead", flush=True)


class PlatformDistribution(Distribution):
    """A wheel that holds the library is for one platform and one Python."""

    def has_ext_modules(self) -> bool:
        return wanted()


if __name__ == "__main__":  # as setuptools runs it (the tests import it)
    setup(cmdclass={"build_py": BuildWithKernels}, distclass=PlatformDistribution)
