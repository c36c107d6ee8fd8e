"""Batches without Dask: the loop, --resume and its fingerprints, and the chunks a farm splits a batch into
(tests/test_batch_dask.py runs batches on real Dask clusters)."""

from pathlib import Path

import cv2
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mixmedia import nodes
from mixmedia.engine.errors import MixmediaError
from mixmedia.nodes.apps import batch, cli

def outputs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if not p.name.startswith(".")}


def run(*args) -> int:
    return cli.main([str(a) for a in args])


# --- without Dask ----------------------------------------------------------------------------------------------


def test_resume_skips_what_is_done_for_the_same_photo_graph_and_options(tmp_path, photos, serial):
    graph, folder = nodes.load_preset("default"), tmp_path / "out"
    folder.mkdir()
    first = nodes.render_batch(graph, photos, folder, resume=True)
    assert [r.status for r in first.results] == ["written"] * 4
    assert outputs(folder) == outputs(serial)
    assert sorted(p.name for p in folder.glob(".*.fingerprint")) == sorted(f".{p.stem}.png.fingerprint" for p in photos)

    (folder / "chelsea.png").unlink()  # the batch was interrupted before this photo
    again = {Path(r.input).name: r.status for r in nodes.render_batch(graph, photos, folder, resume=True).results}
    assert again == {"coffee.png": "skipped", "astronaut.png": "skipped", "chelsea.png": "written", "rocket.png": "skipped"}

    cv2.imwrite(str(photos[0]), cv2.flip(cv2.imread(str(photos[0])), 1))  # a photo changed under its output
    graph_edit = nodes.load_preset("default")
    try:
        changed = {Path(r.input).name: r.status for r in nodes.render_batch(graph, photos, folder, resume=True).results}
        assert changed["coffee.png"] == "written" and changed["rocket.png"] == "skipped"
        graph_edit.nodes["color"].params["alpha"] = 0.25  # the graph changed: every output is stale
        assert {r.status for r in nodes.render_batch(graph_edit, photos, folder, resume=True).results} == {"written"}
        options = batch.RenderOptions(max_size=64)  # so did the options
        assert {r.status for r in nodes.render_batch(graph_edit, photos, folder, resume=True, options=options).results} == {"written"}
        assert cv2.imread(str(folder / "rocket.png")).shape[1] == 64
    finally:
        cv2.imwrite(str(photos[0]), cv2.flip(cv2.imread(str(photos[0])), 1))


def test_resume_on_the_command_line_says_what_it_skipped(tmp_path, photos, capsys):
    folder = tmp_path / "out"
    folder.mkdir()
    assert run("render", *photos[:2], "-o", folder, "--resume") == 0
    capsys.readouterr()
    assert run("render", *photos[:3], "-o", folder, "--resume") == 0
    out, err = capsys.readouterr()
    assert out.split() == [str(folder / "chelsea.png")]
    assert "2 of 3 photos were already rendered (--resume): skipped" in err
    assert run("render", photos[0], "-o", tmp_path / "one.png", "--resume") == 2
    assert "--resume" in capsys.readouterr().err and not (tmp_path / "one.png").exists()


def test_a_batch_without_resume_writes_nothing_but_its_outputs(tmp_path, photos):
    folder = tmp_path / "out"
    folder.mkdir()
    assert run("render", *photos[:2], "-o", folder) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["astronaut.png", "coffee.png"]


@given(count=st.integers(0, 60), size=st.integers(1, 9))
def test_chunks_cover_every_photo_once_and_hold_at_most_the_chunk_size(count, size):
    items = list(range(count))
    n = max(1, -(-count // size))
    chunks = [batch.chunk_of(items, f"{k}/{n}") for k in range(1, n + 1)]
    assert [i for chunk in chunks for i in chunk] == items
    assert all(len(chunk) <= size for chunk in chunks)


@pytest.mark.parametrize("text", ["0/3", "4/3", "3", "a/b", "1/0", ""])
def test_a_bad_chunk_is_one_clear_error(text):
    with pytest.raises(MixmediaError, match="--chunk expects K/N"):
        batch.parse_chunk(text)


def test_photo_paths_expand_folders_and_patterns_in_name_order(tmp_path, photos):
    folder = photos[0].parent
    (folder / "notes.txt").write_text("not a photo")
    by_name = sorted(str(p) for p in photos)
    assert batch.photo_paths(folder) == by_name
    assert batch.photo_paths(str(folder / "c*.png")) == [str(folder / "chelsea.png"), str(folder / "coffee.png")]
    assert batch.photo_paths([str(folder / "rocket.png"), str(folder)]) == [str(folder / "rocket.png")] + \
        [p for p in by_name if not p.endswith("rocket.png")]
    assert batch.count_photos(str(folder / "*.jpg")) == 0
    with pytest.raises(MixmediaError, match=r"\*\.jpg: names no photo"):
        batch.photo_paths([str(folder), str(folder / "*.jpg")], every_one_names_a_photo=True)
    bracketed = tmp_path / "shot[1].png"
    bracketed.write_bytes(photos[0].read_bytes())
    assert batch.photo_paths(str(bracketed)) == [str(bracketed)]
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(MixmediaError, match="empty: names no photo"):
        batch.photo_paths(empty, every_one_names_a_photo=True)


def test_a_folder_or_a_pattern_on_the_command_line_renders_as_a_batch(tmp_path, photos, capsys):
    folder = photos[0].parent
    into = tmp_path / "out"
    into.mkdir()
    assert run("render", folder / "c*.png", "-o", into, "--max-size", 64) == 0
    assert sorted(p.name for p in into.iterdir()) == ["chelsea.png", "coffee.png"]
    assert run("render", folder, "-o", tmp_path / "none", "--max-size", 64) == 2
    assert "there is no folder" in capsys.readouterr().err and not (tmp_path / "none").exists()
