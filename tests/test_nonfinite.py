"""Float pictures with NaN or infinite pixels (as float renders leave where nothing was drawn) are refused at every door
into the engine with a message that counts them, never crash the process, and do not stop a batch."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from skimage import data

from mixmedia.engine import filters
from mixmedia.engine.errors import MixmediaError

tifffile = pytest.importorskip("tifffile")


def float_photo(path, holes: bool):
    rgb = data.coffee()[::5, ::5].astype(np.float32) / 255
    if holes:
        rgb[10:20, 30:50] = np.nan
        rgb[0, 0] = np.inf  # counted before the values are clipped to [0, 1]
    tifffile.imwrite(path, rgb)
    return path


@pytest.mark.parametrize("command", [["render"], ["filter", "oil"], ["filter", "impressionist"]])
def test_a_float_photo_with_holes_is_refused_in_one_line(tmp_path, command):
    photo = float_photo(tmp_path / "render.tif", holes=True)
    done = subprocess.run([sys.executable, "-m", "mixmedia.nodes.apps.cli", *command, str(photo), "-o", str(tmp_path / "out.png")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    assert f"{photo}: 201 of its 9600 pixels are not numbers" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "out.png").exists()


def test_a_batch_goes_on_past_a_photo_with_holes(tmp_path):
    first, second = float_photo(tmp_path / "a.tif", holes=True), float_photo(tmp_path / "b.tif", holes=False)
    (tmp_path / "out").mkdir()
    done = subprocess.run([sys.executable, "-m", "mixmedia.nodes.apps.cli", "render", str(first), str(second), "-o",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert done.returncode != 0 and "a.tif: 201 of its 9600 pixels are not numbers" in done.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["b.png"]


def test_the_executor_refuses_an_array_with_holes():
    from mixmedia import nodes

    rgb = data.coffee()[::5, ::5].astype(np.float32) / 255
    rgb[5, 5, 1] = np.nan
    with pytest.raises(MixmediaError, match="the photo: 1 of its 9600 pixels are not numbers"):
        nodes.Executor().run(nodes.load_preset("default"), rgb)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(sorted(filters.FILTERS)), value=st.sampled_from([np.nan, np.inf, -np.inf]),
       row=st.integers(0, 23), column=st.integers(0, 31))
def test_no_filter_can_be_given_a_value_that_is_not_a_number(name, value, row, column):
    rgb = np.full((24, 32, 3), 0.5, np.float32)
    rgb[row, column, 0] = value
    with pytest.raises(MixmediaError, match="not numbers"):
        filters.apply(name, rgb)
