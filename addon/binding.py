"""What a run reads from Blender, on Blender's thread: the tree's graph, validated, and the photo and painted images
it binds; error messages that name nodes as Blender shows them.

An Image node showing a sequence or a movie binds the frame the scene's current frame shows, picked as Blender's
image user picks it (:func:`image_frame`), read from its file as ``mixmedia render`` reads frames.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import bpy
import numpy as np

from mixmedia.nodes import Graph
from mixmedia.nodes.host_api import MixmediaError, read

from . import bridge, thumbnails
from .convert import tree_to_graph
from .groups import is_group_tree
from .names import IMAGE_INPUT, PAINTED_LEVELS, TREE_ID
from .state import node_keys


def find_tree(context, name: str = ""):
    """The tree called ``name``, else the one in the node editor, else the file's only Mixed Media tree (groups aside)."""
    if name:
        tree = bpy.data.node_groups.get(name)
        if tree is None or tree.bl_idname != TREE_ID:
            raise MixmediaError(f"no Mixed Media node tree named {name!r}")
        return tree
    edited = getattr(context.space_data, "node_tree", None)  # inside a group, the tree the editor entered it from
    if edited is not None and edited.bl_idname == TREE_ID:
        return edited
    trees = [t for t in bpy.data.node_groups if t.bl_idname == TREE_ID and not is_group_tree(t)]
    if len(trees) != 1:
        names = ", ".join(t.name for t in trees) or "none"
        raise MixmediaError(f"name the Mixed Media tree to use (the file has: {names})")
    return trees[0]


@dataclass
class Binding:
    """What a run needs from Blender, read on Blender's thread: the graph and the images it binds."""

    graph: Graph
    ids: dict[str, str]  # Blender node name -> graph id
    keys: dict[str, str]  # graph id -> the node's key (its thumbnails and timings are kept by it: state.node_keys)
    photo: np.ndarray | None
    images: dict[str, np.ndarray]
    viewed: str | None = None  # graph id of the node whose View is on
    show_previews: bool = True  # the tree's Previews toggle (the nodes' thumbnails) when the tree was bound
    unpictured: frozenset[str] = frozenset()  # graph ids of the nodes that had no thumbnail then
    output_kind: tuple[bool, int] = (True, 4)  # (is_float, channels) of the Output node's image (bridge.image_kind)

    @property
    def names(self) -> dict[str, str]:
        return {graph_id: name for name, graph_id in self.ids.items()}

    @property
    def targets(self) -> list[str]:
        """What the executor runs besides the Output node's inputs: the viewed node, even if unconnected."""
        return [self.viewed] if self.viewed else []


def bind(tree) -> Binding:
    """The first step of an evaluation (:mod:`.evaluate`), on Blender's thread: the tree's graph, validated, with the
    photo and painted images it binds; an error names the nodes as Blender shows them."""
    graph, ids = tree_to_graph(tree)
    keys = {ids[name]: node_key for name, node_key in node_keys(tree).items() if name in ids}
    try:
        viewed = next((ids[n.name] for n in tree.nodes if getattr(n, "mm_view", False) and n.name in ids), None)
        leave_out_unused(graph, viewed)
        graph.validate()
        absolute_paths(graph)
        unpictured = frozenset(ids[n.name] for n in tree.nodes if ids.get(n.name) in graph.nodes and thumbnails.get(n) is None)
        kind = bridge.image_kind(graph.resolved_params(graph.output_node().id)["name"])
        return Binding(graph, ids, keys, bound_photo(tree, graph, ids), painted_images(tree), viewed, tree.show_previews, unpictured,
                       kind)
    except MixmediaError as error:
        raise MixmediaError(blender_names(str(error), {graph_id: name for name, graph_id in ids.items()})) from None


def leave_out_unused(graph, viewed: str | None) -> None:
    """Leave out of the run the nodes that feed neither an Output node nor the viewed node: a node just added or pasted,
    not linked yet, does not stop Evaluate (as in Blender's own node editors). Nodes of unknown types stay, to be named."""
    from mixmedia.nodes import NODE_TYPES

    ends = {n.id for n in graph.nodes.values() if n.type not in NODE_TYPES or "output" in NODE_TYPES[n.type].tags}
    used = ends | ({viewed} if viewed is not None else set())
    for node_id in list(used):
        used |= upstream_ids(graph, node_id)
    for node_id in [n for n in graph.nodes if n not in used]:
        del graph.nodes[node_id]


def upstream_ids(graph, node_id: str) -> set[str]:
    """The ids of the nodes feeding ``node_id``, directly or not."""
    found, wanted = set(), [source for source, _ in graph.nodes[node_id].inputs.values()]
    while wanted:
        source = wanted.pop()
        if source not in found and source in graph.nodes:
            found.add(source)
            wanted.extend(s for s, _ in graph.nodes[source].inputs.values())
    return found


def checked_graph(tree):
    """The graph of ``tree``, validated, with Blender's paths made real, and the painted images it binds: what a render
    of files takes (the photos come from the files, not from the Image nodes)."""
    graph, _ = tree_to_graph(tree)
    graph.validate()
    absolute_paths(graph)
    return graph, painted_images(tree)


def blender_names(message: str, names: dict[str, str]) -> str:
    """``message`` with quoted graph ids replaced by the Blender node names they stand for."""
    for graph_id, name in names.items():
        if graph_id != name:
            message = message.replace(repr(graph_id), repr(name))
    return message


def absolute_paths(graph) -> None:
    """Blender's file-relative paths (``//photo.jpg``) as real paths, for the engine."""
    for node in graph.nodes.values():
        for name, value in node.params.items():
            if name.endswith("path") and isinstance(value, str) and value.startswith("//"):
                node.params[name] = bpy.path.abspath(value)


def bound_photo(tree, graph, ids):
    """The pixels of the Blender image chosen on the Image nodes (one photo per run), or None.

    A node showing a Blender image reads it rather than its path: the path leaves ``graph``.
    """
    photo, source = None, None
    for node in tree.nodes:
        if getattr(node, "mm_type", "") != IMAGE_INPUT:
            continue
        image = node.blender_image
        if image is None:
            if not node.mm_path:
                raise MixmediaError(f"node {ids[node.name]!r} (Image): choose an image or set a file path")
            continue
        graph.nodes[ids[node.name]].params.pop("path", None)
        if source is not None and image != source:
            raise MixmediaError(f"node {ids[node.name]!r} (Image): a tree takes one photo, but it shows {image.name!r} and another "
                                f"Image node {source.name!r}")
        if photo is None:
            photo, source = node_picture(node, bpy.context.scene.frame_current, f"node {ids[node.name]!r} (Image)"), image
    return photo


#: The sources of a Blender image whose pixels change with the frame.
MOVING_SOURCES = frozenset({"SEQUENCE", "MOVIE"})
#: The frame number in a sequence's file name: its last run of digits (as Blender's BLI_path_sequence_decode reads it).
_FRAME_NUMBER = re.compile(r"(\d+)(\D*)$")


def node_picture(node, scene_frame: int, where: str) -> np.ndarray:
    """The pixels an Image node shows at ``scene_frame``: its Blender image, or the frame of its sequence or movie."""
    image = node.blender_image
    if image.source not in MOVING_SOURCES:
        return bridge.read_image(image, where)
    number = image_frame(node, scene_frame)
    path = Path(bpy.path.abspath(image.filepath, library=image.library))
    if image.source == "MOVIE":
        return movie_frame(path, min(max(number, 1), image.frame_duration), f"{where}: movie {image.name!r}")
    frame = sequence_file(path, number)
    if not frame.is_file():
        raise MixmediaError(f"{where}: sequence {image.name!r} has no frame {number} (no file {frame}) at scene frame {scene_frame}")
    return read(frame).rgb


def image_frame(node, scene_frame: int) -> int:
    """The number of the picture an Image node shows at ``scene_frame``, by Blender's image user rule
    (BKE_image_user_frame_get): frames counted from Start Frame, held at the first and last of Frames (or cycled), then
    shifted by Offset. A sequence's picture number is its file's number; a movie's counts its frames from 1."""
    frames = node.frame_duration
    if frames == 0:
        return 0
    frame = scene_frame - node.frame_start + 1
    if node.use_cyclic:
        frame = frame % frames or frames
    return min(max(frame, 0), frames) + node.frame_offset


def sequence_file(path: Path, number: int) -> Path:
    """The file of picture ``number`` of the sequence whose file ``path`` is: its frame number replaced, zero-padded to
    as many digits."""
    match = _FRAME_NUMBER.search(path.stem)
    if match is None:
        raise MixmediaError(f"{path}: not a frame of a sequence (no number in its name)")
    return path.with_name(f"{path.stem[:match.start()]}{number:0{len(match.group(1))}d}{match.group(2)}{path.suffix}")


def moving_picture_frames(image) -> tuple[int, int] | None:
    """(Frames, Offset) of a sequence or movie as Blender's Open Image sets them, or None for a still image: a sequence
    runs from its file's number through the files numbered on from it, a movie through its frames."""
    if image is None or image.source not in MOVING_SOURCES:
        return None
    if image.source == "MOVIE":
        return image.frame_duration, 0
    path = Path(bpy.path.abspath(image.filepath, library=image.library))
    match = _FRAME_NUMBER.search(path.stem)
    if match is None:
        return 1, 0
    first = count = int(match.group(1))
    while sequence_file(path, count + 1).is_file():
        count += 1
    return count - first + 1, first - 1


def movie_frame(path: Path, number: int, where: str) -> np.ndarray:
    """Frame ``number`` (from 1) of a movie file, as ``mixmedia render clip.mp4`` decodes it."""
    from mixmedia.nodes.apps.sequence import video_frame

    frame = video_frame(path, number)
    if frame is None:
        raise MixmediaError(f"{where}: cannot read frame {number} of {path}")
    return frame


def tree_photo(tree):
    """The tree's photo as the engine sees it: the Image node's Blender image, else its file."""
    graph, ids = tree_to_graph(tree)
    absolute_paths(graph)
    photo = bound_photo(tree, graph, ids)
    if photo is not None:
        return photo
    paths = [n.params.get("path", "") for n in graph.nodes.values() if n.type == IMAGE_INPUT]
    if not any(paths):
        raise MixmediaError(f"tree {tree.name!r}: no Image node shows a photo")
    return read(next(p for p in paths if p)).rgb



def painted_images(tree) -> dict:
    """The pixels of the Blender images that the tree's Painted Levels nodes name, by name."""
    images = {}
    for node in tree.nodes:
        name = getattr(node, "mm_image", "") if getattr(node, "mm_type", "") == PAINTED_LEVELS else ""
        if name and name in bpy.data.images:
            images[name] = bridge.read_image(bpy.data.images[name], f"node {node.name!r} (Painted Levels)")
    return images
