"""engine/runtime/machine.py: the machine's facts, and the file rules of Windows and macOS that a Linux machine does not enforce."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from skimage import data

from mixmedia.engine.io import images as imageio
from mixmedia.engine.runtime import machine
from mixmedia.engine.errors import MixmediaError
from mixmedia.nodes.apps import cli


def test_memory_and_cores_are_the_machines():
    assert 0 < machine.available_memory() <= machine.total_memory()
    assert 1 <= machine.usable_cores() <= (os.cpu_count() or 1)
    before = machine.peak_memory()
    block = np.ones(64 * 2**20, np.uint8)  # 64 MB touched
    assert machine.peak_memory() >= before and machine.peak_memory() >= machine.resident_memory() - 2**20
    del block


def test_the_cpu_time_of_this_process_and_its_children_is_counted():
    own, with_children = machine.cpu_seconds(), machine.cpu_seconds(children=True)
    subprocess.run([sys.executable, "-c", "sum(i * i for i in range(3_000_000))"], check=True)
    assert machine.cpu_seconds(children=True) - with_children > 0.05
    assert machine.cpu_seconds() - own < 0.05


def test_termination_reaches_the_handler_only_inside():
    received = []
    with machine.on_termination(lambda number, frame: received.append(number)):
        os.kill(os.getpid(), signal.SIGTERM)  # the test's own process: sent to itself
        time.sleep(0.05)
    assert received == [signal.SIGTERM]
    assert signal.getsignal(signal.SIGTERM) is not None and received == [signal.SIGTERM]


def test_a_held_file_is_replaced_once_windows_lets_go(tmp_path, monkeypatch):
    source, target = tmp_path / "new.png", tmp_path / "out.png"
    source.write_bytes(b"new")
    target.write_bytes(b"old")
    real, refusals = os.replace, []

    def held_twice(a, b):
        if len(refusals) < 2:
            refusals.append(b)
            raise PermissionError(13, "The process cannot access the file because it is being used by another process")
        real(a, b)

    monkeypatch.setattr(machine, "on_windows", lambda: True)
    monkeypatch.setattr(machine, "REPLACE_PAUSE", 0.01)
    monkeypatch.setattr(machine.os, "replace", held_twice)
    machine.replace(source, target)
    assert target.read_bytes() == b"new" and len(refusals) == 2


def test_a_file_held_for_good_is_one_clear_error_and_kept(tmp_path, monkeypatch):
    source, target = tmp_path / "new.png", tmp_path / "out.png"
    source.write_bytes(b"new")
    target.write_bytes(b"old")

    def held(a, b):
        raise PermissionError(13, "being used by another process")

    monkeypatch.setattr(machine, "on_windows", lambda: True)
    monkeypatch.setattr(machine, "REPLACE_PAUSE", 0.001)
    monkeypatch.setattr(machine.os, "replace", held)
    with pytest.raises(MixmediaError, match="out.png: cannot replace it.*another program may hold it open"):
        machine.replace(source, target)
    assert target.read_bytes() == b"old"


@pytest.mark.parametrize("name", ["CON", "con.png", "NUL.tif", "COM1.jpg", "lpt9.exr", "render.", "render "])
def test_names_windows_cannot_hold(name):
    assert machine.name_problem(name)


@pytest.mark.parametrize("name", ["console.png", "CONTENT.png", "nul_map.png", "render.png", "COM10.png"])
def test_ordinary_names(name):
    assert machine.name_problem(name) is None


def test_a_reserved_output_name_is_refused_on_windows(tmp_path, monkeypatch):
    photo = tmp_path / "photo.png"
    imageio.write(photo, imageio.Picture(data.coffee()[::8, ::8].astype(np.float32) / 255))
    monkeypatch.setattr(machine, "on_windows", lambda: True)
    assert cli.main(["render", str(photo), "-o", str(tmp_path / "CON.png")]) == 2
    assert not (tmp_path / "CON.png").exists()


def test_a_batch_whose_outputs_differ_only_in_case_is_refused_before_any_render(tmp_path, capsys):
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    for name in ("Photo.png", "photo.png"):
        imageio.write(tmp_path / "in" / name, imageio.Picture(data.coffee()[::8, ::8].astype(np.float32) / 255))
    assert cli.main(["render", str(tmp_path / "in" / "Photo.png"), str(tmp_path / "in" / "photo.png"),
                     "-o", str(tmp_path / "out")]) == 2
    assert "differ only in letter case" in capsys.readouterr().err
    assert list((tmp_path / "out").iterdir()) == []


@pytest.mark.parametrize("path", ["C:\\photos\\x.png", "D:/shots/x.png", "\\\\farm\\share\\x.png"])
def test_a_graph_naming_a_windows_photo_is_refused_on_this_system(path):
    from mixmedia import nodes

    graph = nodes.load_preset("default")
    photo = next(node_id for node_id, node in graph.nodes.items() if node.type == "image_input")
    graph.nodes[photo].params["path"] = path
    with pytest.raises(MixmediaError) as refused:
        nodes.Executor().run(graph, None)
    assert path in str(refused.value) and "Windows path" in str(refused.value) and "Make Paths Relative" in str(refused.value)


@pytest.mark.parametrize("stop, status, says", [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")])
def test_the_addon_render_stops_cleanly_when_asked(tmp_path, stop, status, says):
    """``python -m mixmedia.addon.render`` stopped by a farm (SIGTERM) or Ctrl-C: one line, its status, no part file."""
    pytest.importorskip("bpy")
    import cv2

    large = cv2.resize(data.astronaut(), (3072, 3072), interpolation=cv2.INTER_CUBIC)  # a render of many CPU-seconds
    photo = imageio.write(tmp_path / "photo.png", imageio.Picture(large.astype(np.float32) / 255))
    blend = machine.Path(__file__).parent.parent / "blend_examples" / "landscape.blend"
    render = subprocess.Popen([sys.executable, "-m", "mixmedia.addon.render", str(blend), "-i", str(photo), "-o",
                               str(tmp_path / "out.png")], stderr=subprocess.PIPE, text=True,
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # a suite run in the
    # background starts with Ctrl-C ignored, and a child keeps an ignored signal ignored (as nohup relies on)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and machine.psutil.Process(render.pid).cpu_times().user < 3:
        time.sleep(0.2)  # until bpy is loaded and the render under way
    render.send_signal(stop)
    error = render.communicate(timeout=60)[1]
    assert render.returncode == status and says in error and "Traceback" not in error, error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["photo.png"]
