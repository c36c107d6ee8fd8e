"""OpenEXR files: multilayer files of named passes of 32-bit float pixels, as Blender writes and reads them, and a
render read as a photo (:func:`read_photo`).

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


def read_photo(path: str | os.PathLike) -> np.ndarray:
    """The picture of an OpenEXR file as H×W×C float32 (C: 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA), its values as stored
    (scene-linear, as a render writes them). The picture is the file's ``R G B`` (or ``Y``) channels, else a layer's
    ``Combined`` pass (Blender's multilayer render), else the only layer with ``R G B``; its ``A`` comes with it."""
    OpenEXR = _openexr()
    try:
        parts = OpenEXR.File(str(path), separate_channels=True).parts
        channels = {name: channel.pixels for part in parts for name, channel in part.channels.items()}
    except Exception as error:  # noqa: BLE001  the binding raises plain RuntimeErrors for unreadable files
        raise MixmediaError(f"{path}: not a readable OpenEXR file ({str(error).splitlines()[0][:120] if str(error) else 'corrupt'})") from None
    if not channels or any(plane is None for plane in channels.values()):
        raise MixmediaError(f"{path}: the OpenEXR file is truncated or corrupt (its pixels could not be decoded)")
    prefix = _picture_prefix(channels, path)
    names = [prefix + c for c in ("R", "G", "B", "A") if prefix + c in channels] if prefix + "R" in channels else \
        [prefix + c for c in ("Y", "A") if prefix + c in channels]
    planes = [channels[name] for name in names]
    if any(plane.ndim != 2 or plane.shape != planes[0].shape for plane in planes):
        raise MixmediaError(f"{path}: the channels {', '.join(names)} are not full-resolution pixel planes of one size")
    return np.dstack([np.asarray(plane, np.float32) for plane in planes])


def _picture_prefix(channels: Mapping[str, np.ndarray], path) -> str:
    """The channel-name prefix of the file's picture ('' for plain ``R G B``; ``<layer>.Combined.`` for Blender's)."""
    if {"R", "G", "B"} <= channels.keys() or "Y" in channels:
        return ""
    owners = sorted({name.rpartition(".")[0] for name in channels if name.endswith(".R")
                     and {name[:-1] + "G", name[:-1] + "B"} <= channels.keys()})
    combined = [owner for owner in owners if owner.rpartition(".")[2] == COMBINED]
    if combined or len(owners) == 1:
        return (combined or owners)[0] + "."
    found = ", ".join(sorted(channels)[:8]) + (" …" if len(channels) > 8 else "")
    raise MixmediaError(f"{path}: no picture to paint among its channels ({found}): mixmedia reads R G B (or Y), or a "
                        f"layer's {COMBINED} pass")
