"""The images a one-shot run of a large photo holds for later nodes, kept on disk while other nodes run.

In a run of the default preset the first fusion's result waits while the pencil paints, and the watercolour's while
the oil paints: an image's worth of memory each, beside a painting's own working set. Where a photo is too large for
two paintings' working sets within the memory budget (as :mod:`.overlap` judges it), such an image is written to a
temporary file before a node that does not read it runs, and read back into memory by the first node that does.
Writing and reading an image costs about as much as one pass over it; a node painting a large photo takes a hundred.
"""

from __future__ import annotations

import tempfile

import numpy as np

from ..engine.runtime import tiles
from .overlap import PAINTING_BYTES_PER_PIXEL

#: Arrays smaller than this stay in memory: writing them out saves too little.
LEAST_BYTES = 16 * 2**20


def worth_it(image) -> bool:
    """Whether a one-shot run on ``image`` (the photo bound to it; None: not known) keeps waiting images on disk: when
    two paintings of it do not fit well within the memory budget (then nodes run one at a time, :mod:`.overlap`)."""
    return image is not None and 2 * PAINTING_BYTES_PER_PIXEL * image.shape[0] * image.shape[1] > tiles.current_budget() / 4


class Spilled:
    """An array written to a temporary file (the system deletes it once closed), until :meth:`restore` reads it back."""

    def __init__(self, array: np.ndarray, handle):
        self.shape, self.dtype, self._file = array.shape, array.dtype, handle

    @classmethod
    def of(cls, array: np.ndarray) -> "Spilled | None":
        """``array`` on disk, or None where it cannot be written (a full disk, no temporary folder): it then stays."""
        try:
            handle = tempfile.TemporaryFile(prefix="mixmedia-spill-")
        except OSError:
            return None
        try:
            array.tofile(handle)  # in C order whatever the array's own
            handle.flush()
        except OSError:
            handle.close()
            return None
        return cls(array, handle)

    def restore(self) -> np.ndarray:
        """The array, read back into memory; the file is deleted."""
        try:
            self._file.seek(0)
            return np.fromfile(self._file, self.dtype).reshape(self.shape)
        finally:
            self._file.close()


def spill_idle(results: dict, reading: set, made: list, kept: list) -> None:
    """Write to disk, in ``results`` (node id -> {output name: value}), each large array that the node about to run does
    not read (``reading``: (node id, output name) pairs), made by a node of ``made``, and sharing no memory with any
    other value alive (another result, or one of ``kept``: what the run's caller holds): only then is its memory freed."""
    arrays = [(node_id, name, value) for node_id, outputs in results.items() for name, value in outputs.items()
              if isinstance(value, np.ndarray)]
    for node_id, name, value in arrays:
        if (node_id, name) in reading or node_id not in made or type(value) is not np.ndarray or value.nbytes < LEAST_BYTES:
            continue
        others = kept + [other for n, o, other in arrays if (n, o) != (node_id, name)]
        if any(other is value or np.may_share_memory(value, other) for other in others):
            continue
        spilled = Spilled.of(value)
        if spilled is not None:
            results[node_id][name] = spilled


def restore(results: dict, links) -> None:
    """Read back into ``results`` the spilled values of ``links`` ((node id, output name) pairs)."""
    for node_id, name in links:
        value = results.get(node_id, {}).get(name)
        if isinstance(value, Spilled):
            results[node_id][name] = value.restore()
