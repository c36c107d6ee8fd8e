"""A render's files are written as one: an error found at the end leaves the earlier output as it was."""

from __future__ import annotations

import numpy as np
from skimage import data

from mixmedia.engine.io import images as imageio
from mixmedia.nodes.apps import cli


def test_a_stage_whose_name_is_taken_by_a_folder_changes_nothing(tmp_path, capsys):
    photo = imageio.write(tmp_path / "photo.png", imageio.Picture(data.coffee()[::6, ::6].astype(np.float32) / 255))
    out, stages = tmp_path / "out.png", tmp_path / "stages"
    assert cli.main(["render", str(photo), "-o", str(out), "--stages", str(stages)]) == 0
    before = out.read_bytes()
    first_stage = sorted(stages.iterdir())[0]
    first_stage.unlink()
    first_stage.mkdir()  # a folder where a stage picture goes
    capsys.readouterr()
    assert cli.main(["render", str(photo), "-o", str(out), "--stages", str(stages), "--set", "color.alpha=0.3"]) == 2
    assert "a folder of that name is in the way" in capsys.readouterr().err
    assert out.read_bytes() == before
    assert not [p for p in tmp_path.rglob(".*.part")]


def test_stages_into_the_output_file_change_nothing(tmp_path, capsys):
    photo = imageio.write(tmp_path / "photo.png", imageio.Picture(data.coffee()[::6, ::6].astype(np.float32) / 255))
    out = tmp_path / "out.png"
    assert cli.main(["render", str(photo), "-o", str(out)]) == 0
    before = out.read_bytes()
    assert cli.main(["render", str(photo), "-o", str(out), "--stages", str(out), "--set", "color.alpha=0.3"]) == 2
    assert out.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["out.png", "photo.png"]
