"""Bounded memory: array-in/array-out functions run over horizontal bands with halos, in a memory budget.

A function whose output at a pixel depends only on the input within ``halo`` px of it gives the
same result run band by band: each band is cut with ``halo`` rows of context above and below, run,
and only its own rows are kept. The band height follows from the budget (:func:`memory_budget`,
default :func:`default_budget`): the rows whose working set — ``bytes_per_pixel`` per pixel, the
function's temporaries included — fits in :data:`BAND_SHARE` of it. An image that fits runs whole, exactly as before.
"""

from __future__ import annotations

import contextlib
import contextvars
import re
from typing import TYPE_CHECKING, Callable, Iterator

from . import machine
from ..errors import MixmediaError

if TYPE_CHECKING:  # numpy is imported where bands are cut: a command line's --max-memory option costs no numpy import
    import numpy as np

_UNITS = {"": 1, "B": 1, "K": 2**10, "KB": 2**10, "M": 2**20, "MB": 2**20, "G": 2**30, "GB": 2**30, "T": 2**40, "TB": 2**40}
#: The share of the machine's memory a render takes by default: room for the rest of the machine.
DEFAULT_SHARE = 0.25
#: The share of the budget a band's working set may take: the rest is for the whole images alive meanwhile
#: (the photo, the layers not yet fused, the output being filled). Small: a few hundred rows of a 48-MP photo
#: at the default budget already run at full speed, and a band's memory comes on top of all those images.
BAND_SHARE = 1 / 32
#: Fewest rows a band is cut to, whatever the budget: below that the halos are most of the work.
MIN_BAND = 64

_budget: contextvars.ContextVar[int | None] = contextvars.ContextVar("memory_budget", default=None)
_spare: contextvars.ContextVar[tuple] = contextvars.ContextVar("spare_arrays", default=())
_process_budget: int | None = None  # set once for the process (`mixmedia render --max-memory`), seen by every thread


def parse_memory(text: str) -> int:
    """Bytes of a size written like ``2GB``, ``512M`` or ``1.5 GB`` (binary units)."""
    match = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([KMGT]?B?)\s*", str(text), re.IGNORECASE)
    if not match or float(match[1]) <= 0:
        raise MixmediaError(f"max memory: {text!r} is not a size like 2GB or 512MB")
    return int(float(match[1]) * _UNITS[match[2].upper()])


def default_budget() -> int:
    """The process's budget (:func:`limit_memory`), else :data:`DEFAULT_SHARE` of the machine's physical memory."""
    if _process_budget is not None:
        return _process_budget
    return int(DEFAULT_SHARE * machine.total_memory())


def limit_memory(limit: int | None) -> None:
    """Set the budget of every render of this process (None: back to the share of the machine)."""
    global _process_budget
    _process_budget = limit


def current_budget() -> int:
    """The memory budget in force: the innermost :func:`memory_budget`, else :func:`default_budget`."""
    budget = _budget.get()
    return default_budget() if budget is None else budget


@contextlib.contextmanager
def memory_budget(limit: int | None) -> Iterator[None]:
    """Run the block with ``limit`` bytes as the budget (None: the default)."""
    token = _budget.set(limit)
    try:
        yield
    finally:
        _budget.reset(token)


@contextlib.contextmanager
def spare(arrays) -> Iterator[None]:
    """Run the block with ``arrays`` given up by their owner: nothing else reads them any more, so the functions
    called may write their results over them (:func:`is_spare`) rather than into new image-size arrays."""
    token = _spare.set(tuple(arrays))
    try:
        yield
    finally:
        _spare.reset(token)


def is_spare(array) -> bool:
    """Whether ``array`` itself (not a view of it) was given up by its owner (:func:`spare`)."""
    return any(array is given for given in _spare.get())


def band_height(shape: tuple[int, ...], bytes_per_pixel: float, halo: int, share: float = BAND_SHARE) -> int:
    """Rows per band for a working set of ``bytes_per_pixel`` within ``share`` of the budget (all rows if it fits)."""
    height, width = shape[:2]
    rows = int(share * current_budget() / max(bytes_per_pixel * width, 1.0)) - 2 * halo
    return height if rows >= height else max(rows, MIN_BAND, halo)


def bands(height: int, band: int, halo: int) -> Iterator[tuple[slice, slice]]:
    """(rows read, the band's own rows within them) for bands of ``band`` rows with ``halo`` rows of context."""
    for top in range(0, height, band):
        bottom = min(top + band, height)
        start, stop = max(top - halo, 0), min(bottom + halo, height)
        yield slice(start, stop), slice(top - start, bottom - start)


def banded(function: Callable[..., np.ndarray], *images: np.ndarray, halo: int, bytes_per_pixel: float,
           band: int | None = None) -> np.ndarray:
    """``function(*images)``, computed band by band: the same wherever ``function`` reads no further than ``halo`` px.

    ``function`` maps arrays of one H×W (×C each) to one of the same H×W; ``bytes_per_pixel`` is its
    working set, inputs and output included. ``band`` forces the band height (tests), else
    :func:`band_height` picks it from the budget.
    """
    import numpy as np

    shape = images[0].shape
    if any(image.shape[:2] != shape[:2] for image in images):
        raise MixmediaError(f"banded: the images differ in size ({', '.join(str(i.shape[:2]) for i in images)})")
    band = band or band_height(shape, bytes_per_pixel, halo)
    if band >= shape[0]:
        return function(*images)
    out = None
    for read, own in bands(shape[0], band, halo):
        piece = function(*(image[read] for image in images))[own]
        if out is None:
            out = np.empty((shape[0],) + piece.shape[1:], piece.dtype)
        out[read.start + own.start:read.start + own.stop] = piece
    return out
