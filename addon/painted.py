"""The Painted Levels node: a segmentation the user painted, read back as a level map.

Bake a level map with one palette colour per level (:func:`mixmedia.nodes.preview.level_palette`),
paint over it in Blender's Image Editor (or any paint program), and this node turns every pixel
back into the level of the nearest palette colour.

It is declared here in the node layer's own style (a NodeType) because nodes/ belongs to the node
layer; it should move to ``nodes/catalog.py``, and :data:`HOST_IMAGES` should become a field of
``RunContext`` (named images a host application binds to a run).
"""

from __future__ import annotations

import numpy as np

from mixmedia import engine
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.imageio import check_image
from mixmedia.engine.params import Param
from mixmedia.nodes import NODE_TYPES, LevelMap, NodeType, Socket, register
from mixmedia.nodes.catalog import _input_fingerprint as file_fingerprint  # a file's path, size and mtime
from mixmedia.nodes.catalog import image_key
from mixmedia.nodes.preview import level_palette
from mixmedia.nodes.sockets import LEVELS

TYPE_ID = "painted_levels"
#: Images a host application binds by name before a run (Blender: pixels of ``bpy.data.images``).
HOST_IMAGES: dict[str, np.ndarray] = {}

PARAMS = (
    Param("image", "string", "", "name of the painted image the host binds to the run (in Blender: an image in the file)"),
    Param("path", "string", "", "painted image file, used when no image name is given"),
    Param("count", "int", 3, "number of levels painted, i.e. palette colours", min=1, max=8),
)


def labels_from_colors(rgb: np.ndarray, count: int) -> np.ndarray:
    """uint8 H×W: for each pixel, the level whose palette colour is nearest (squared RGB distance)."""
    palette = level_palette(count)
    distances = ((rgb[:, :, None, :] - palette[None, None]) ** 2).sum(axis=3)
    return distances.argmin(axis=2).astype(np.uint8)


def _painted_pixels(params) -> np.ndarray:
    name, path = params["image"], params["path"]
    if name:
        if name not in HOST_IMAGES:
            raise MixmediaError(f"no painted image named {name!r} is bound to this run (set a path to read a file instead)")
        return HOST_IMAGES[name]
    if not path:
        raise MixmediaError("choose the painted image, or set the path of a painted image file")
    return engine.read(path).rgb


def _fingerprint(params, context) -> str:
    name = params["image"]
    if name:
        return image_key(HOST_IMAGES[name]) if name in HOST_IMAGES else f"{name}:unbound"
    return file_fingerprint({"path": params["path"]}, context)


def run(inputs, params, context):
    rgb = check_image(_painted_pixels(params), "painted image")
    return {"levels": LevelMap(labels_from_colors(rgb, params["count"]), params["count"])}


NODE_TYPE = NodeType(id=TYPE_ID, label="Painted Levels", category="Input",
                     help="A level map painted by hand: each pixel takes the level of the nearest palette colour.",
                     run=run, outputs=(Socket("levels", LEVELS),), params=PARAMS, fingerprint=_fingerprint)

if TYPE_ID not in NODE_TYPES:  # the installed extension and a development copy may both be imported
    register(NODE_TYPE)
