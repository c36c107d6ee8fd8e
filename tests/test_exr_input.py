"""OpenEXR files as photos: a render's scene-linear pixels read as Blender's Standard view shows them, and every bad
OpenEXR file (truncated, corrupt, a header that claims too much, holes of NaN, no picture among its channels) refused in
one line that names the file, with nothing printed by the library and nothing written."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from skimage import data

from mixmedia.engine.color import srgb_to_linear
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.io import exr, images
from mixmedia.nodes.apps import cli

OpenEXR = pytest.importorskip("OpenEXR")

PHOTO = data.astronaut()[::4, ::4].astype(np.float32) / 255  # 128×128, the sRGB values a file should come back as
LINEAR = srgb_to_linear(PHOTO)


def write(path, channels, compression=None):
    header = {"compression": compression if compression is not None else OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, channels).write(str(path))
    return path


def planes(prefix: str, rgb: np.ndarray, dtype=np.float32, alpha: bool = False) -> dict[str, np.ndarray]:
    found = {f"{prefix}{c}": rgb[..., k].astype(dtype) for k, c in enumerate("RGB")}
    if alpha:
        found[f"{prefix}A"] = np.ones(rgb.shape[:2], dtype)
    return found


@pytest.mark.parametrize("kind, tolerance", [("rgb", 1e-5), ("half-rgba", 2e-3), ("blender-multilayer", 1e-5)])
def test_a_render_reads_as_its_srgb_picture(tmp_path, kind, tolerance):
    channels = {"rgb": {"RGB": LINEAR}, "half-rgba": planes("", LINEAR, np.float16, alpha=True),
                "blender-multilayer": {**planes("ViewLayer.Combined.", LINEAR), "ViewLayer.Depth.V": np.ones(LINEAR.shape[:2], np.float32),
                                       **planes("ViewLayer.Normal.", LINEAR[::-1])}}[kind]
    picture = images.read(write(tmp_path / f"{kind}.exr", channels))
    assert picture.rgb.shape == PHOTO.shape and picture.bits == 32
    assert np.abs(picture.rgb - PHOTO).max() < tolerance
    assert (picture.alpha is not None) == (kind == "half-rgba")


def test_mixmedias_own_multilayer_output_reads_back_as_its_result(tmp_path):
    source = images.write(tmp_path / "photo.png", images.from_array((PHOTO * 255).round().astype(np.uint8)))
    assert cli.main(["render", str(source), "-o", str(tmp_path / "out.exr")]) == 0
    assert cli.main(["render", str(source), "-o", str(tmp_path / "out.png"), "--bits", "16"]) == 0
    again = images.read(tmp_path / "out.exr").rgb
    assert np.abs(again - images.read(tmp_path / "out.png").rgb).max() < 2 / 255


def test_values_beyond_the_display_clip_as_the_standard_view_clips_them(tmp_path):
    ramp = np.repeat(np.linspace(-1, 4, 64, dtype=np.float32)[None, :, None], 16, axis=0).repeat(3, axis=2)
    picture = images.read(write(tmp_path / "ramp.exr", {"RGB": ramp}))
    assert picture.rgb.min() == 0 and picture.rgb.max() == pytest.approx(1, abs=1e-6)
    assert np.all(picture.rgb[:, ramp[0, :, 0] <= 0] == 0)
    assert np.abs(picture.rgb[:, ramp[0, :, 0] >= 1] - 1).max() < 1e-6


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_holes_in_a_render_are_refused_by_the_cli_in_one_line(tmp_path, capsys, value):
    holed = LINEAR.copy()
    holed[5:10, 5:15] = value
    photo = write(tmp_path / "render.exr", {"RGB": holed})
    assert cli.main(["render", str(photo), "-o", str(tmp_path / "out.png")]) == 2
    said = capsys.readouterr().err.strip().splitlines()
    assert said == [f"mixmedia: error: {photo}: 50 of its 16384 pixels are not numbers (NaN or infinite, as a float render "
                    "leaves where nothing was drawn); fill them in (e.g. with black) and render again"]
    assert not (tmp_path / "out.png").exists()


def test_a_header_that_claims_too_many_pixels_is_refused_before_decoding(tmp_path, monkeypatch):
    claimed = bytearray(write(tmp_path / "small.exr", {"RGB": LINEAR}).read_bytes())
    at = claimed.index(b"dataWindow\0box2i\0") + len(b"dataWindow\0box2i\0") + 4
    claimed[at:at + 16] = struct.pack("<4i", 0, 0, 199_999, 199_999)
    (tmp_path / "bomb.exr").write_bytes(claimed)
    monkeypatch.setattr(exr, "read_photo", lambda path: pytest.fail("decoded a file its header should have refused"))
    with pytest.raises(MixmediaError, match=r"bomb.exr: 200000×200000 pixels would need about \d+\.\d GB of memory"):
        images.read(tmp_path / "bomb.exr")


def test_a_file_with_no_picture_among_its_channels_names_them(tmp_path):
    path = write(tmp_path / "depth.exr", {"Z": LINEAR[..., 0], "ViewLayer.Depth.V": LINEAR[..., 1]})
    with pytest.raises(MixmediaError, match=r"depth.exr: no picture to paint among its channels \(ViewLayer.Depth.V, Z\)"):
        images.read(path)


@pytest.fixture(scope="module")
def good_files(tmp_path_factory) -> dict[str, bytes]:
    folder = tmp_path_factory.mktemp("exr")
    return {name: write(folder / f"{name}.exr", planes("", LINEAR, np.float16, alpha=True), compression).read_bytes()
            for name, compression in (("zip", OpenEXR.ZIP_COMPRESSION), ("none", OpenEXR.NO_COMPRESSION))}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(["zip", "none"]), cut=st.one_of(st.none(), st.floats(0, 1)),
       flips=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), max_size=6))
def test_a_damaged_exr_reads_whole_or_is_refused_in_one_line_and_silently(good_files, tmp_path, capfd, which, cut, flips):
    damaged = bytearray(good_files[which])
    for where, value in flips:
        damaged[int(where * (len(damaged) - 1))] = value
    if cut is not None:
        damaged = damaged[:int(cut * len(damaged))]
    path = tmp_path / "damaged.exr"
    path.write_bytes(damaged)
    try:
        picture = images.read(path)
    except MixmediaError as error:
        assert str(error).startswith(f"{path}: ") and "\n" not in str(error)
    else:
        assert picture.rgb.dtype == np.float32 and picture.rgb.ndim == 3 and np.isfinite(picture.rgb).all()
    printed = capfd.readouterr()
    assert printed.out == "" and printed.err == "", "the OpenEXR library's chatter reached the terminal"
    assert path.read_bytes() == damaged  # the input is never touched


def test_a_batch_goes_on_past_a_corrupt_render(tmp_path, capsys):
    good = write(tmp_path / "a.exr", {"RGB": LINEAR})
    (tmp_path / "b.exr").write_bytes(good.read_bytes()[:900])
    write(tmp_path / "c.exr", {"RGB": LINEAR[::-1]})
    out = tmp_path / "out"
    out.mkdir()
    assert cli.main(["render", str(good), str(tmp_path / "b.exr"), str(tmp_path / "c.exr"), "-o", str(out)]) != 0
    assert sorted(p.name for p in out.iterdir()) == ["a.png", "c.png"]
    said = capsys.readouterr().err
    assert f"{tmp_path / 'b.exr'}: " in said and "Traceback" not in said


def test_a_folder_of_rendered_frames_paints_as_a_sequence(tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    for k in range(3):
        write(frames / f"frame_{k + 1:04d}.exr", {"RGB": np.roll(LINEAR, 4 * k, axis=1)})
    assert cli.main(["render", str(frames), "-o", str(tmp_path / "painted"), "--sequence"]) == 0
    painted = sorted((tmp_path / "painted").glob("*.png"))
    assert [p.name for p in painted] == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    assert images.read(painted[0]).rgb.shape == PHOTO.shape
