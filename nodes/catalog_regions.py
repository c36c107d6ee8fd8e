"""The Region Kinds node: what each region of the photo is (sky, skin, foliage, built things …), for choosing its medium.

Declared apart from :mod:`.catalog`, which imports it, so that each stays one concern; a thin call into
:func:`engine.segment.regions.region_kinds`.
"""

from __future__ import annotations

from ..engine.params import Param
from ..engine.segment.regions import KINDS, region_kinds
from .declaration import Socket, declare
from .sockets import IMAGE, LEVELS, MASK, LevelMap

#: What each kind's mask holds, and the medium the ``auto`` preset gives it (a socket's tooltip: Blender keeps 63 characters).
KIND_HELP = {
    "flat": "plain walls, blurred backdrops, still water (washes)",
    "sky": "flat, blue or pale grey, up to the frame's top (washes)",
    "skin": "the faces linked and skin touching them (soft washes)",
    "form": "moderate texture, not foliage nor built (paint)",
    "texture": "dense fine marks every way: foliage, fur (broken strokes)",
    "structure": "straight lines at right angles: buildings (line)",
}

REGION_PARAMS = (
    Param("flat_texture", "float", 0.02, "fine texture (luma units, windowed) below which an area is flat", min=0.0, max=0.5),
    Param("rough_texture", "float", 0.022, "fine texture above which dense marks in every direction are foliage or fur",
          min=0.0, max=0.5),
    Param("line_cover", "float", 0.15, "share of an area on long straight segments from which a textured area is built",
          min=0.0, max=1.0),
    Param("min_area", "float", 0.004, "pieces smaller than this fraction of the picture join the kind around them "
          "(faces excepted; 0 keeps every piece)", min=0.0, max=0.05),
    Param("smoothing", "float", 0.5, "window of the majority vote that rounds the regions, in cue windows (0: none)",
          min=0.0, max=4.0),
)


@declare("region_kinds", "Region Kinds", "Segment",
         "What each region is, from its colour, texture and straight lines: one mask per kind, and the kinds as levels.",
         inputs=[Socket("image", IMAGE), Socket("faces", LEVELS, "face levels from a Face Mask node: skin", required=False)],
         outputs=[Socket("levels", LEVELS, ", ".join(f"{k} {name}" for k, name in enumerate(KINDS)))]
         + [Socket(name, MASK, KIND_HELP[name]) for name in KINDS],
         params=REGION_PARAMS, across_frames="kinds")
def region_kinds_node(inputs, context, **params):
    return kind_outputs(region_kinds(inputs["image"], facial_areas(inputs), **params))


def facial_areas(inputs: dict):
    """bool H×W: the facial areas of the Face Mask levels linked to the node, or None."""
    faces = inputs.get("faces")
    return None if faces is None else faces.labels > 0


def kind_outputs(labels) -> dict:
    """The node's outputs from its kinds (uint8 H×W labels indexing KINDS): the levels and one mask per kind."""
    return {"levels": LevelMap(labels, len(KINDS)), **{name: labels == k for k, name in enumerate(KINDS)}}
