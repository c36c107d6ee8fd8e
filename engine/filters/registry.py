"""The filter registry: each artistic filter declares itself once with :func:`register`.

A filter is an array-in/array-out function ``fn(rgb, **params) -> rgb``: float32 H×W×3 sRGB in
[0, 1] in, the same shape and dtype out, its input never modified. Parameters declared with
``length=True`` arrive in pixels of the actual image (see :mod:`mixmedia.engine.params`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import MixmediaError
from ..params import Param, resolve, scale_lengths


@dataclass(frozen=True)
class FilterSpec:
    name: str
    label: str
    help: str
    params: tuple[Param, ...]
    function: Callable[..., np.ndarray]
    #: Whether a sequence may paint the pixels new to a frame on crops around them: the filter paints a crop as it
    #: paints those pixels of the whole frame, or its whole painting changes with the rest of the frame anyway (strokes
    #: laid in one random sequence over it). Otherwise (patterns laid from the image's corner, tone set by statistics of
    #: the whole image) a crop would not match the marks around it that a still camera keeps, and it is painted whole.
    crops: bool = False

    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self.params}

    def paint(self, rgb: np.ndarray, values: Mapping[str, Any]) -> np.ndarray:
        """The filter on ``rgb`` with ``values`` already resolved and checked, lengths in pixels of ``rgb`` (what
        :func:`apply` and a filter node, whose node layer resolves and scales them, call)."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.float32:
            raise MixmediaError(f"filter {self.name!r}: expected a float32 H×W×3 image, got {rgb.dtype} {rgb.shape}")
        low, high = (rgb.min(), rgb.max()) if rgb.size else (0.0, 0.0)  # NaN or infinity, if any, is one of them
        if not (np.isfinite(low) and np.isfinite(high)):
            raise MixmediaError(f"filter {self.name!r}: the image has pixels that are not numbers (NaN or infinite)")
        if low < 0.0 or high > 1.0:
            rgb = np.clip(rgb, 0.0, 1.0)  # e.g. the overshoot of a bicubic resize; filters assume [0, 1]
        out = self.function(rgb, **values)
        if out.shape != rgb.shape:
            raise RuntimeError(f"filter {self.name!r} returned shape {out.shape} for input {rgb.shape}")
        return np.clip(out, 0.0, 1.0, out=np.ascontiguousarray(out, dtype=np.float32))


FILTERS: dict[str, FilterSpec] = {}


def register(name: str, label: str, help: str, params: Sequence[Param] = (), crops: bool = False):
    """Decorator: declare ``function`` as the filter ``name`` with its parameters (and :attr:`FilterSpec.crops`)."""

    def decorate(function):
        if name in FILTERS:
            raise RuntimeError(f"filter {name!r} registered twice")
        FILTERS[name] = FilterSpec(name, label, help, tuple(params), function, crops)
        return function

    return decorate


def get(name: str) -> FilterSpec:
    try:
        return FILTERS[name]
    except KeyError:
        raise MixmediaError(f"unknown filter {name!r} (valid: {', '.join(sorted(FILTERS))})") from None


def apply(name: str, rgb: np.ndarray, values: Mapping[str, Any] | None = None, *, pixel_lengths: bool = False) -> np.ndarray:
    """Run filter ``name`` on ``rgb`` with ``values`` (defaults for the rest).

    Lengths are scaled to the image size unless ``pixel_lengths`` pins them in pixels.
    """
    spec = get(name)
    return spec.paint(rgb, scale_lengths(spec.params, resolve(spec.params, values or {}, f"filter {name!r}"), rgb.shape,
                                         pinned=pixel_lengths))
