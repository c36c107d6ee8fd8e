"""mixmedia's engine: the image algorithms, numpy arrays in and out, no graph and no Blender.

The stages, in the order of Brooks' method:
:func:`detail_map` → :func:`cluster` → :func:`close_levels` → :mod:`filters` → :func:`fuse`
→ :func:`color_mix`; portraits add :func:`face_mask`.

Each name is imported on first use (PEP 562): SciPy and numba take about a second
to import, and a command that lists nodes or reads a photo should not pay for them.
"""

from __future__ import annotations

import importlib

from .errors import MixmediaError

#: name -> the module it is defined in
_HOMES = {
    "Picture": "io.images", "read": "io.images", "write": "io.images",
    "blend": "fusion.blend", "close_levels": "segment.morphology", "cluster": "segment.cluster", "color_mix": "color",
    "detail_map": "segment.detail", "face_mask": "face", "fuse": "fusion.fuse", "fuse_all": "fusion.fuse",
}
_SUBPACKAGES = ("filters", "face", "io", "params", "errors", "runtime", "segment", "fusion", "poisson", "marks")


def __getattr__(name: str):
    if name in _HOMES:
        value = getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOMES, *_SUBPACKAGES})


__all__ = ["MixmediaError", "Picture", "blend", "close_levels", "cluster", "color_mix", "detail_map", "face_mask", "filters", "fuse",
           "fuse_all", "read", "write"]
