"""The library of kernels compiled ahead of time: built in the background after a render, then serving renders that
import no numba, with the same pixels; where it cannot be built (no C compiler), numba's kernels serve and no build is
started, and a build that failed is not retried."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mixmedia.engine.runtime import ahead_of_time

SCRIPT_REPORT = ("import sys, runpy; sys.argv = ['mixmedia'] + sys.argv[1:]; from mixmedia.nodes.apps import cli; "
                 "status = cli.main(); from mixmedia.engine.runtime import compiled; "
                 "print('NUMBA', 'numba' in sys.modules); print('SERVED', compiled.ahead_of_time_report()); "
                 "sys.exit(status)")


def values_numba_types():
    """Kernel arguments of every kind the kernels take, and a few they do not."""
    grid = np.zeros((6, 8, 3), np.float32)
    readonly = np.zeros((4, 4), np.uint8)
    readonly.flags.writeable = False
    return [grid, grid[:, :, 0], grid[::2], np.asfortranarray(grid), np.zeros(5, np.int64), np.zeros((2, 2), bool),
            readonly, np.zeros(3, np.float64), np.zeros((1, 5), np.float32), np.zeros((0, 3), np.float32), 3, 2.5,
            True, np.float32(1.5), np.int64(4), np.bool_(False), (1, 2, 3, 4, 5, 6)]


@pytest.mark.parametrize("value", values_numba_types(), ids=lambda value: type(value).__name__)
def test_a_calls_signature_is_named_as_numba_names_it(value):
    numba = pytest.importorskip("numba")
    assert ahead_of_time.type_name(value) == str(numba.typeof(value))


def test_values_the_library_cannot_name_go_to_numba():
    assert ahead_of_time.signature_key((np.zeros(3, np.float32), "text")) is None
    assert ahead_of_time.signature_key(((1, 2.0),)) is None


def render(photo: Path, output: Path, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", SCRIPT_REPORT, "render", str(photo), "-o", str(output)],
                          capture_output=True, text=True, env=env, timeout=600, check=True)


def wait_for_build(folder: Path, seconds: float = 900) -> str:
    """'built' or 'failed', once the background build has finished."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if list(folder.glob("kernels-*.failed")):
            return "failed"
        if list(folder.glob("kernels-*.json")):
            return "built"
        time.sleep(2)
    raise AssertionError(f"no library after {seconds} s; log: {[p.read_text() for p in folder.glob('*.log')]}")


def test_a_render_builds_the_library_in_the_background_and_the_next_renders_without_numba(tmp_path):
    import cv2
    from skimage import data

    photo = tmp_path / "astronaut.png"
    cv2.imwrite(str(photo), cv2.resize(data.astronaut(), (320, 240))[..., ::-1])
    folder = tmp_path / "kernels"
    env = {**os.environ, ahead_of_time.SWITCH_VARIABLE: "auto", ahead_of_time.FOLDER_VARIABLE: str(folder)}
    first = render(photo, tmp_path / "first.png", env)
    assert "NUMBA True" in first.stdout
    if not ahead_of_time.can_build():  # no C compiler or setuptools (the Debian cell): numba serves, nothing is started
        assert "compiling the kernels" not in first.stderr and not folder.exists()
        return
    assert "compiling the kernels ahead of time in the background" in first.stderr
    assert wait_for_build(folder) == "built", [p.read_text() for p in folder.glob("*.log")]
    manifest = next(folder.glob("kernels-*.json"))
    os.utime(manifest, (0, 0))  # as if unused for decades: loading it marks it in use again
    second = render(photo, tmp_path / "second.png", env)
    assert "NUMBA False" in second.stdout, second.stdout
    assert time.time() - manifest.stat().st_mtime < 600
    served = second.stdout.split("SERVED ", 1)[1]
    assert "poisson.kernels" in served and "brush" in served and served.rstrip().endswith("[])"), served
    assert "compiling the kernels" not in second.stderr
    assert (tmp_path / "first.png").read_bytes() == (tmp_path / "second.png").read_bytes()


def test_a_library_for_other_sources_is_not_loaded(tmp_path, monkeypatch):
    monkeypatch.setenv(ahead_of_time.FOLDER_VARIABLE, str(tmp_path))
    extension, manifest = ahead_of_time.library_paths("0" * 20)
    extension.write_bytes(b"not a library")
    manifest.write_text("[]")
    assert ahead_of_time._load() is None  # this install's digest names other files
    extension, manifest = ahead_of_time.library_paths(ahead_of_time.sources_digest())
    extension.write_bytes(b"\x7fELF damaged")
    manifest.write_text("[]")
    assert ahead_of_time._load() is None  # a damaged library is passed over, not an error


#: What the command line starts to build the library.
BUILD = [sys.executable, "-m", "mixmedia.nodes.apps.precompile", "--ahead-of-time"]


def test_a_build_is_started_once_and_again_only_a_while_after_it_failed(tmp_path, monkeypatch):
    monkeypatch.setenv(ahead_of_time.SWITCH_VARIABLE, "auto")
    monkeypatch.setenv(ahead_of_time.FOLDER_VARIABLE, str(tmp_path))
    monkeypatch.setattr(ahead_of_time, "_loaded", [None])
    monkeypatch.setattr(ahead_of_time, "can_build", lambda: True)
    started = []
    monkeypatch.setattr(subprocess, "Popen", lambda command, **options: started.append(command))
    assert ahead_of_time.build_in_background(BUILD)
    assert not ahead_of_time.build_in_background(BUILD)  # one is under way
    digest = ahead_of_time.sources_digest()
    os.utime(tmp_path / f"kernels-{digest}.started", (0, 0))  # …that died long ago
    assert ahead_of_time.build_in_background(BUILD)
    assert started == [BUILD] * 2
    (tmp_path / f"kernels-{digest}.failed").write_text("no compiler")
    os.utime(tmp_path / f"kernels-{digest}.started", (0, 0))
    assert not ahead_of_time.build_in_background(BUILD)  # failed lately: not again yet
    week_ago = time.time() - ahead_of_time.RETRY_FAILED_AFTER - 60
    os.utime(tmp_path / f"kernels-{digest}.failed", (week_ago, week_ago))
    os.utime(tmp_path / f"kernels-{digest}.started", (0, 0))
    assert ahead_of_time.build_in_background(BUILD)  # long ago: the machine may have what was missing now
    assert not (tmp_path / f"kernels-{digest}.failed").exists() and len(started) == 3
    monkeypatch.setenv(ahead_of_time.SWITCH_VARIABLE, "off")
    assert not ahead_of_time.build_in_background(BUILD)
    assert len(started) == 3


def test_a_build_deletes_other_libraries_no_process_has_loaded_for_a_month(tmp_path, monkeypatch):
    monkeypatch.setenv(ahead_of_time.FOLDER_VARIABLE, str(tmp_path))
    month_ago = time.time() - ahead_of_time.UNUSED_FOR - 60
    files = {}
    for digest, age in (("a" * 20, month_ago), ("b" * 20, time.time() - 3600), ("c" * 20, month_ago)):
        extension, manifest = ahead_of_time.library_paths(digest)
        files[digest] = [extension, manifest, extension.with_name(f"kernels-{digest}.log")]
        for path in files[digest]:
            path.write_text("x")
        os.utime(manifest, (age, age))
    deleted = ahead_of_time.prune(keep="c" * 20)  # the library just built, however old its manifest
    assert sorted(deleted) == sorted(files["a" * 20])
    assert all(path.exists() for path in files["b" * 20] + files["c" * 20])
