"""Image files: formats, bit depths, channels, and every way a file can be bad."""

import os

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia import engine
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.io.images import Picture


@pytest.fixture(scope="module")
def chelsea():
    return data.chelsea()[::4, ::4].copy()  # uint8 RGB


@pytest.mark.parametrize("suffix", [".png", ".tif"])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_lossless_formats_round_trip_at_their_bit_depth(tmp_path, chelsea, suffix, dtype):
    pixels = chelsea.astype(dtype) * (257 if dtype == np.uint16 else 1)
    path = tmp_path / f"in{suffix}"
    cv2.imwrite(str(path), pixels[..., ::-1])
    picture = engine.read(path)
    assert picture.bits == (16 if dtype == np.uint16 else 8) and not picture.grey and picture.alpha is None
    assert picture.rgb.dtype == np.float32 and 0 <= picture.rgb.min() and picture.rgb.max() <= 1
    out = tmp_path / f"out{suffix}"
    engine.write(out, picture)
    back = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)[..., ::-1]
    assert back.dtype == dtype
    np.testing.assert_array_equal(back, pixels)


def test_grey_and_rgba_keep_their_channels_and_alpha_untouched(tmp_path, chelsea):
    grey = cv2.cvtColor(chelsea, cv2.COLOR_RGB2GRAY)
    cv2.imwrite(str(tmp_path / "grey.png"), grey)
    picture = engine.read(tmp_path / "grey.png")
    assert picture.grey and picture.rgb.shape == grey.shape + (3,)
    engine.write(tmp_path / "grey_out.png", picture)
    np.testing.assert_array_equal(cv2.imread(str(tmp_path / "grey_out.png"), cv2.IMREAD_UNCHANGED), grey)

    alpha = np.random.default_rng(0).integers(0, 65536, grey.shape, dtype=np.uint16)
    rgba = np.dstack([chelsea.astype(np.uint16) * 257, alpha])
    cv2.imwrite(str(tmp_path / "rgba.png"), rgba[..., [2, 1, 0, 3]])
    picture = engine.read(tmp_path / "rgba.png")
    np.testing.assert_array_equal(picture.alpha, alpha)
    picture.rgb = 1.0 - picture.rgb  # a "filter"
    engine.write(tmp_path / "rgba_out.png", picture)
    np.testing.assert_array_equal(cv2.imread(str(tmp_path / "rgba_out.png"), cv2.IMREAD_UNCHANGED)[..., 3], alpha)


@pytest.mark.parametrize("grey", [False, True])
def test_images_are_read_and_encoded_a_strip_at_a_time_as_they_would_be_whole(tmp_path, monkeypatch, chelsea, grey):
    from mixmedia.engine.io import images as imageio

    pixels = np.dstack([chelsea, (np.arange(chelsea.size // 3).reshape(chelsea.shape[:2]) % 256).astype(np.uint8)])
    path = tmp_path / "in.png"
    cv2.imwrite(str(path), (cv2.cvtColor(chelsea, cv2.COLOR_RGB2GRAY) if grey else pixels[..., [2, 1, 0, 3]]))
    whole = engine.read(path)
    assert imageio.strips(*whole.rgb.shape[:2]) == [slice(0, whole.rgb.shape[0])]  # one strip: the formula at once
    monkeypatch.setattr(imageio, "STRIP_PIXELS", 7 * whole.rgb.shape[1] + 5)  # strips of 7 rows, the last one short
    assert len(imageio.strips(*whole.rgb.shape[:2])) > 10
    striped = engine.read(path)
    assert np.array_equal(striped.rgb, whole.rgb) and striped.grey == whole.grey == grey
    expected = np.repeat(cv2.cvtColor(chelsea, cv2.COLOR_RGB2GRAY)[..., None], 3, axis=2) if grey else chelsea
    assert np.array_equal(np.rint(striped.rgb * 255), expected)
    picture = Picture(striped.rgb * 1.1 - 0.05, None, grey, 16)  # out of range, clipped strip by strip
    monkeypatch.setattr(imageio, "STRIP_PIXELS", 1 << 30)
    at_once = imageio.encode(picture, ".png")
    monkeypatch.setattr(imageio, "STRIP_PIXELS", 7 * whole.rgb.shape[1] + 5)
    assert imageio.encode(picture, ".png") == at_once


def test_jpeg_reads_and_writes(tmp_path, chelsea):
    cv2.imwrite(str(tmp_path / "in.jpg"), chelsea[..., ::-1])
    picture = engine.read(tmp_path / "in.jpg")
    assert np.abs(picture.rgb * 255 - chelsea).mean() < 3
    engine.write(tmp_path / "out.jpg", picture, bits=16)  # JPEG is 8-bit whatever is asked
    assert cv2.imread(str(tmp_path / "out.jpg")).dtype == np.uint8


def bad_files(folder, chelsea):
    ok, jpeg = cv2.imencode(".jpg", chelsea)
    ok, png = cv2.imencode(".png", chelsea)
    files = {
        "missing.png": None,
        "empty.png": b"",
        "truncated.jpg": jpeg.tobytes()[: len(jpeg) // 2],
        "truncated.png": png.tobytes()[: len(png) // 2],
        "text.png": b"this is not an image\n",
        "one.png": cv2.imencode(".png", chelsea[:1, :1])[1].tobytes(),
        "two.png": cv2.imencode(".png", chelsea[:2, :2])[1].tobytes(),
    }
    for name, content in files.items():
        if content is not None:
            (folder / name).write_bytes(content)
    return list(files)


EXPECTED = {"missing.png": "no such file", "empty.png": "empty", "truncated.jpg": "truncated", "truncated.png": "truncated",
            "text.png": "not a readable image", "one.png": "1×1 pixels", "two.png": "2×2 pixels"}


@pytest.mark.parametrize("name", list(EXPECTED))
def test_bad_files_give_an_error_naming_the_file(tmp_path, chelsea, name):
    bad_files(tmp_path, chelsea)
    with pytest.raises(MixmediaError) as error:
        engine.read(tmp_path / name)
    message = str(error.value)
    assert name in message and EXPECTED[name] in message and "\n" not in message


def test_write_is_atomic_and_leaves_nothing_on_failure(tmp_path, chelsea):
    target = tmp_path / "out.png"
    target.write_bytes(b"previous")
    with pytest.raises(MixmediaError, match="unknown output format"):
        engine.write(tmp_path / "out.bmpx", Picture(np.zeros((8, 8, 3), np.float32)))
    engine.write(target, Picture((chelsea / 255).astype(np.float32)))
    assert cv2.imread(str(target)).shape == chelsea.shape
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # an ordinary file, not the temporary file's 0600


def test_a_failed_write_names_the_file_and_leaves_nothing(tmp_path, monkeypatch):
    import errno

    from mixmedia.engine.io import files

    target = tmp_path / "out.png"
    target.write_bytes(b"old")

    def disk_full(*args):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "replace", disk_full)
    with pytest.raises(MixmediaError, match="out.png: cannot write the file .No space left on device."):
        files.write_bytes_atomically(target, b"new")
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]


def test_photos_read_on_two_threads_at_once_leave_the_process_streams_as_they_were(tmp_path, chelsea):
    """The decoders' messages are collected by taking the process's streams for the decode: two threads at once (an
    embedded cluster's workers) must not leave one capture in place of the real streams."""
    import sys
    import threading

    path = tmp_path / "photo.jpg"
    cv2.imwrite(str(path), chelsea[..., ::-1])
    streams = (sys.stdout, sys.stderr)
    start = threading.Barrier(2)

    def read_many():
        start.wait()
        for _ in range(40):
            engine.read(path)

    readers = [threading.Thread(target=read_many) for _ in range(2)]
    for reader in readers:
        reader.start()
    for reader in readers:
        reader.join()
    assert (sys.stdout, sys.stderr) == streams
