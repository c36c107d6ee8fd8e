"""The support matrix: the add-on's tests in every supported Blender, each in its own environment (tests/blender_matrix.py).

The environments take about 3 GB and a few minutes to build the first time (then they are cached), and the Debian 13
cell needs root, so a local run builds them only when asked (``MIXMEDIA_MATRIX=1``); CI (``CI=true``) always does, and
there a cell that cannot be built is a failure, not a skip.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location("blender_matrix", Path(__file__).with_name("blender_matrix.py"))
matrix = sys.modules["blender_matrix"] = importlib.util.module_from_spec(_spec)  # dataclasses look their module up
_spec.loader.exec_module(matrix)

IN_CI = os.environ.get("CI", "").lower() == "true"


@pytest.fixture(scope="module")
def artefacts():
    folder = Path(os.environ.get("MIXMEDIA_ARTEFACTS") or matrix.cache() / "artefacts")
    print(f"matrix artefacts (logs, JUnit reports, screenshots): {folder}")
    return folder


@pytest.mark.parametrize("cell", sorted(matrix.CELLS))
def test_the_addon_tests_pass_in(cell, artefacts):
    if not (IN_CI or os.environ.get("MIXMEDIA_MATRIX") == "1"):
        pytest.skip("the Blender matrix builds ~3 GB of environments: set MIXMEDIA_MATRIX=1 to run it (CI always does)")
    try:
        result = matrix.run_cell(cell, artefacts / cell)
    except matrix.Unavailable as reason:
        if IN_CI:
            pytest.fail(f"{cell} cannot be built here: {reason}")
        pytest.skip(f"{cell} cannot be built here: {reason}")
    summary = f"{cell}: {result.passed} passed, {result.failed} failed, {result.skipped} skipped, pytest exit {result.returncode}"
    print(summary)
    assert result.ok, summary + "\n" + result.log[-6000:]
    assert result.skipped == 0, summary + " (a Blender cell promises every add-on test runs)\n" + result.log[-3000:]
