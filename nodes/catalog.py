"""The built-in node types: one declaration each, a thin call into the engine.

One filter node type per registered filter (``filter.<name>``) is generated from the filter
registry, so a filter added to ``engine/filters`` is a node with no code here. A run function takes
its parameters as keyword arguments, checked and with lengths in pixels of its image
(:meth:`.node_type.NodeType.arguments`); none of them scales or checks a parameter itself.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .. import engine
from ..engine import face, filters, poisson
from ..engine.runtime import machine, tiles
from ..engine.fusion.blend import BLEND_WIDTH, seam_distance
from ..engine.color import mix_lab, rgb_to_lab
from ..engine.errors import MixmediaError
from ..engine.fusion.fuse import FUSE_METHOD, TEXTURE_FADE, fuse_all
from ..engine.io.images import check_image
from ..engine.segment.morphology import TOP_LEVEL_GROWTH, merge_islands
from ..engine.params import Param, seed_param
from .pictures import level_palette
from .fingerprints import image_key
from .declaration import DETAIL_MAP, FILTER_PREFIX, IMAGE_INPUT, PAINTED_LEVELS, NodeType, Socket, declare, register
from .sockets import DETAIL, IMAGE, LEVELS, MASK, LevelMap


def _input_fingerprint(params, context) -> str:
    path = params["path"]
    if not path:
        return context.image_key
    try:
        stat = os.stat(path)
    except OSError:
        return f"{path}:missing"
    return f"{os.path.abspath(path)}:{stat.st_size}:{stat.st_mtime_ns}"


@declare(IMAGE_INPUT, "Image", "Input", "The photo: a file, or the image the run is given (path left empty).",
         outputs=[Socket("image", IMAGE)],
         params=[Param("path", "string", "", "image file to read; empty = the image given to the render")],
         fingerprint=_input_fingerprint)
def image_input(inputs, context, *, path: str):
    if path:
        return {"image": read_file(path)}
    if context.image is None:
        raise MixmediaError("Image node: no path is set and the render was given no image")
    return {"image": context.image}


def read_file(path: str) -> np.ndarray:
    """The image file a node's ``path`` names, refused clearly if it was written for another system (a preset or .blend
    made on Windows and rendered on a Linux farm)."""
    problem = machine.foreign_path_problem(path)
    if problem:
        raise MixmediaError(f"path {path} {problem}: give a path relative to where the render runs (in Blender, make "
                            "paths relative to the .blend: File > External Data > Make Paths Relative)")
    return engine.read(path).rgb


def labels_from_colors(rgb: np.ndarray, count: int) -> np.ndarray:
    """uint8 H×W: for each pixel, the level whose palette colour is nearest (squared RGB distance)."""
    palette = level_palette(count)
    distances = ((rgb[:, :, None, :] - palette[None, None]) ** 2).sum(axis=3)
    return distances.argmin(axis=2).astype(np.uint8)


def _painted_fingerprint(params, context) -> str:
    name = params["image"]
    if name:
        return image_key(context.images[name]) if name in context.images else f"{name}:unbound"
    return _input_fingerprint(params, context)


@declare(PAINTED_LEVELS, "Painted Levels", "Input",
         "A level map painted by hand (over a baked one): each pixel takes the level of the nearest palette colour.",
         outputs=[Socket("levels", LEVELS)],
         params=[Param("image", "string", "", "name of the painted image bound to the run (in Blender: an image in the file)"),
                 Param("path", "string", "", "painted image file, used when no image name is given"),
                 Param("count", "int", 3, "number of levels painted, i.e. palette colours", min=1, max=8)],
         fingerprint=_painted_fingerprint)
def painted_levels(inputs, context, *, image: str, path: str, count: int):
    if image:
        if image not in context.images:
            raise MixmediaError(f"no painted image named {image!r} is bound to this run (set a path to read a file instead)")
        rgb = context.images[image]
    elif path:
        rgb = read_file(path)
    else:
        raise MixmediaError("choose the painted image, or set the path of a painted image file")
    rgb = check_image(rgb, "painted image")
    if context.image is not None and rgb.shape[:2] != context.image.shape[:2]:
        (h, w), (ph, pw) = rgb.shape[:2], context.image.shape[:2]
        raise MixmediaError(f"the painted levels are {w}×{h} pixels but the photo is {pw}×{ph}: paint over a level map baked "
                            "from this photo (or render at its size)")
    return {"levels": LevelMap(labels_from_colors(rgb, count), count)}


@declare(DETAIL_MAP, "Detail Map", "Segment", "How much local detail each pixel has: Σ |Laplacian pyramid levels|.",
         inputs=[Socket("image", IMAGE)], outputs=[Socket("detail", DETAIL)],
         params=[Param("levels", "int", 4, "Laplacian pyramid levels summed", min=1, max=10)])
def detail_map(inputs, context, *, levels: int):
    return {"detail": engine.detail_map(inputs["image"], levels)}


@declare("cluster", "Cluster", "Segment",
         "Split the detail map into levels with a 1-D Gaussian mixture, low detail first; faces, if linked, become the top levels.",
         inputs=[Socket("detail", DETAIL), Socket("faces", LEVELS, "face levels from a Face Mask node: never split by detail", required=False)],
         outputs=[Socket("levels", LEVELS)],
         params=[Param("count", "int", 3, "number of detail levels", min=1, max=8),
                 seed_param("seed of the subsample the mixture is fitted on")],
         across_frames="levels")
def cluster(inputs, context, *, count: int, seed: int):
    n = count
    faces: LevelMap | None = inputs.get("faces")
    if faces is None or not faces.labels.any():
        return {"levels": LevelMap(engine.cluster(inputs["detail"], n, seed=seed), n)}
    return {"levels": faces_on_top(engine.cluster(inputs["detail"], n, mask=faces.labels == 0, seed=seed), n, faces)}


def faces_on_top(labels: np.ndarray, count: int, faces: LevelMap) -> LevelMap:
    """``count`` detail levels ``labels`` with the face levels of ``faces`` laid on top of them (the Cluster node's
    levels of a portrait: the faces are never split by detail)."""
    on_face = faces.labels > 0
    return LevelMap(np.where(on_face, count - 1 + faces.labels, labels).astype(labels.dtype), count + faces.count - 1,
                    face_level=count)


CLOSE_PARAMS = (
    Param("radius", "int", 12, "disk radius of the closing (the paper: 5 px on a 0.17 MP image)", min=0, max=200, length=True),
    Param("min_area", "float", 0.004, "pieces of a level smaller than this fraction of the picture take the level around "
          "them, too few marks to read as a medium (faces excepted; 0 keeps every piece)", min=0.0, max=0.05),
)


@declare("close", "Close", "Segment",
         "Morphological closing of each level, recursively, so regions are paintable shapes; pieces too small to paint are merged.",
         inputs=[Socket("levels", LEVELS)], outputs=[Socket("levels", LEVELS)], params=CLOSE_PARAMS)
def close(inputs, context, *, radius: int, min_area: float):
    levels = inputs["levels"]
    min_pixels = min_area * levels.labels.size
    if levels.face_level is None:
        closed = merge_islands(close_in_bands(levels.labels, levels.count, radius), min_pixels)
        return {"levels": LevelMap(closed, levels.count)}
    # Only the detail levels are closed and merged; face levels stay exactly as detected.
    closed = close_in_bands(levels.labels, levels.face_level, radius)
    on_face = levels.labels >= levels.face_level
    closed[on_face] = levels.labels[on_face]
    return {"levels": LevelMap(merge_islands(closed, min_pixels, keep=on_face), levels.count, levels.face_level)}


#: The closing cascade's working set: the level maps in and out, and per level a mask, two distance maps and their thresholds.
CLOSE_BYTES_PER_PIXEL = 16


def close_reach(radius: float) -> int:
    """Rows of context a band of the closing cascade needs: its closing (the top level's the widest) and opening
    each dilate and erode once, by thresholds of chamfer distances (a tenth over the Euclidean, for safety)."""
    return math.ceil(1.1 * (2 * TOP_LEVEL_GROWTH * radius + 2 * radius)) + 2


def close_in_bands(labels: np.ndarray, count: int, radius: float, band: int | None = None) -> np.ndarray:
    """:func:`engine.close_levels` in bands of the memory budget (the same level map: the halo is its reach)."""
    return tiles.banded(lambda rows: engine.close_levels(rows, count, radius), labels, halo=close_reach(radius),
                        bytes_per_pixel=CLOSE_BYTES_PER_PIXEL, band=band)


FACE_NODE_PARAMS = face.FACE_PARAMS + (
    Param("separate", "bool", False, "each face as its own level (off: all faces form one level)"),
)


@declare("face_mask", "Face Mask", "Portrait",
         "The facial area (skin from forehead to chin, cheek to cheek) of every face found; none found: no face level.",
         inputs=[Socket("image", IMAGE)],
         outputs=[Socket("mask", MASK, "union of the faces"), Socket("faces", LEVELS, "0 = no face, 1 … = the face levels")],
         params=FACE_NODE_PARAMS, scales_lengths=False,  # engine.face takes its lengths at 1 MP and scales them
         across_frames="faces")
def face_mask(inputs, context, *, separate: bool, **detection):
    """``detection``: the keywords of :data:`engine.face.FACE_PARAMS`, passed on as they are."""
    masks = face.face_masks(inputs["image"], **detection)
    if not masks and detection["fallback"]:
        fallback = face.face_mask(inputs["image"], **detection)
        masks = [fallback] if fallback is not None and fallback.any() else []
    labels = np.zeros(inputs["image"].shape[:2], np.uint8)
    for k, mask in enumerate(masks):
        labels[mask] = k + 1 if separate else 1
    return face_outputs(labels, 1 + (len(masks) if separate else min(1, len(masks))))


def face_outputs(labels: np.ndarray, count: int) -> dict:
    """A Face Mask node's outputs for face ``labels`` (0 = no face) with their LevelMap ``count`` (what a sequence
    gives the node in place of a detection, too)."""
    return {"mask": labels > 0, "faces": LevelMap(labels, count)}


@declare("level_mask", "Level Mask", "Segment", "The region of one level (or of it and every level above), as a mask.",
         inputs=[Socket("levels", LEVELS)], outputs=[Socket("mask", MASK)],
         params=[Param("level", "int", 1, "level number, 0 = lowest detail", min=0, max=15),
                 Param("mode", "choice", "at_or_above", "this level only, or this level and all above it", choices=("at_or_above", "equal"))])
def level_mask(inputs, context, *, level: int, mode: str):
    labels = inputs["levels"].labels
    mask = labels >= level if mode == "at_or_above" else labels == level
    return {"mask": mask}


FUSE_PARAMS = (
    FUSE_METHOD,
    BLEND_WIDTH,
    TEXTURE_FADE,
)


def _preview_fingerprint(params, context) -> str:
    return "preview" if context.preview else ""


@declare("poisson_fuse", "Poisson Fuse", "Fuse",
         "Fuse the source into the base over the mask in the gradient domain (one stage); the blend width eases it to a hard edge.",
         inputs=[Socket("base", IMAGE), Socket("source", IMAGE), Socket("mask", MASK)], outputs=[Socket("image", IMAGE)],
         params=FUSE_PARAMS, fingerprint=_preview_fingerprint)
def poisson_fuse(inputs, context, *, method: str, blend_width: float, texture_fade: float):
    method = "fast" if context.preview and method == "exact" else method
    fused = context.memo("solve", lambda: engine.fuse(inputs["base"], inputs["source"], inputs["mask"], method, texture_fade),
                         inputs=("base", "source", "mask"), params={"method": method, "texture_fade": texture_fade})
    if context.one_shot:  # the next stage may be a filter: its memory, not the solver's kept work arrays
        poisson.release_scratch()
    if math.isinf(blend_width):  # the slider's top: the full gradient blend
        return {"image": fused}
    distance = context.memo("seam", lambda: seam_distance(inputs["mask"]), inputs=("mask",))
    return {"image": engine.blend(inputs["base"], inputs["source"], fused, inputs["mask"], blend_width, distance)}


LAYERS = 8


@declare("single_solve_fuse", "Single-Solve Fuse", "Fuse",
         "A different model: every level fused at once by one Neumann solve of a composite gradient field; it also moves pixels "
         "outside the regions.",
         inputs=[Socket("levels", LEVELS)] + [Socket(f"layer{k}", IMAGE, f"painting of level {k}", required=k == 0) for k in range(LAYERS)],
         outputs=[Socket("image", IMAGE)])
def single_solve_fuse(inputs, context):
    levels = inputs["levels"]
    layers = [inputs.get(f"layer{k}") for k in range(levels.count)]
    missing = [k for k, layer in enumerate(layers) if layer is None]
    if missing:
        raise MixmediaError(f"the level map has {levels.count} levels but input layer{missing[0]} is not linked")
    return {"image": fuse_all(layers, levels.labels)}


@declare("color_mix", "Color Mix", "Color", "Keep the filtered luminance; take colour from the filter (1) or the photo (0), in lαβ.",
         inputs=[Socket("filtered", IMAGE), Socket("original", IMAGE)], outputs=[Socket("image", IMAGE)],
         params=[Param("alpha", "float", 0.5, "colour from the filters (1) or from the photo (0)", min=0.0, max=1.0)])
def color_mix(inputs, context, *, alpha: float):
    filtered, original = inputs["filtered"], inputs["original"]
    if context.one_shot:  # nothing to keep for the slider: per pixel, in bands (two lαβ images, their mix, the output)
        return {"image": tiles.banded(lambda f, o: mix_lab(rgb_to_lab(f), rgb_to_lab(o), alpha), filtered, original,
                                      halo=0, bytes_per_pixel=6 * filtered[0, 0].nbytes)}
    lab_filtered = context.memo("lab", lambda: rgb_to_lab(filtered), inputs=("filtered",))
    lab_original = context.memo("lab", lambda: rgb_to_lab(original), inputs=("original",))
    return {"image": mix_lab(lab_filtered, lab_original, alpha)}


@declare("output", "Output", "Output", "The result of the graph; in Blender, the image it is written to.",
         inputs=[Socket("image", IMAGE)],
         params=[Param("name", "string", "Mixed Media", "name of the Blender image the result is written to"),
                 Param("layers", "bool", False, "in Blender, also write every stage into the multilayer image '<name> Layers' "
                                                "(a compositor Image node gives one output per stage)")],
         tags=["output"])
def output(inputs, context, *, name: str, layers: bool):
    return {}


class CompositorHost:
    """Where a host that has Blender's compositor plugs in (the add-on, on register): ``host.render(group, rgb, settings)``
    gives the group's painting of ``rgb``, ``host.fingerprint(group)`` a hash of what the group computes."""

    host = None


COMPOSITOR = CompositorHost()


def _compositor_fingerprint(params, context) -> str:
    host = COMPOSITOR.host
    return host.fingerprint(params["group"]) if host is not None else "no compositor"


@declare("compositor_filter", "Compositor Filter", "Filter",
         "A compositor node group of the .blend file as the medium (Kuwahara, blurs, glares, your own group), rendered by "
         "Blender's compositor on the level's image.",
         inputs=[Socket("image", IMAGE)], outputs=[Socket("image", IMAGE)],
         params=[Param("group", "string", "", "name of the compositor node group: its first colour input takes the image, its "
                                             "first colour output gives the painting"),
                 Param("settings", "string", "", "the group's inputs for this node, as Name=value, … (e.g. Size=8, Uniformity=2), "
                                                "checked against their types and ranges in the group; the others take the "
                                                "group's defaults (in Blender: the node's sockets)")],
         fingerprint=_compositor_fingerprint, tags=["filter", "host_thread"])  # Blender's compositor: its own thread only
def compositor_filter(inputs, context, *, group: str, settings: str):
    if not group:
        raise MixmediaError("choose the compositor node group that paints this level")
    if COMPOSITOR.host is None:
        raise MixmediaError(f"the compositor group {group!r} renders only in Blender, where the .blend file that holds "
                            "it is open (python -m mixmedia.addon.render FILE.blend renders from the command line)")
    return {"image": COMPOSITOR.host.render(group, inputs["image"], settings)}


def _filter_node(spec: filters.FilterSpec) -> NodeType:
    def run(inputs, context, **values):
        return {"image": spec.paint(inputs["image"], values)}

    return NodeType(FILTER_PREFIX + spec.name, spec.label, "Filter", spec.help, run,
                    (Socket("image", IMAGE),), (Socket("image", IMAGE),), spec.params, tags=frozenset({"filter"}),
                    across_frames="painting")


for _spec in filters.FILTERS.values():
    register(_filter_node(_spec))

from . import catalog_regions  # noqa: E402,F401  (the Region Kinds node, declared in its own module)
