"""Batches of photos: one task per photo, run in a loop here or on a Dask cluster.

>>> from mixmedia import nodes
>>> nodes.render_batch(nodes.load_preset("default"), ["a.jpg", "b.jpg"], "renders/")             # a loop, here
>>> nodes.render_batch(graph, photos, "renders/", workers=2)                   # an embedded local cluster
>>> nodes.render_batch(graph, photos, "renders/", client=Client("tcp://host:8786"))        # an existing cluster

A task takes paths and returns paths: the worker reads the photo, renders it and writes the output
itself (atomically, through the same :func:`~mixmedia.nodes.apps.rendering.render_file` as ``mixmedia render``),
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
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from ...engine.errors import MixmediaError
from .dask_cluster import local_client, local_workers, thread_shares
from .progress import CountBar
from .resume import fingerprint, is_done, remove_part_files, write_fingerprint

#: Files a folder given as photos contributes (in name order).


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
    from ..graph import from_dict

    copy = from_dict(graph.to_dict())
    for node_id, path in graph_files(copy):
        copy.nodes[node_id].params["path"] = os.path.abspath(path)
    return copy


def photo_paths(patterns, every_one_names_a_photo: bool = False) -> list[str]:
    """The photos that ``patterns`` name, in order and each once: a folder stands for its photos (by name), a pattern
    with ``*``, ``?`` or ``[`` for the files it matches (sorted), anything else for itself. This is how a farm's tasks,
    which get no shell, find their photos; the same list on every machine gives every chunk the same photos.
    ``every_one_names_a_photo``: a folder or pattern that names none is an error (a farm's job counts them instead)."""
    found: list[str] = []
    for pattern in [patterns] if isinstance(patterns, (str, os.PathLike)) else patterns:
        named = photos_named(str(pattern))
        if not named and every_one_names_a_photo:
            raise MixmediaError(f"{pattern}: names no photo (.png, .jpg, .tif or .exr)")
        found += named
    return list(dict.fromkeys(found))


def photos_named(pattern: str) -> list[str]:
    from ...engine.io.images import READABLE

    if os.path.isdir(pattern):
        return sorted(str(p) for p in Path(pattern).iterdir() if p.suffix.lower() in READABLE and p.is_file())
    if glob.has_magic(pattern) and not os.path.isfile(pattern):
        return sorted(p for p in glob.glob(pattern) if os.path.isfile(p))
    return [pattern]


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


#: The stop of each batch running on Dask, by its key: the worker threads of an embedded cluster, which live in this
#: process, see it between nodes, so that a stopped batch ends at its photos' next node and not at their end (a worker
#: process elsewhere finds no stop here; its tasks are cancelled by the scheduler).
_STOPS: dict[str, threading.Event] = {}


def render_photo(graph_json: str, job: PhotoJob, options: RenderOptions, resume: bool, images: dict | None = None,
                 title: str = "", threads: dict | None = None, batch: str = "") -> PhotoResult:
    """Render one photo of a batch (a Dask task, or one turn of the loop); never raises for the photo's own failure."""
    from .rendering import batch_error, render_file
    from ..graph import loads

    stop = _STOPS.get(batch)
    if stop is not None and stop.is_set():
        return PhotoResult(job.input, job.output, "failed", f"{job.input}: the batch was stopped")
    if threads is not None:
        pin_threads(threads)
    try:
        graph = loads(graph_json, "batch graph")
        # Taken before the render reads the photo (a missing one is render_file's to report, in its words).
        stamp = fingerprint(graph, job.input, options, images) if resume and os.path.isfile(job.input) else None
        if stamp and is_done(job.output, stamp):
            return PhotoResult(job.input, job.output, "skipped")
        render_file(graph, job.input, job.output, stages=job.stages, max_size=options.max_size, bits=options.bits,
                    images=images, title=title, preview=options.preview, progress=threads is None, stop=stop)  # a worker: no bar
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

    from ...engine.runtime import machine
    from ...engine.runtime.compiled import use_threads

    count = threads.get(get_worker().address, 1)
    cv2.setNumThreads(count)
    use_threads(count)
    machine.reuse_freed_memory()  # a `dask worker` started by hand has its nanny's MALLOC_TRIM_THRESHOLD_


# --- where the tasks run -------------------------------------------------------------------------------------


def run_here(graph_json: str, jobs: list[PhotoJob], options: RenderOptions, resume: bool, images, report) -> list[PhotoResult]:
    results = []
    with CountBar(len(jobs), "photo") as bar:
        for number, job in enumerate(jobs, 1):
            title = f"[{number}/{len(jobs)}] {Path(job.input).name}" if len(jobs) > 1 else ""
            results.append(finished(render_photo(graph_json, job, options, resume, images, title), bar, report))
    return results


def run_on_dask(client, graph_json: str, jobs: list[PhotoJob], options: RenderOptions, resume: bool, report) -> list[PhotoResult]:
    """One task per photo on ``client``'s cluster, in completion order. A photo whose workers kept dying (Dask's
    ``allowed-failures``) is a failure of that photo."""
    from distributed import as_completed

    threads = thread_shares(client)
    batch = f"{os.getpid()}-{id(jobs):x}"
    _STOPS[batch] = threading.Event()
    futures = {client.submit(render_photo, graph_json, job, options, resume, threads=threads, batch=batch, pure=False,
                             key=f"mixmedia-{index}-{Path(job.input).name}-{batch}"): job
               for index, job in enumerate(jobs)}
    results = []
    try:
        with CountBar(len(jobs), "photo") as bar:
            for future in as_completed(futures):
                job = futures[future]
                try:
                    result = future.result()
                except Exception as error:  # noqa: BLE001  KilledWorker, or the cluster could not run the task at all
                    result = PhotoResult(job.input, job.output, "failed", f"{job.input}: {error.__class__.__name__}: {error}"[:300])
                results.append(finished(result, bar, report))
    except BaseException:  # Ctrl-C or a termination: the photos being rendered stop at their next node
        _STOPS[batch].set()
        client.cancel(list(futures))
        raise
    finally:
        _STOPS.pop(batch)
    return results


def finished(result: PhotoResult, bar: CountBar, report) -> PhotoResult:
    bar.count(failed=result.status == "failed")
    if report is not None:
        report(result)
    return result
