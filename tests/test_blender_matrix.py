"""The support matrix: the add-on's tests in every supported Blender, each in its own environment (tests/blender_matrix.py).

The cells started in the background when collection ended (tests/conftest.py); these tests, run last, wait for them.

The environments take about 3 GB and a few minutes to build the first time (then they are cached), and the Debian 13
cell needs root, so a local run builds them only when asked (``MIXMEDIA_MATRIX=1``); CI (``CI=true``) always does, and
there a cell that cannot be built is a failure, not a skip.
"""

from __future__ import annotations

import os
import sys

import pytest

matrix = sys.modules["blender_matrix"]  # tests/blender_matrix.py, loaded by tests/conftest.py

IN_CI = os.environ.get("CI", "").lower() == "true"


@pytest.mark.parametrize("cell", sorted(matrix.CELLS))
def test_the_addon_tests_pass_in(cell, cell_runs):
    if cell_runs is None:
        pytest.skip("the Blender matrix builds ~3 GB of environments: set MIXMEDIA_MATRIX=1 to run it (CI always does)")
    print(f"matrix artefacts (logs, JUnit reports, screenshots): {matrix.artefacts_folder() / cell}")
    try:
        result = cell_runs.outcome(cell)
    except matrix.Unavailable as reason:
        if IN_CI:
            pytest.fail(f"{cell} cannot be built here: {reason}")
        pytest.skip(f"{cell} cannot be built here: {reason}")
    summary = f"{cell}: {result.passed} passed, {result.failed} failed, {result.skipped} skipped, pytest exit {result.returncode}"
    print(summary)
    assert result.ok, summary + "\n" + result.log[-6000:]
    assert result.skipped == 0, summary + " (a Blender cell promises every add-on test runs)\n" + result.log[-3000:]
