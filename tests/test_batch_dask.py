"""Batches on real Dask clusters: an embedded LocalCluster, and a separately started `dask scheduler` with two
`dask worker` processes, one of which is killed mid-batch."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mixmedia import nodes
from mixmedia.nodes.apps import cli, dask_cluster

distributed = pytest.importorskip("distributed")

def outputs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if not p.name.startswith(".")}


def run(*args) -> int:
    return cli.main([str(a) for a in args])


def test_two_embedded_workers_give_the_loops_bytes_and_go_on_past_a_bad_photo(tmp_path, photos, serial, capsys):
    folder = tmp_path / "out"
    folder.mkdir()
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    assert run("render", *photos, empty, "-o", folder, "--workers", 2) == 1
    assert outputs(folder) == {**outputs(serial)}  # nothing for the bad photo, nothing half-written
    out, err = capsys.readouterr()
    assert sorted(Path(line).name for line in out.split()) == sorted(outputs(serial))
    assert f"mixmedia: error: {empty}: " in err and "1 of 5 photos failed" in err


#: What the stand-in render of the stop test saw (module-level: Dask pickles a task's function, even for its threads).
SECOND_IN_HAND, TOLD_TO_STOP = threading.Event(), []


def render_photo_in_hand(graph_json, job, options, resume, images=None, title="", threads=None, batch=""):
    """In place of a photo's render: the second photo waits to be told to stop; the first waits until the second is in
    hand, so that the batch is stopped while a worker holds a photo."""
    from mixmedia.nodes.apps import batch as batch_module

    stop = batch_module._STOPS.get(batch)
    if job.input.endswith("photo1.png"):
        SECOND_IN_HAND.set()
        TOLD_TO_STOP.append(stop is not None and stop.wait(60))
    elif job.input.endswith("photo0.png"):
        SECOND_IN_HAND.wait(60)
    return batch_module.PhotoResult(job.input, job.output, "failed", "not painted")


def test_a_stopped_embedded_batch_tells_the_photo_in_hand_to_stop_and_gives_back_the_threads(tmp_path, monkeypatch):
    """Ctrl-C while an embedded cluster's workers paint: a worker still painting a photo is told to stop (the stop it
    sees between nodes is set), and this process's OpenCV threads and kernel band splitting, which the workers pinned,
    are as before."""
    import cv2

    from mixmedia.engine.runtime.compiled import two_threads
    from mixmedia.nodes.apps import batch

    before = cv2.getNumThreads(), two_threads()
    monkeypatch.setattr(batch, "render_photo", render_photo_in_hand)

    def interrupt(result):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        nodes.render_batch(nodes.load_preset("default"), [f"photo{n}.png" for n in range(4)], tmp_path, workers=2,
                           report=interrupt)
    assert TOLD_TO_STOP == [True]
    assert (cv2.getNumThreads(), two_threads()) == before


def test_a_render_told_to_stop_raises_before_its_next_node_and_writes_nothing(tmp_path, photos):
    from mixmedia.engine.errors import MixmediaError
    from mixmedia.nodes.apps import rendering

    stop = threading.Event()
    stop.set()
    with pytest.raises(MixmediaError, match="the batch was stopped"):
        rendering.render_file(nodes.load_preset("default"), photos[0], tmp_path / "out.png", progress=False, stop=stop)
    assert list(tmp_path.iterdir()) == []


def test_a_scheduler_without_workers_is_one_clear_error(tmp_path, photos, monkeypatch, capsys):
    scheduler_file = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen([*dask_command("scheduler"), "--scheduler-file", scheduler_file, "--port", "0",
                                  "--dashboard-address", ":0", "--no-show"], stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: written(scheduler_file), "the scheduler file")
        address = json.loads(scheduler_file.read_text())["address"]
        monkeypatch.setattr(dask_cluster, "WORKER_WAIT_SECONDS", 1)
        assert run("render", *photos[:2], "-o", tmp_path, "--scheduler", address) == 2
        assert capsys.readouterr().err.strip().splitlines() == [
            f"mixmedia: error: --scheduler {address}: the cluster has no workers (start some with `dask worker {address}`)"]
    finally:
        scheduler.terminate()
        scheduler.wait(timeout=20)
    assert run("render", *photos[:2], "-o", tmp_path, "--scheduler", address) == 2  # and one that is gone
    assert "cannot reach a Dask scheduler there" in capsys.readouterr().err


@pytest.fixture()
def cluster(tmp_path):
    """`dask scheduler` and two `dask worker` processes (no nanny: a killed worker stays dead), started as a user would."""
    scheduler_file = tmp_path / "scheduler.json"
    started = [subprocess.Popen([*dask_command("scheduler"), "--scheduler-file", scheduler_file, "--port", "0",
                                 "--dashboard-address", ":0", "--no-show"], stderr=subprocess.DEVNULL)]
    try:
        wait_for(lambda: written(scheduler_file), "the scheduler file")
        for _ in range(2):
            started.append(subprocess.Popen([*dask_command("worker"), "--scheduler-file", scheduler_file, "--nthreads", "1",
                                             "--no-nanny", "--no-dashboard"], stderr=subprocess.DEVNULL))
        client = distributed.Client(scheduler_file=str(scheduler_file), timeout="30s")
        client.wait_for_workers(2, timeout=60)
        yield client
        client.close()
    finally:
        for process in reversed(started):
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in started:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def dask_command(what: str) -> list[str]:
    """`dask scheduler`, `dask worker` of this environment (``python -m dask``: a `dask` on PATH may be another
    environment's, with another mixmedia)."""
    return [sys.executable, "-m", "dask", what]


def written(scheduler_file: Path) -> bool:
    """Whether the scheduler has written its file whole: it appears empty first, and is filled in a moment later."""
    try:
        return "address" in json.loads(scheduler_file.read_text())
    except (OSError, ValueError):
        return False


def wait_for(condition, what: str, timeout: float = 60) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def test_a_separately_started_cluster_gives_the_loops_bytes(tmp_path, photos, serial, cluster, monkeypatch, capsys):
    address = cluster.scheduler.address
    folder = tmp_path / "out"
    folder.mkdir()
    with distributed.get_task_stream(cluster) as stream:
        assert run("render", *photos, "-o", folder, "--scheduler", address) == 0
    assert outputs(folder) == outputs(serial)
    assert len({task["worker"] for task in stream.data if str(task["key"]).startswith("mixmedia-")}) == 2  # both rendered

    again = tmp_path / "again"
    again.mkdir()
    monkeypatch.setenv("MIXMEDIA_SCHEDULER", address)  # the same through the environment
    assert run("render", *photos[:2], "-o", again) == 0
    assert outputs(again) == {name: outputs(serial)[name] for name in ("astronaut.png", "coffee.png")}


def test_a_worker_killed_mid_photo_loses_no_photo(tmp_path, cluster, serial_large):
    photos, reference = serial_large
    folder = tmp_path / "out"
    folder.mkdir()
    pids = cluster.run(os.getpid)
    done: dict = {}
    thread = threading.Thread(target=lambda: done.setdefault("result", nodes.render_batch(
        nodes.load_preset("default"), photos, folder, client=cluster)))
    thread.start()
    busy: dict = {}
    wait_for(lambda: busy.update({w: keys for w, keys in cluster.processing().items() if keys}) or busy, "a photo in work")
    victim = next(iter(busy))
    os.kill(pids[victim], signal.SIGKILL)
    thread.join(timeout=600)
    assert not thread.is_alive()
    result = done["result"]
    assert [r.status for r in result.results] == ["written"] * len(photos), [r.error for r in result.results]
    assert outputs(folder) == reference  # every photo, each the loop's bytes
    assert not list(folder.glob(".*.part"))  # the killed worker's part file is gone
    assert len(cluster.scheduler_info()["workers"]) == 1


@pytest.fixture(scope="module")
def serial_large(write_photos, tmp_path_factory):
    """Larger photos (seconds each), so that a worker is surely killed while it renders one."""
    photos = write_photos(tmp_path_factory.mktemp("large"), 1)
    folder = tmp_path_factory.mktemp("serial-large")
    assert cli.main(["render", *map(str, photos), "-o", str(folder)]) == 0
    return photos, outputs(folder)
