"""mixmedia's engine: the image algorithms, numpy arrays in and out, no graph and no Blender.

The stages, in the order of Brooks' method:
:func:`detail_map` → :func:`cluster` → :func:`close_levels` → :mod:`filters` → :func:`fuse`
→ :func:`color_mix`; portraits add :func:`face_mask`.

Each name is imported on first use (PEP 562): SciPy and numba take about a second
to import, and a command that lists nodes or reads a photo should not pay for them.
"""

from __future__ import annotations

import importlib
import sys
import types

from .errors import MixmediaError

#: name -> the module it is defined in
_HOMES = {
    "Picture": "imageio", "read": "imageio", "write": "imageio",
    "blend": "blend", "close_levels": "morphology", "cluster": "cluster", "color_mix": "color",
    "detail_map": "detail", "face_mask": "face", "fuse": "fuse", "fuse_all": "fuse",
}
_SUBPACKAGES = ("filters", "face", "imageio", "params", "errors", "compiled")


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


class _Engine(types.ModuleType):
    """Three functions share their module's name (``engine.blend`` is :func:`blend.blend`, as with
    eager imports); loading such a module must not put the module where the function is looked up."""

    def __setattr__(self, name: str, value) -> None:
        if isinstance(value, types.ModuleType) and name in _HOMES and _HOMES[name] == name:
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Engine


__all__ = ["MixmediaError", "Picture", "blend", "close_levels", "cluster", "color_mix", "detail_map", "face_mask", "filters", "fuse", "fuse_all", "read", "write"]
