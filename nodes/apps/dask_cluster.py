"""The Dask cluster a batch runs on: a scheduler's (``--scheduler``, checked first so that a wrong address is one line
in bounded time), or one embedded here of as many worker threads as asked and the cores allow, each worker's
libraries held to its share of its machine's cores."""

from __future__ import annotations

import os
import warnings
from collections import defaultdict
from contextlib import contextmanager

from ...engine.errors import MixmediaError
from ...engine.runtime import machine


#: What the scheduler address is read from when none is given.
SCHEDULER_VARIABLE = "MIXMEDIA_SCHEDULER"


#: How long a batch waits for a scheduler's first worker.
WORKER_WAIT_SECONDS = 30


#: How long a batch waits for a scheduler to answer.
SCHEDULER_WAIT_SECONDS = 10


def thread_shares(client) -> dict[str, int]:
    """Each worker's share of its machine's cores: the machine's cores over the threads of all its workers."""
    try:
        workers = client.scheduler_info(n_workers=-1)["workers"]  # every worker: recent versions list 5 by default
    except TypeError:  # before n_workers existed, all were listed
        workers = client.scheduler_info()["workers"]
    cores = client.run(machine.usable_cores)
    per_host: dict[str, int] = defaultdict(int)
    for info in workers.values():
        per_host[info["host"]] += info["nthreads"]
    return {address: max(1, (cores.get(address) or 1) // per_host[info["host"]]) for address, info in workers.items()}


@contextmanager
def local_client(workers: int):
    """An embedded cluster of ``workers`` threads of this process, one photo each at a time.

    Threads, not processes: the kernels, OpenCV and numpy release the GIL, so two photos run on two cores all the same,
    and the cluster costs no start-up of its own. Worker processes (each with its nanny) spent about a third more CPU than
    the loop on a batch of 1 MP photos, importing the libraries and loading the kernels again in every process; threads
    spend what the loop does. Each worker pins the process's thread pools to its share of the cores while the batch runs
    (``batch.pin_threads``); they are given back when the cluster stops."""
    import logging

    from distributed import Client, LocalCluster

    import dask

    # Workers sample their own stacks every 10 ms (a profiler we do not look at).
    settings = {"distributed.worker.profile.enabled": False}
    with kept_thread_settings(), dask.config.set(settings), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=False, dashboard_address=None,
                         silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


@contextmanager
def kept_thread_settings():
    """This process's OpenCV threads and the kernels' band splitting, as they were, once the block ends."""
    import cv2

    from ...engine.runtime.compiled import two_threads, use_threads

    opencv_threads, split = cv2.getNumThreads(), two_threads()
    try:
        yield
    finally:
        cv2.setNumThreads(opencv_threads)
        use_threads(2 if split else 1)


@contextmanager
def connected_client(address: str):
    """A client of the scheduler at ``address``; one that cannot be reached is a MixmediaError naming it."""
    from distributed import Client

    check_scheduler(address)
    try:
        client = Client(address, timeout=f"{SCHEDULER_WAIT_SECONDS}s")
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        raise MixmediaError(f"--scheduler {address}: cannot reach a Dask scheduler there ({error.__class__.__name__})") from None
    with client:
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_SECONDS)
        except TimeoutError:
            raise MixmediaError(f"--scheduler {address}: the cluster has no workers (start some with `dask worker {address}`)") from None
        yield client


def check_scheduler(address: str) -> None:
    """Refuse, in one line and within :data:`SCHEDULER_WAIT_SECONDS`, an address no Dask client can use: a protocol this
    installation cannot speak, or a tcp:// port where something listens but never greets as a scheduler does (Dask's
    client would wait for it for ever)."""
    import socket

    import dask

    scheme, _, place = address.rpartition("://")
    scheme = scheme or "tcp"
    if scheme == "tls" and not dask.config.get("distributed.comm.tls.client.cert", None):
        raise MixmediaError(f"--scheduler {address}: tls:// needs the cluster's certificates in Dask's configuration "
                            "(distributed.comm.tls.client); on a trusted network use tcp://")
    if scheme not in ("tcp", "tls"):
        raise MixmediaError(f"--scheduler {address}: mixmedia reaches schedulers by tcp:// (or tls://), not {scheme}://")
    host, _, port = place.rpartition(":")
    if not port.isdigit():
        raise MixmediaError(f"--scheduler {address}: give the scheduler's port, as in tcp://HOST:8786")
    try:
        with socket.create_connection((host.strip("[]") or "127.0.0.1", int(port)), timeout=SCHEDULER_WAIT_SECONDS) as probe:
            greeting = probe.recv(1)  # a scheduler sends its handshake as soon as it accepts
    except TimeoutError:
        raise MixmediaError(f"--scheduler {address}: something listens there but it is not a Dask scheduler (it said "
                            f"nothing in {SCHEDULER_WAIT_SECONDS} s)") from None
    except OSError as error:
        raise MixmediaError(f"--scheduler {address}: cannot reach a Dask scheduler there "
                            f"({error.strerror or error.__class__.__name__})") from None
    if not greeting:
        raise MixmediaError(f"--scheduler {address}: something there closed the connection: it is not a Dask scheduler")


def local_workers(workers: int) -> int:
    """``workers``, but no more than the cores this process may use (each worker renders one photo at a time)."""
    cores = machine.usable_cores()
    if workers > cores:
        warnings.warn(f"--workers {workers}: this machine has {cores} usable cores; starting {cores} workers")
    return min(workers, cores)


@contextmanager
def batch_client(workers: int, scheduler: str | None):
    """The client a command-line batch runs on: the scheduler's (``--scheduler`` or ``$MIXMEDIA_SCHEDULER``), an embedded
    cluster for ``workers`` > 1, or None (a loop here)."""
    address = scheduler or os.environ.get(SCHEDULER_VARIABLE)
    if not address and workers <= 1:
        yield None
        return
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise MixmediaError("--workers and --scheduler need Dask: pip install 'mixmedia[dask]'") from None
    if address:
        with connected_client(address) as client:
            yield client
    else:
        with local_client(local_workers(workers)) as client:
            yield client
