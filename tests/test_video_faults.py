"""Bad input and faults on videos, sequences and frame folders: each ends in one line naming the file or frame, a
non-zero exit, the earlier output byte for byte as it was, and no part file left.

Faults are real: a full disk and a read-only folder are small tmpfs mounts in a private mount namespace (root and
``unshare`` needed), a killed run is killed, damaged videos are damaged at offsets hypothesis picks.
"""

import shutil
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from mixmedia.engine.runtime import machine
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.io.video import VideoReader

sys.path.insert(0, str(Path(__file__).parent))  # the tests' own video helpers (pytest imports with importlib)
from video_clips import clip, parts, write_clip  # noqa: E402

CHEAP = ("--filters", "none,oil", "--no-coherence")


def mixmedia(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mixmedia.nodes.apps.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def refused(done: subprocess.CompletedProcess, *names) -> str:
    """The one line a refused run printed, checked: exit 2, no traceback, every one of ``names`` in it."""
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0].startswith("mixmedia: error: ") and all(str(name) in lines[0] for name in names), lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    folder = tmp_path_factory.mktemp("videos")
    write_clip(folder / "clip.mp4", clip(), rate=24, sound_seconds=0.3)
    write_clip(folder / "clip.avi", clip(), rate=24, codec="mjpeg")
    write_clip(folder / "long.avi", clip(40, (320, 240)), rate=24, codec="mjpeg")
    return folder


def damaged(source: Path, target: Path, offset: float, length: int, seed: int) -> Path:
    payload = bytearray(source.read_bytes())
    at = int(len(payload) * offset)
    payload[at:at + length] = np.random.default_rng(seed).integers(0, 256, length, dtype=np.uint8).tobytes()
    target.write_bytes(payload)
    return target


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(["clip.mp4", "clip.avi"]), offset=st.floats(0.05, 0.95), length=st.integers(1, 400),
       seed=st.integers(0, 2**16))
def test_a_damaged_video_gives_every_frame_it_holds_or_names_the_frame_it_cannot(videos, tmp_path, name, offset,
                                                                                 length, seed):
    path = damaged(videos / name, tmp_path / f"damaged{Path(name).suffix}", offset, length, seed)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a header that miscounts the frames is said, not a failure
            reader = VideoReader(path)
            frames = list(reader)
    except MixmediaError as error:
        assert str(path) in str(error) and ("frame" in str(error) or "cannot read" in str(error)), error
        return
    assert len(frames) == reader.count and all(f.shape == frames[0].shape for f in frames)  # never fewer, silently


def with_damaged_frame(source: Path, target: Path, number: int) -> Path:
    """``source`` (Motion JPEG) with the picture data of frame ``number`` overwritten in its middle."""
    payload = bytearray(source.read_bytes())
    starts = [i for i in range(len(payload) - 3) if payload[i:i + 3] == b"\xff\xd8\xff"]  # each frame's JPEG
    start, end = starts[number - 1], starts[number]
    middle = (start + end) // 2
    payload[middle:middle + 64] = bytes(range(64))
    target.write_bytes(payload)
    return target


def test_a_damaged_frame_in_the_middle_is_named_and_the_earlier_video_stays(videos, tmp_path):
    path = with_damaged_frame(videos / "long.avi", tmp_path / "damaged.avi", 20)
    earlier = tmp_path / "out.mp4"
    shutil.copy(videos / "clip.mp4", earlier)
    refused(mixmedia("render", path, "-o", earlier, *CHEAP), path, "frame 20 ")
    assert earlier.read_bytes() == (videos / "clip.mp4").read_bytes() and parts(tmp_path) == []


@pytest.mark.parametrize("name", ["x.exr", "x.png", "x.tif", "x.jpg"])
def test_a_video_into_one_picture_is_refused_and_makes_nothing(videos, tmp_path, name):
    refused(mixmedia("render", videos / "clip.mp4", "-o", tmp_path / name), tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_outputs_that_cannot_be_are_refused_in_one_line(videos, tmp_path):
    (tmp_path / "folder.mp4").mkdir()
    long = tmp_path / ("n" * 300 + ".mp4")
    cases = [(tmp_path / "folder.mp4", "is a folder"), (long, "too long"), (tmp_path / ("n" * 300), "too long"),
             (tmp_path / "missing" / "out.mkv", "does not exist"), (videos / "clip.mp4", "overwrite")]
    for output, reason in cases:
        assert reason in refused(mixmedia("render", videos / "clip.mp4", "-o", output, *CHEAP), output.name[:40])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.mp4"] and parts(videos) == []


@pytest.mark.parametrize("names", [("m1.jpg", "m1.png"), ("M1.png", "m1.png")])
def test_two_frames_that_would_write_one_output_are_refused_naming_both(tmp_path, names):
    from mixmedia.engine.io import images as imageio
    from mixmedia.engine.io.images import Picture

    folder = tmp_path / "frames"
    folder.mkdir()
    for name, rgb in zip(("m0.png", *names), clip(3)):
        imageio.write(folder / name, Picture(rgb))
    refused(mixmedia("render", folder, "-o", tmp_path / "out", "--sequence", *CHEAP), *names)
    assert not (tmp_path / "out").exists()


def test_a_resume_trusts_no_fingerprint_of_frames_a_later_run_replaced(tmp_path):
    from mixmedia.engine.io import images as imageio
    from mixmedia.engine.io.images import Picture

    folder, out = tmp_path / "frames", tmp_path / "out"
    folder.mkdir()
    for number, rgb in enumerate(clip(3)):
        imageio.write(folder / f"f{number}.png", Picture(rgb))
    assert mixmedia("render", folder, "-o", out, "--sequence", "--filters", "none,oil", "--resume").returncode == 0
    first = {p.name: p.read_bytes() for p in out.glob("*.png")}
    assert mixmedia("render", folder, "-o", out, "--sequence", "--filters", "none,cartoon").returncode == 0
    assert all((out / name).read_bytes() != data for name, data in first.items())  # replaced, other settings
    again = mixmedia("render", folder, "-o", out, "--sequence", "--filters", "none,oil", "--resume")
    assert again.returncode == 0 and "skipped" not in again.stderr  # rendered again, not trusted
    assert {p.name: p.read_bytes() for p in out.glob("*.png")} == first


def unshared(script: str) -> subprocess.CompletedProcess:
    """``script`` run by sh in a private mount namespace (its mounts vanish with it)."""
    if shutil.which("unshare") is None:
        pytest.skip("needs unshare (and root) for a private tmpfs")
    done = subprocess.run(["unshare", "--mount", "sh", "-c", script], capture_output=True, text=True, timeout=600)
    if "cannot change root filesystem propagation" in done.stderr:  # in a chroot (the matrix's Debian cells), whose own
        # mount namespace is private already: leave the propagation as it is there
        done = subprocess.run(["unshare", "--mount", "--propagation", "unchanged", "sh", "-c", script], capture_output=True,
                              text=True, timeout=600)
    if "unshare:" in done.stderr or "mount:" in done.stderr:
        pytest.skip(f"no private mount namespace here: {done.stderr.strip()}")
    return done


def on_small_disk(folder: Path, size: str, setup: str, command, read_only: bool = False) -> subprocess.CompletedProcess:
    mount = f"mount -t tmpfs -o size={size} tmpfs {folder} && {setup}"
    remount = f" && mount -o remount,ro {folder}" if read_only else ""
    run = " ".join(f"'{a}'" for a in [sys.executable, "-m", "mixmedia.nodes.apps.cli", *map(str, command)])
    listing = f"; echo; ls -a {folder}; find {folder} -name '*.part*'"
    return unshared(f"{mount}{remount} && {{ {run}; echo \"rc=$?\"; }} {listing}; cmp {folder}/good.avi "
                    f"{folder}/../keep.avi && echo same")


@pytest.mark.parametrize("read_only", [False, True], ids=["full disk", "read-only folder"])
@pytest.mark.parametrize("output", ["good.avi", "frames"])
def test_a_full_disk_or_a_read_only_folder_gives_one_line_and_keeps_the_earlier_output(videos, tmp_path, read_only,
                                                                                      output):
    disk = tmp_path / "disk"
    disk.mkdir()
    shutil.copy(videos / "clip.avi", tmp_path / "keep.avi")
    setup = f"cp {tmp_path / 'keep.avi'} {disk}/good.avi && mkdir {disk}/frames && cp {disk}/good.avi {disk}/frames/"
    done = on_small_disk(disk, "300k", setup, ["render", videos / "long.avi", "-o", disk / output, *CHEAP], read_only)
    lines = [line for line in done.stderr.strip().splitlines() if line.startswith("mixmedia")]
    assert "rc=2" in done.stdout and len(lines) == 1 and str(disk / output) in lines[0], done.stdout + done.stderr
    reasons = ("Read-only",) if read_only else ("disk is full", "No space left")
    assert any(reason in lines[0] for reason in reasons)
    assert done.stdout.strip().endswith("same")  # the earlier video byte for byte
    assert ".part" not in done.stdout.split("rc=2")[1]


def running(*command) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "mixmedia.nodes.apps.cli", *map(str, command)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_a_killed_video_leaves_a_part_file_the_next_run_clears_but_not_a_running_ones(videos, tmp_path):
    out = tmp_path / "out.mp4"
    render = running("render", videos / "long.avi", "-o", out, "--filters", "none,oil")
    deadline = time.monotonic() + 120
    while not parts(tmp_path) and time.monotonic() < deadline and render.poll() is None:
        time.sleep(0.05)
    left = parts(tmp_path)
    assert render.poll() is None, render.communicate()[1]
    machine.kill(render.pid)
    render.wait()
    assert len(left) == 1 and not out.exists()
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        theirs = tmp_path / f".out.mp4.{machine.process_tag(alive.pid)}.beef.part"
        theirs.write_bytes(b"a run writing now")
        assert mixmedia("render", videos / "clip.mp4", "-o", out, *CHEAP).returncode == 0
        assert parts(tmp_path) == [theirs.name]  # the killed run's cleared, the running one's kept
    finally:
        alive.kill()
        alive.wait()


def test_a_header_claiming_two_to_the_31_frames_costs_only_the_frames_there(videos, tmp_path):
    import struct

    payload = bytearray((videos / "clip.avi").read_bytes())
    struct.pack_into("<I", payload, 48, 2**31)  # the main header's total frames
    stream_header = payload.find(b"strh")
    struct.pack_into("<I", payload, stream_header + 8 + 32, 2**31)  # the stream header's length
    lying = tmp_path / "lying.avi"
    lying.write_bytes(payload)
    measured = ("import sys; from mixmedia.nodes.apps import cli; from mixmedia.engine.runtime import machine; "
                "code = cli.main(sys.argv[1:]); print(machine.peak_memory()); sys.exit(code)")
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-c", measured, "render", str(lying), "-o", str(tmp_path / "out"), *CHEAP],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and time.monotonic() - started < 60, done.stderr
    assert int(done.stdout.split()[-1]) < 1 << 30  # bytes at the peak: a render of 8 small frames, not of 2^31
    assert "gives 2147483648 frames but it holds 8" in done.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [f"frame_{n:04d}.png" for n in range(1, 9)]


def test_a_killed_sequence_leaves_part_files_a_later_run_clears_once_no_running_one_claims_the_folder(videos, tmp_path):
    out = tmp_path / "out"
    out.mkdir()  # an existing folder: its frames are written to part files inside it until the last is done
    render = running("render", videos / "long.avi", "-o", out, "--filters", "none,oil")
    deadline = time.monotonic() + 120
    while len(parts(out)) < 2 and time.monotonic() < deadline and render.poll() is None:
        time.sleep(0.05)
    assert render.poll() is None, render.communicate()[1]
    machine.kill(render.pid)
    render.wait()
    left = parts(out)
    assert left and list(out.glob("*.png")) == []
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        claim = tmp_path / f".out.{machine.process_tag(alive.pid)}.run"  # a run into the folder, still going
        claim.touch()
        assert mixmedia("render", videos / "clip.mp4", "-o", out, *CHEAP).returncode == 0
        assert parts(out) == left and claim.exists()  # not this run's to clear: another may be writing them
    finally:
        alive.kill()
        alive.wait()
    assert mixmedia("render", videos / "clip.mp4", "-o", out, *CHEAP).returncode == 0
    assert parts(out) == [] and not claim.exists() and len(list(out.glob("*.png"))) == 8
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_two_runs_into_one_video_at_once_both_finish_whole(videos, tmp_path):
    out = tmp_path / "out.mp4"
    runs = [running("render", videos / "clip.mp4", "-o", out, *CHEAP) for _ in range(2)]
    assert [run.wait(timeout=300) for run in runs] == [0, 0], [run.communicate()[1] for run in runs]
    assert parts(tmp_path) == []
    assert sum(1 for _ in VideoReader(out)) == 8 and sorted(p.name for p in tmp_path.iterdir()) == ["out.mp4"]


def test_a_video_render_asked_to_stop_keeps_the_earlier_video_and_no_part_file(videos, tmp_path):
    out = tmp_path / "out.mp4"
    shutil.copy(videos / "clip.mp4", out)
    render = running("render", videos / "long.avi", "-o", out, "--filters", "none,oil")
    deadline = time.monotonic() + 120
    while not parts(tmp_path) and time.monotonic() < deadline and render.poll() is None:
        time.sleep(0.05)
    time.sleep(1.0)  # into the frames
    render.terminate()
    _, stderr = render.communicate(timeout=60)
    assert render.returncode == 143 and "terminated" in stderr.strip().splitlines()[-1]
    assert out.read_bytes() == (videos / "clip.mp4").read_bytes() and parts(tmp_path) == []


def test_stages_in_place_of_the_video_are_refused_before_it_is_replaced(videos, tmp_path):
    out = tmp_path / "out.mp4"
    shutil.copy(videos / "clip.mp4", out)
    refused(mixmedia("render", videos / "clip.avi", "-o", out, "--stages", out, *CHEAP), "--stages", out)
    assert out.read_bytes() == (videos / "clip.mp4").read_bytes() and parts(tmp_path) == []
    both = tmp_path / "both"  # frames and their stages in one folder: two claims of one process
    assert mixmedia("render", videos / "clip.avi", "-o", both, "--stages", both, *CHEAP).returncode == 0
    assert len(list(both.glob("frame_*.png"))) == 8 and len([p for p in both.iterdir() if p.is_dir()]) == 8
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
