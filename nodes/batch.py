"""Batches of photos: one task per photo, run in a loop here or on a Dask cluster.

>>> from mixmedia import nodes
>>> nodes.render_batch(nodes.load_preset("default"), ["a.jpg", "b.jpg"], "renders/")             # a loop, here
>>> nodes.render_batch(graph, photos, "renders/", workers=2)                   # an embedded local cluster
>>> nodes.render_batch(graph, photos, "renders/", client=Client("tcp://host:8786"))        # an existing cluster

A task takes paths and returns paths: the worker reads the photo, renders it and writes the output
itself (atomically, through the same :func:`~mixmedia.nodes.rendering.render_file` as ``mixmedia render``),
so no image goes through the scheduler. With ``resume=True`` a small fingerprint file beside each
output records the photo, the graph and the options it was made from, and a photo whose output has
the same fingerprint is skipped, so an interrupted batch goes on where it stopped (without it, a
batch writes its outputs and nothing else). A worker that dies
mid-photo loses nothing: the scheduler gives the photo to another worker, and the one it was
writing has only a part file, removed at the end. A photo that fails is reported and the others go
on. Dask (``pip install 'mixmedia[dask]'``) is imported only when a cluster is used.
"""

from __future__ import annotations

import glob
import os
import sys
import time
import warnings
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..engine.runtime import machine
from ..engine.errors import MixmediaError

#: What the scheduler address is read from when none is given.
SCHEDULER_VARIABLE = "MIXMEDIA_SCHEDULER"
#: How long a batch waits for a scheduler's first worker.
WORKER_WAIT_SECONDS = 30
#: How long a batch waits for a scheduler to answer.
SCHEDULER_WAIT_SECONDS = 10
#: Files a folder given as photos contributes (in name order).
PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")
#: Written into every fingerprint, so that a newer mixmedia renders again rather than trusting an older output.
FINGERPRINT_FORMAT = "mixmedia-fingerprint 2"


@dataclass(frozen=True)
class RenderOptions:
    """What, besides the graph and the photo, decides an output's pixels."""

    max_size: int | None = None
    bits: int | None = None
    preview: bool = False


@dataclass(frozen=True)
class PhotoJob:
    input: str
    output: str
    stages: str | None = None


@dataclass(frozen=True)
class PhotoResult:
    """One photo of a batch: ``status`` is "written", "skipped" (its output was already there, with ``resume``) or
    "failed" (``error`` says why, in one line naming the photo)."""

    input: str
    output: str
    status: str
    error: str = ""


@dataclass
class BatchResult:
    results: list[PhotoResult]

    def with_status(self, status: str) -> list[PhotoResult]:
        return [r for r in self.results if r.status == status]

    @property
    def failed(self) -> list[PhotoResult]:
        return self.with_status("failed")


def render_batch(graph, inputs, output_dir, client=None, *, workers: int = 1, extension: str = "png", resume: bool = False,
                 options: RenderOptions = RenderOptions(), stages=None, images: dict | None = None,
                 report=None) -> BatchResult:
    """Render every photo of ``inputs`` into ``output_dir`` as ``<name>.<extension>``.

    With a Dask ``client`` the photos are tasks on its cluster; else with ``workers`` > 1 on an embedded local cluster
    of that many processes; else in a loop here. ``stages`` is a folder that gets one folder of stage pictures per
    photo. ``images`` are in-memory images the graph's nodes read (Blender's painted levels; a loop only).
    ``report(result)`` is called for each photo as it finishes. Raises MixmediaError, before any work, for a batch
    that cannot be right (two photos to one output, no such folder, a graph that fixes its own photo).
    """
    started = time.time()
    jobs = batch_jobs(graph, [str(p) for p in inputs], Path(output_dir), extension, stages)
    graph_json = portable_graph(graph).to_json()
    if client is not None:
        run = run_on_dask(client, graph_json, jobs, options, resume, report)
    elif workers > 1:
        with local_client(local_workers(workers)) as embedded:
            run = run_on_dask(embedded, graph_json, jobs, options, resume, report)
    else:
        run = run_here(graph_json, jobs, options, resume, images, report)
    remove_part_files([job.output for job in jobs], made_before=started)
    return BatchResult(run)


def batch_jobs(graph, inputs: list[str], output_dir: Path, extension: str, stages) -> list[PhotoJob]:
    from .rendering import fixed_photos, render_jobs

    if not output_dir.is_dir():
        raise MixmediaError(f"{output_dir}: the output folder of a batch must be an existing folder")
    fixed = fixed_photos(graph)
    if fixed and len(inputs) > 1:
        raise MixmediaError(f"the graph reads its photo from a file ({fixed[0]}): every photo of a batch would be that one; "
                            "leave the Image node's path empty")
    pairs = render_jobs(inputs, output_dir, extension) if inputs else []
    return [PhotoJob(os.path.abspath(source), os.path.abspath(target),
                     os.path.abspath(Path(stages) / Path(source).stem) if stages else None) for source, target in pairs]


def portable_graph(graph):
    """A copy of ``graph`` whose file paths are absolute: a worker's current folder is not ours."""
    from .rendering import graph_files
    from .graph import from_dict

    copy = from_dict(graph.to_dict())
    for node_id, path in graph_files(copy):
        copy.nodes[node_id].params["path"] = os.path.abspath(path)
    return copy


def photo_paths(patterns) -> list[str]:
    """The photos that ``patterns`` name, in order and each once: a folder stands for its photos (by name), a pattern
    with ``*``, ``?`` or ``[`` for the files it matches (sorted), anything else for itself. This is how a farm's tasks,
    which get no shell, find their photos; the same list on every machine gives every chunk the same photos."""
    found: list[str] = []
    for pattern in [patterns] if isinstance(patterns, (str, os.PathLike)) else patterns:
        pattern = str(pattern)
        if os.path.isdir(pattern):
            found += sorted(str(p) for p in Path(pattern).iterdir() if p.suffix.lower() in PHOTO_SUFFIXES and p.is_file())
        elif glob.has_magic(pattern):
            found += sorted(p for p in glob.glob(pattern) if os.path.isfile(p))
        else:
            found.append(pattern)
    return list(dict.fromkeys(found))


def count_photos(patterns) -> int:
    """How many photos ``patterns`` name (what a farm's job is split by)."""
    return len(photo_paths(patterns))


def parse_chunk(text: str) -> tuple[int, int]:
    """``"K/N"`` (chunk K of N, from 1) as (K, N)."""
    k, slash, n = text.partition("/")
    try:
        chunk = (int(k), int(n))
    except ValueError:
        chunk = (0, 0)
    if not slash or not 1 <= chunk[0] <= chunk[1]:
        raise MixmediaError(f"--chunk expects K/N with 1 <= K <= N (chunk K of N), got {text!r}")
    return chunk


def chunk_of(items: list, chunk: str) -> list:
    """Chunk K of N of ``items``: the K-th of N consecutive runs whose lengths differ by at most one. Every item is
    in exactly one chunk, whatever N is; with N = ceil(len / size) no chunk holds more than ``size`` items."""
    k, n = parse_chunk(chunk)
    return items[(k - 1) * len(items) // n: k * len(items) // n]


# --- the task ------------------------------------------------------------------------------------------------


def render_photo(graph_json: str, job: PhotoJob, options: RenderOptions, resume: bool, images: dict | None = None,
                 title: str = "", threads: dict | None = None) -> PhotoResult:
    """Render one photo of a batch (a Dask task, or one turn of the loop); never raises for the photo's own failure."""
    from .rendering import batch_error, render_file
    from .graph import loads

    if threads is not None:
        pin_threads(threads)
    try:
        graph = loads(graph_json, "batch graph")
        # Taken before the render reads the photo (a missing one is render_file's to report, in its words).
        stamp = fingerprint(graph, job.input, options, images) if resume and os.path.isfile(job.input) else None
        if stamp and is_done(job.output, stamp):
            return PhotoResult(job.input, job.output, "skipped")
        render_file(graph, job.input, job.output, stages=job.stages, max_size=options.max_size, bits=options.bits,
                    images=images, title=title, preview=options.preview, progress=threads is None)  # a worker: no bar
        if stamp:
            write_fingerprint(job.output, stamp)
    except Exception as error:  # noqa: BLE001  a batch goes on past any photo's failure, ours or not
        return PhotoResult(job.input, job.output, "failed", batch_error(job.input, error))
    return PhotoResult(job.input, job.output, "written")


def pin_threads(threads: dict) -> None:
    """Give OpenCV and mixmedia's kernels this worker's share of its machine's cores, so that the workers of one
    machine do not each start a thread per core. ``threads`` maps worker addresses to their share (see
    :func:`thread_shares`)."""
    import cv2
    from distributed import get_worker

    from ..engine.runtime.compiled import use_threads

    count = threads.get(get_worker().address, 1)
    cv2.setNumThreads(count)
    use_threads(count)


def fingerprint(graph, input_path: str, options: RenderOptions, images: dict | None = None) -> str:
    """A digest of everything an output is made from: the photo's bytes and all of :func:`graph_digest`."""
    digest = graph_digest(graph, vars(options), images)
    digest.update(file_digest(input_path).encode())
    return f"{FINGERPRINT_FORMAT} {digest.hexdigest()}\n"


def graph_digest(graph, options: dict, images: dict | None = None):
    """A running XXH3-128 digest of everything but the photo an output is made from: the graph (without its layout),
    the files and in-memory images its nodes read, the ``options`` (JSON-able), and mixmedia's version."""
    import json

    import xxhash

    from .rendering import graph_files

    digest = xxhash.xxh3_128()
    document = graph.to_dict()
    for node in document["nodes"]:
        node.pop("location", None)
    text = json.dumps({"graph": document["nodes"], "options": options, "version": mixmedia_version()}, sort_keys=True)
    digest.update(text.encode())
    for path in (path for _, path in graph_files(graph)):
        digest.update(file_digest(path).encode())
    for name in sorted(images or {}):
        digest.update(name.encode())
        digest.update(images[name].tobytes())
    return digest


def file_digest(path: str) -> str:
    import xxhash

    digest = xxhash.xxh3_128()
    with open(path, "rb") as handle:
        while block := handle.read(1 << 20):
            digest.update(block)
    return digest.hexdigest()


def mixmedia_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mixmedia")
    except PackageNotFoundError:
        return "unknown"


def fingerprint_path(output: str) -> Path:
    """The fingerprint file kept beside ``output``: ``.<name>.fingerprint``."""
    target = Path(output)
    return target.with_name(f".{target.name}.fingerprint")


def is_done(output: str, stamp: str) -> bool:
    marker = fingerprint_path(output)
    return Path(output).is_file() and marker.is_file() and marker.read_text(encoding="utf-8", errors="replace") == stamp


def write_fingerprint(output: str, stamp: str) -> None:
    """Written after the output (both atomically): a batch killed between the two renders that photo again."""
    from ..engine.io.files import write_bytes_atomically

    write_bytes_atomically(fingerprint_path(output), stamp.encode())


def remove_part_files(outputs: list[str], made_before: float | None = None) -> None:
    """The part files a worker killed while writing left beside the outputs (``.<name>.<random>.part``), those made
    before ``made_before`` (the run's start; default now): a part file lives only while its file is written, so a newer
    one is another run's, writing into the same folder now."""
    made_before = time.time() if made_before is None else made_before
    for output in outputs:
        target = Path(output)
        for name in (target.name, fingerprint_path(output).name):
            for part in target.parent.glob(f".{glob.escape(name)}.*.part"):
                try:
                    if part.stat().st_mtime < made_before:
                        part.unlink()
                except FileNotFoundError:
                    pass


# --- where the tasks run -------------------------------------------------------------------------------------


def run_here(graph_json: str, jobs: list[PhotoJob], options: RenderOptions, resume: bool, images, report) -> list[PhotoResult]:
    results = []
    with PhotoBar(len(jobs)) as bar:
        for number, job in enumerate(jobs, 1):
            title = f"[{number}/{len(jobs)}] {Path(job.input).name}" if len(jobs) > 1 else ""
            results.append(finished(render_photo(graph_json, job, options, resume, images, title), bar, report))
    return results


def run_on_dask(client, graph_json: str, jobs: list[PhotoJob], options: RenderOptions, resume: bool, report) -> list[PhotoResult]:
    """One task per photo on ``client``'s cluster, in completion order. A photo whose workers kept dying (Dask's
    ``allowed-failures``) is a failure of that photo."""
    from distributed import as_completed

    threads = thread_shares(client)
    futures = {client.submit(render_photo, graph_json, job, options, resume, threads=threads, pure=False,
                             key=f"mixmedia-{index}-{Path(job.input).name}-{os.getpid()}-{id(jobs):x}"): job
               for index, job in enumerate(jobs)}
    results = []
    with PhotoBar(len(jobs)) as bar:
        for future in as_completed(futures):
            job = futures[future]
            try:
                result = future.result()
            except Exception as error:  # noqa: BLE001  KilledWorker, or the cluster could not run the task at all
                result = PhotoResult(job.input, job.output, "failed", f"{job.input}: {error.__class__.__name__}: {error}"[:300])
            results.append(finished(result, bar, report))
    return results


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
    """An embedded cluster of ``workers`` processes, one thread each, their libraries' thread pools limited to their
    share of the cores (the environment is set before each worker process starts)."""
    import logging

    from distributed import Client, LocalCluster

    import dask

    share = str(max(1, machine.usable_cores() // workers))
    env = {name: share for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")}
    # Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536, which turns off glibc's adaptive mmap threshold: every large
    # array becomes a fresh mapping, zeroed page by page (240,000 page faults and a third more CPU per 1 MP photo,
    # measured); and its workers sample their own stacks every 10 ms (a profiler we do not look at).
    settings = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None, "distributed.worker.profile.enabled": False}
    with dask.config.set(settings), LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                    dashboard_address=None, silence_logs=logging.ERROR, env=env) as cluster, \
            Client(cluster) as client:
        yield client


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
    """``workers``, but no more than the cores this process may use (each worker is a process of its own)."""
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


def finished(result: PhotoResult, bar: PhotoBar, report) -> PhotoResult:
    bar.count(result)
    if report is not None:
        report(result)
    return result


class PhotoBar:
    """One terminal bar over the photos of a batch, with the failures counted (tqdm; silent when stderr is no terminal)."""

    def __init__(self, total: int):
        from tqdm import tqdm

        self._bar = tqdm(total=total, unit="photo", file=sys.stderr, disable=None, desc="photos")
        self._failed = 0

    def count(self, result: PhotoResult) -> None:
        self._failed += result.status == "failed"
        if self._failed:
            self._bar.set_postfix(failed=self._failed)
        self._bar.update(1)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._bar.close()
