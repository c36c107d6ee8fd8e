"""What a resumed run trusts: a fingerprint beside each output of the photo, the graph and the options it was made
from (written after the output, both atomically), and the part files a killed run left, cleared."""

from __future__ import annotations

import glob
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .batch import RenderOptions


#: Written into every fingerprint, so that a newer mixmedia renders again rather than trusting an older output.
FINGERPRINT_FORMAT = "mixmedia-fingerprint 2"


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
    from ...engine.io.files import write_bytes_atomically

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
