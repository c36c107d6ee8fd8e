"""Fuzz of what a user may name: any output name for a video, any mixture of frame names in a folder, the tags that
name the processes writing part files. Each ends in the output asked for or one line, and nothing else left."""

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from mixmedia.engine.runtime import machine
from mixmedia.nodes.apps import cli

sys.path.insert(0, str(Path(__file__).parent))  # the tests' own video helpers (pytest imports with importlib)
from video_clips import clip, parts, write_clip  # noqa: E402

CHEAP = ("--filters", "none,oil", "--no-coherence")


def quietly(*args) -> tuple[int, str]:
    """``mixmedia`` run here: its exit code and what it printed on stderr."""
    errors = io.StringIO()
    with contextlib.redirect_stderr(errors), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main([str(a) for a in args])
    return code, errors.getvalue()


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    folder = tmp_path_factory.mktemp("videos")
    write_clip(folder / "clip.avi", clip(), rate=24, codec="mjpeg")
    return folder


NAME_CHARACTERS = st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00/")


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(stem=st.text(NAME_CHARACTERS, min_size=1, max_size=300),
       suffix=st.sampled_from([".mp4", ".MOV", ".mkv", ".avi", ".exr", ".png", "", ".mp4.", ".part", ".webm"]))
def test_any_output_name_gives_the_video_or_one_line_and_leaves_nothing_else(videos, tmp_path_factory, stem, suffix):
    folder = tmp_path_factory.mktemp("names")
    output = folder / f"{stem}{suffix}"
    code, errors = quietly("render", videos / "clip.avi", "-o", output, *CHEAP)
    lines = errors.strip().splitlines()
    made = [p for p in folder.rglob("*")]
    if code == 0:
        assert all(p == output or output in p.parents for p in made), made  # what was asked for, nothing beside it
        assert output.is_file() or len(list(output.glob("frame_*.png"))) == 8
    else:
        assert code == 2 and len(lines) == 1 and lines[0].startswith("mixmedia: error: "), lines
        assert made == [], made
    assert parts(folder) == []


def test_a_process_tag_names_a_running_process_and_no_other():
    ended = subprocess.Popen([sys.executable, "-c", "pass"])
    tag = machine.process_tag(ended.pid)
    ended.wait()
    assert machine.is_running(machine.process_tag()) and not machine.is_running(tag)
    assert not any(machine.is_running(text) for text in ("", "x", "1-2-3", f"{os.getpid()}-1", "-1-0"))


@settings(max_examples=20, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(names=st.lists(st.tuples(st.sampled_from(["a", "A", "b", "m1", "M1", "shot"]), st.sampled_from([".png", ".jpg",
                                                                                                     ".PNG", ".tif"])),
                      min_size=1, max_size=4, unique=True))
def test_any_frame_names_give_one_output_each_or_a_refusal_naming_two(tmp_path_factory, names):
    from mixmedia.engine.io import images as imageio
    from mixmedia.engine.io.images import Picture

    folder = tmp_path_factory.mktemp("frames")
    inputs = folder / "in"
    inputs.mkdir()
    for (stem, suffix), rgb in zip(names, clip(len(names), (48, 32))):
        imageio.write(inputs / f"{stem}{suffix}", Picture(rgb))
    made = sorted(p.name for p in inputs.iterdir())  # what the file system holds (one file where names fold)
    code, errors = quietly("render", inputs, "-o", folder / "out", "--sequence", *CHEAP)
    stems = [Path(name).stem for name in made]
    if len({stem.casefold() for stem in stems}) == len(stems):
        assert code == 0 and sorted(p.stem for p in (folder / "out").iterdir()) == sorted(stems)
    else:
        line = errors.strip()
        assert code == 2 and "\n" not in line and line.count(str(inputs)) == 2, line
        assert not (folder / "out").exists()
    assert parts(folder) == []
