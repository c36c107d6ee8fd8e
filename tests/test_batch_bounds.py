"""A batch's resources and waits are bounded: workers by the cores there are, a scheduler by a timeout, and one batch's
clean-up never takes another's file in progress."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from skimage import data

from mixmedia.engine.io import images as imageio
from mixmedia.engine.runtime import machine
from mixmedia.nodes.apps import dask_cluster, resume

pytest.importorskip("distributed")


@pytest.fixture()
def photos(tmp_path):
    paths = []
    for name, image in (("a.png", data.coffee()), ("b.png", data.chelsea())):
        paths.append(imageio.write(tmp_path / name, imageio.Picture(image[::8, ::8].astype(np.float32) / 255)))
    (tmp_path / "out").mkdir()
    return paths


def cli(*args, timeout=120):
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "mixmedia.nodes.apps.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)
    return done, time.monotonic() - started


@pytest.fixture()
def silent_listener():
    """A port where something accepts connections and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held = []
    threading.Thread(target=lambda: [held.append(server.accept()) for _ in range(8)], daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    server.close()


def test_a_scheduler_that_says_nothing_is_given_up_on_in_bounded_time(photos, silent_listener):
    done, seconds = cli("render", *photos, "-o", photos[0].parent / "out", "--scheduler", silent_listener)
    assert done.returncode == 2 and "is not a Dask scheduler (it said nothing" in done.stderr
    assert seconds < dask_cluster.SCHEDULER_WAIT_SECONDS + 30
    assert list((photos[0].parent / "out").iterdir()) == []


@pytest.mark.parametrize("address, says", [("tls://127.0.0.1:8786", "tls:// needs the cluster's certificates"),
                                           ("ucx://127.0.0.1:8786", "not ucx://"),
                                           ("tcp://127.0.0.1", "give the scheduler's port"),
                                           ("tcp://127.0.0.1:1", "cannot reach a Dask scheduler there")])
def test_an_address_no_client_can_use_is_one_line(photos, address, says):
    done, _ = cli("render", *photos, "-o", photos[0].parent / "out", "--scheduler", address)
    assert done.returncode == 2 and says in done.stderr and "Traceback" not in done.stderr, done.stderr


def test_local_workers_are_bounded_by_the_cores(recwarn):
    cores = machine.usable_cores()
    assert dask_cluster.local_workers(1000) == cores and "1000" in str(recwarn.pop().message)
    assert dask_cluster.local_workers(1) == 1


def test_clean_up_leaves_part_files_of_a_batch_writing_now(tmp_path):
    output = tmp_path / "a.png"
    stale, live = tmp_path / ".a.png.killed.part", tmp_path / ".a.png.writing.part"
    stale.write_bytes(b"left by a killed worker")
    os.utime(stale, (time.time() - 600, time.time() - 600))
    started = time.time() - 60
    live.write_bytes(b"another batch is writing this")
    resume.remove_part_files([str(output)], made_before=started)
    assert not stale.exists() and live.exists()
