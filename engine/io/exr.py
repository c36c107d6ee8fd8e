"""Multilayer OpenEXR files: named passes of 32-bit float pixels, as Blender writes and reads them.

A pass is an H×W array (one channel, ``V``) or H×W×3 / H×W×4 (``R G B`` / ``R G B A``). Its channels
are named ``<layer>.<pass>.<channel>``, Blender's own scheme for a render layer's passes: Blender
loads such a file as a multilayer image, and a compositor Image node showing it has one output per
pass (a pass called ``Combined`` is the node's *Image* output). Values are written as they are
given: the caller converts colour to scene-linear (:func:`mixmedia.engine.color.srgb_to_linear`).

Written with the OpenEXR library's own Python binding (``OpenEXR`` on PyPI): OpenCV writes only
unnamed single-layer files, and the format's channel lists, compression and line order are
better left to the reference implementation than to code of ours.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping

import numpy as np

from ..errors import MixmediaError

#: The render layer the passes belong to (the layer a compositor Image node offers).
LAYER = "mixmedia"
#: The pass Blender's Image node gives on its Image output.
COMBINED = "Combined"
_CHANNELS = {1: ("V",), 3: ("R", "G", "B"), 4: ("R", "G", "B", "A")}


def _openexr():
    try:
        import OpenEXR
    except ImportError:
        raise MixmediaError("writing OpenEXR needs the OpenEXR package (pip install OpenEXR)") from None
    return OpenEXR


def pass_channels(value: np.ndarray) -> np.ndarray:
    """``value`` as H×W×C float32 with C in 1, 3, 4."""
    array = np.asarray(value, np.float32)
    if array.ndim == 2:
        array = array[..., None]
    if array.ndim != 3 or array.shape[2] not in _CHANNELS:
        raise MixmediaError(f"an EXR pass is H×W, H×W×3 or H×W×4, got {array.shape}")
    return array


def encode_multilayer(passes: Mapping[str, np.ndarray], layer: str = LAYER) -> bytes:
    """The bytes of a multilayer OpenEXR file (32-bit float, ZIP compression) holding ``passes`` by name."""
    OpenEXR = _openexr()
    if not passes:
        raise MixmediaError("an EXR file needs at least one pass")
    channels, shape = {}, None
    for name, value in passes.items():
        if not name or "." in name:
            raise MixmediaError(f"EXR pass name {name!r}: must be non-empty and without dots (dots separate layer, pass and channel)")
        array = pass_channels(value)
        if shape is None:
            shape = array.shape[:2]
        elif array.shape[:2] != shape:
            raise MixmediaError(f"EXR pass {name!r} is {array.shape[1]}×{array.shape[0]} pixels, the others {shape[1]}×{shape[0]}")
        for k, channel in enumerate(_CHANNELS[array.shape[2]]):
            channels[f"{layer}.{name}.{channel}"] = np.ascontiguousarray(array[..., k])
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    stream = io.BytesIO()
    OpenEXR.File(header, channels).write(stream)
    return stream.getvalue()


def read_multilayer(path: str | os.PathLike, layer: str = LAYER) -> dict[str, np.ndarray]:
    """The passes of ``layer`` in a multilayer EXR file: name -> H×W (one channel) or H×W×C float32."""
    OpenEXR = _openexr()
    try:
        channels = OpenEXR.File(str(path), separate_channels=True).channels()
    except Exception as error:  # noqa: BLE001  the binding raises plain RuntimeErrors for unreadable files
        raise MixmediaError(f"{path}: not a readable OpenEXR file ({str(error).splitlines()[0][:120]})") from None
    grouped: dict[str, dict[str, np.ndarray]] = {}
    for full_name, channel in channels.items():
        owner, _, channel_name = full_name.rpartition(".")
        layer_name, _, pass_name = owner.partition(".")
        if layer_name == layer and pass_name:
            grouped.setdefault(pass_name, {})[channel_name] = channel.pixels
    passes = {}
    for name, found in grouped.items():
        order = next((names for names in reversed(_CHANNELS.values()) if set(names) == set(found)), sorted(found))
        passes[name] = found[order[0]] if len(order) == 1 else np.dstack([found[c] for c in order])
    return passes
