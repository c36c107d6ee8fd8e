"""Blender's compositor, headless: compositor node groups as a level's medium, the stages as a multilayer image.

The compositor renders a plain ``CompositorNodeTree`` of built-in nodes only (a Python-defined
node in a compositor tree that renders crashes Blender): an Image node with the level's image,
the user's group, a Group Output. It renders in a scene of its own (the user's scene is left
alone) to a 32-bit OpenEXR with the Standard view transform, so nothing is tone-mapped, and the
file is read back (a Render Result has no pixels headless). Blender 5.0 gave the compositor its
node-group form (``scene.compositing_node_group``); older Blenders are refused with their version.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import threading
from pathlib import Path

import bpy
import numpy as np

from mixmedia.nodes import catalog
from mixmedia.nodes.host_api import MixmediaError, linear_to_srgb

from . import bridge

COMPOSITOR_TREE = "CompositorNodeTree"
#: The first Blender whose compositor is a node group of the scene (``scene.compositing_node_group``).
FIRST_BLENDER = (5, 0, 0)
_WORK = "MM Compositor"  # prefix of the scene, tree and image a render makes and removes


def check_blender() -> None:
    if bpy.app.version < FIRST_BLENDER:
        raise MixmediaError(f"a compositor group as a filter needs Blender {'.'.join(map(str, FIRST_BLENDER[:2]))} or later; "
                            f"this is Blender {bpy.app.version_string}")


def compositor_groups() -> list[str]:
    return sorted(g.name for g in bpy.data.node_groups if g.bl_idname == COMPOSITOR_TREE and not g.name.startswith(_WORK))


def find_group(name: str):
    """The compositor node group ``name`` of the file; a MixmediaError naming it (and the groups there are) if there is none."""
    group = bpy.data.node_groups.get(name) if name else None
    if group is None or group.bl_idname != COMPOSITOR_TREE:
        there = ", ".join(repr(n) for n in compositor_groups()) or "none"
        what = f"no compositor node group named {name!r} in this file" if name else "no compositor node group chosen"
        raise MixmediaError(f"{what} (its compositor groups: {there})")
    return group


def group_sockets(group, in_out: str) -> list:
    return [item for item in group.interface.items_tree if item.item_type == "SOCKET" and item.in_out == in_out]


def image_sockets(group) -> tuple[str, str]:
    """The identifiers of the group's first colour input (takes the level's image) and first colour output (the painting)."""
    inputs = [s for s in group_sockets(group, "INPUT") if s.socket_type == "NodeSocketColor"]
    outputs = [s for s in group_sockets(group, "OUTPUT") if s.socket_type == "NodeSocketColor"]
    if not inputs or not outputs:
        raise MixmediaError(f"compositor group {group.name!r} needs a colour input and a colour output (its image in and out)")
    return inputs[0].identifier, outputs[0].identifier


def group_settings(group, text: str) -> dict[str, object]:
    """``Name=value, …`` as values for the group's inputs by name, each converted to its socket's type."""
    known = {s.name: s for s in group_sockets(group, "INPUT") if s.socket_type != "NodeSocketColor"}
    values = {}
    for entry in filter(None, (part.strip() for part in text.split(","))):
        name, sep, value = (part.strip() for part in entry.partition("="))
        if not sep:
            raise MixmediaError(f"settings {text!r}: expected Name=value, got {entry!r}")
        if name not in known:
            raise MixmediaError(f"compositor group {group.name!r} has no input {name!r} (its inputs: {', '.join(known) or 'none'})")
        values[name] = socket_value(known[name], value, group.name)
    return values


def socket_value(socket, text: str, group_name: str):
    kind = socket.socket_type
    try:
        if kind in ("NodeSocketFloat", "NodeSocketFloatFactor", "NodeSocketFloatDistance", "NodeSocketFloatAngle"):
            return float(text)
        if kind == "NodeSocketInt":
            return int(text)
        if kind == "NodeSocketBool":
            if text.lower() not in ("true", "false", "1", "0", "on", "off"):
                raise ValueError(text)
            return text.lower() in ("true", "1", "on")
    except ValueError:
        raise MixmediaError(f"compositor group {group_name!r}: input {socket.name!r} takes a number, got {text!r}") from None
    return text  # a menu: the item's name


def group_fingerprint(name: str) -> str:
    """A hash of what the group computes (its nodes, their settings and links, nested groups), so an edit re-renders."""
    group = bpy.data.node_groups.get(name)
    if group is None:
        return f"{name}:missing"
    digest = hashlib.sha1()
    _hash_tree(group, digest, set())
    return digest.hexdigest()


def _hash_tree(tree, digest, seen: set) -> None:
    if tree.name in seen:
        return
    seen.add(tree.name)
    for item in tree.interface.items_tree:
        digest.update(repr((item.item_type, item.name, getattr(item, "default_value", None))).encode())
    for node in tree.nodes:
        digest.update(repr((node.bl_idname, node.name, node.mute)).encode())
        for prop in node.bl_rna.properties:
            if not prop.is_readonly and prop.identifier not in ("location", "location_absolute", "width", "height", "select", "name"):
                digest.update(repr((prop.identifier, _plain(getattr(node, prop.identifier, None)))).encode())
        for socket in node.inputs:
            digest.update(repr((socket.identifier, _plain(getattr(socket, "default_value", None)))).encode())
        sub = getattr(node, "node_tree", None)
        if sub is not None:
            _hash_tree(sub, digest, seen)
    for link in tree.links:
        digest.update(repr((link.from_node.name, link.from_socket.identifier, link.to_node.name, link.to_socket.identifier, link.is_muted)).encode())


def _plain(value):
    if hasattr(value, "__len__") and not isinstance(value, str):
        try:
            return tuple(value)
        except TypeError:
            return None
    return value if isinstance(value, (int, float, str, bool, type(None))) else getattr(value, "name", None)


def use_compositor(scene, tree) -> None:
    """Make ``tree`` the compositor of ``scene``: a compositor effect from Blender 5.3 on (where the scene's
    ``compositing_node_group`` is deprecated), the scene's node group before."""
    effects = getattr(scene, "compositor_effects", None)
    if effects is None:
        scene.compositing_node_group = tree
    else:
        effects.new(name="mixmedia").node_group = tree


def without_gpu(scene) -> None:
    """Render ``scene`` with Cycles on the CPU (one sample: the compositor reads an image, not the scene) and composite on
    the CPU. Blender's default engine needs a GPU context; on a headless machine without EGL (a farm, a container)
    opening one aborts Blender."""
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    if hasattr(scene.render, "compositor_device"):
        scene.render.compositor_device = "CPU"


def render_tree(tree, width: int, height: int) -> np.ndarray:
    """What the compositor tree ``tree`` (a Group Output with a colour socket) gives at ``width``×``height``: float32
    H×W×4, scene-linear, top row first."""
    check_blender()
    if threading.current_thread() is not threading.main_thread():
        raise MixmediaError("Blender's compositor runs only on Blender's own thread: press Evaluate (Auto Update cannot run a "
                            "compositor group)")
    from .render import blender_messages

    scene = bpy.data.scenes.new(_WORK)
    try:
        use_compositor(scene, tree)
        without_gpu(scene)
        settings = scene.render
        settings.resolution_x, settings.resolution_y, settings.resolution_percentage = width, height, 100
        settings.image_settings.file_format = "OPEN_EXR"
        settings.image_settings.color_depth = "32"
        scene.view_settings.view_transform = "Standard"
        scene.view_settings.look = "None"
        scene.view_settings.exposure, scene.view_settings.gamma = 0.0, 1.0
        with tempfile.TemporaryDirectory(prefix="mixmedia-compositor-") as folder:
            settings.filepath = os.path.join(folder, "render.exr")
            with blender_messages() as said:
                try:
                    bpy.ops.render.render(write_still=True, scene=scene.name)
                except RuntimeError as error:
                    raise MixmediaError(f"Blender's compositor failed: {str(error).strip().splitlines()[-1]}") from None
            if not os.path.isfile(settings.filepath):
                last = (said[0].strip().splitlines() or ["it wrote nothing"])[-1]
                raise MixmediaError(f"Blender's compositor rendered no image ({last})")
            import OpenEXR

            channels = OpenEXR.File(settings.filepath, separate_channels=True).channels()
            return np.dstack([channels[c].pixels for c in "RGBA"]).astype(np.float32)
    finally:
        bpy.data.scenes.remove(scene)


def render_group(name: str, rgb: np.ndarray, settings: str = "") -> np.ndarray:
    """The compositor group ``name`` on the sRGB image ``rgb`` (its inputs set by ``settings``), as sRGB in [0, 1]."""
    check_blender()
    group = find_group(name)
    image_in, image_out = image_sockets(group)
    values = group_settings(group, settings)
    height, width = rgb.shape[:2]
    tree = bpy.data.node_groups.new(_WORK, COMPOSITOR_TREE)
    image = bridge.write_image(f"{_WORK} image", rgb)
    try:
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
        source = tree.nodes.new("CompositorNodeImage")
        source.image = image
        painter = tree.nodes.new("CompositorNodeGroup")
        painter.node_tree = group
        for socket in painter.inputs:
            if socket.name in values:
                socket.default_value = values[socket.name]
        output = tree.nodes.new("NodeGroupOutput")
        tree.links.new(source.outputs["Image"], _socket(painter.inputs, image_in))
        tree.links.new(_socket(painter.outputs, image_out), output.inputs[0])
        return linear_to_srgb(render_tree(tree, width, height)[..., :3])
    finally:
        bpy.data.node_groups.remove(tree)
        bpy.data.images.remove(image)


def _socket(sockets, identifier: str):
    return next(s for s in sockets if s.identifier == identifier)


def render_pass(image, pass_name: str) -> np.ndarray:
    """One pass of a multilayer image as a compositor Image node gives it: float32 H×W×4, top row first. Reads the image
    with Blender itself (a multilayer image has no ``pixels``); its size is the size of the pass."""
    tree = bpy.data.node_groups.new(_WORK, COMPOSITOR_TREE)
    try:
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
        source = tree.nodes.new("CompositorNodeImage")
        source.image = image
        outputs = {socket.name: socket for socket in source.outputs}
        if pass_name not in outputs:
            raise MixmediaError(f"image {image.name!r} has no layer {pass_name!r} (it has: {', '.join(outputs)})")
        tree.links.new(outputs[pass_name], tree.nodes.new("NodeGroupOutput").inputs[0])
        width, height = image_size(image)
        return render_tree(tree, width, height)
    finally:
        bpy.data.node_groups.remove(tree)


def image_size(image) -> tuple[int, int]:
    """Width and height of an image file, multilayer ones included (Blender reports (0, 0) until it is displayed)."""
    if image.size[0]:
        return tuple(image.size)
    import io

    import OpenEXR

    source = io.BytesIO(image.packed_file.data) if image.packed_file else bpy.path.abspath(image.filepath)
    header = OpenEXR.File(source, header_only=True).header()
    low, high = header["dataWindow"]
    return int(high[0] - low[0] + 1), int(high[1] - low[1] + 1)


def write_stages_image(name: str, graph, result):
    """Every stage of a run (see :mod:`mixmedia.nodes.passes`) into the multilayer image ``name``."""
    from mixmedia.nodes.passes import encode_stages

    return write_layers_image(name, encode_stages(graph, result))


def draw_group_inputs(layout, name: str) -> None:
    """The inputs of the compositor group ``name`` (its own values, shared by every node that uses it), under its menu."""
    group = bpy.data.node_groups.get(name) if name else None
    if group is None or group.bl_idname != COMPOSITOR_TREE:
        if name:
            layout.label(text=f"No compositor group {name!r}", icon="ERROR")
        return
    column = layout.column(align=True)
    for socket in group_sockets(group, "INPUT"):
        if socket.socket_type != "NodeSocketColor" and hasattr(socket, "default_value"):
            column.prop(socket, "default_value", text=socket.name)


def write_layers_image(name: str, data: bytes):
    """The multilayer EXR ``data`` as the image ``name``, packed into the .blend (no file beside it to lose): a compositor
    Image node showing it has one output per layer. An image of that name is replaced, keeping whatever uses it."""
    with tempfile.TemporaryDirectory(prefix="mixmedia-layers-") as folder:
        path = os.path.join(folder, f"{bpy.path.clean_name(name)}.exr")
        with open(path, "wb") as handle:
            handle.write(data)
        image = bpy.data.images.load(path, check_existing=False)
        image.pack()
    old = bpy.data.images.get(name)
    if old is not None and old != image:
        old.user_remap(image)
        bpy.data.images.remove(old)
    image.name = name
    return image


#: The bundled asset library: one .blend with the "Mixed Media" compositor group, and its catalog.
ASSETS_DIR = Path(__file__).with_name("assets")
ASSET_LIBRARY = "Mixed Media"
ASSET_FILE = "mixmedia_compositor.blend"
MIX_GROUP = "Mixed Media"
CATALOG_ID = "5d3c8e2a-6f1b-4c57-9a0e-2b7d41c9e3f6"
CATALOG_PATH = "Mixed Media"
#: Level inputs of the group: as many as the add-on's levels.
MIX_LEVELS = 8


def make_mix_group(name: str = MIX_GROUP):
    """The compositor group that re-mixes the layers of a render (see :mod:`mixmedia.nodes.passes`) for grading:

    each level's painting shows at its opacity over the photo (1 − Σ level·(1 − opacity), so a level mask left
    unlinked keeps the painting), then the colour mix keeps that result's luminance and takes its chroma from it (1)
    or from the photo (0). The compositor has no lαβ, so the colour mix is done in YUV (BT.709): the same rule as the
    add-on's Color Mix node in another colour space. Scene-linear in, scene-linear out.
    """
    group = bpy.data.node_groups.new(name, COMPOSITOR_TREE)
    group.description = "Re-mix a Mixed Media render's layers: per-level opacity over the photo, colour from painting or photo"
    face = group.interface
    for label, help in (("Photo", "the 'photo' layer"), ("Painting", "a fusion stage, e.g. the last 'fuse' layer")):
        face.new_socket(label, in_out="INPUT", socket_type="NodeSocketColor", description=help)
    colour = face.new_socket("Colour Mix", in_out="INPUT", socket_type="NodeSocketFloat",
                             description="chroma from the painting (1) or the photo (0); the luminance stays the painting's")
    colour.subtype, colour.min_value, colour.max_value, colour.default_value = "FACTOR", 0.0, 1.0, 1.0
    for k in range(MIX_LEVELS):
        level = face.new_socket(f"Level {k}", in_out="INPUT", socket_type="NodeSocketFloat",
                                description=f"the mask of level {k} (a '…_level{k}' layer)")
        level.min_value, level.max_value, level.default_value = 0.0, 1.0, 0.0
        opacity = face.new_socket(f"Opacity {k}", in_out="INPUT", socket_type="NodeSocketFloat",
                                  description=f"how much of the painting shows in level {k}")
        opacity.subtype, opacity.min_value, opacity.max_value, opacity.default_value = "FACTOR", 0.0, 1.0, 1.0
    face.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    nodes, links = group.nodes, group.links
    given, result = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")

    def math(operation, a, b):
        node = nodes.new("ShaderNodeMath")
        node.operation = operation
        for socket, value in zip(node.inputs, (a, b)):
            if isinstance(value, float):
                socket.default_value = value
            else:
                links.new(value, socket)
        return node.outputs[0]

    hidden = 0.0
    for k in range(MIX_LEVELS):
        shown = math("SUBTRACT", 1.0, given.outputs[f"Opacity {k}"])
        part = math("MULTIPLY", given.outputs[f"Level {k}"], shown)
        hidden = part if isinstance(hidden, float) else math("ADD", hidden, part)
    factor = math("SUBTRACT", 1.0, hidden)
    over = nodes.new("ShaderNodeMix")
    over.data_type, over.clamp_factor = "RGBA", True
    links.new(factor, over.inputs["Factor"])
    links.new(given.outputs["Photo"], _socket(over.inputs, "A_Color"))
    links.new(given.outputs["Painting"], _socket(over.inputs, "B_Color"))
    painted, photo = (nodes.new("CompositorNodeSeparateColor") for _ in range(2))
    combined = nodes.new("CompositorNodeCombineColor")
    for node in (painted, photo, combined):
        node.mode = "YUV"
    links.new(_socket(over.outputs, "Result_Color"), painted.inputs[0])
    links.new(given.outputs["Photo"], photo.inputs[0])
    links.new(painted.outputs[0], combined.inputs[0])
    for channel in (1, 2):
        chroma = nodes.new("ShaderNodeMix")
        chroma.data_type = "FLOAT"
        links.new(given.outputs["Colour Mix"], chroma.inputs["Factor"])
        links.new(photo.outputs[channel], _socket(chroma.inputs, "A_Float"))
        links.new(painted.outputs[channel], _socket(chroma.inputs, "B_Float"))
        links.new(_socket(chroma.outputs, "Result_Float"), combined.inputs[channel])
    links.new(painted.outputs[3], combined.inputs[3])
    links.new(combined.outputs[0], result.inputs["Image"])
    arrange(group)
    return group


def arrange(tree, column: float = 220.0, row: float = 170.0) -> None:
    """Nodes in columns by their depth from the inputs, so the group reads left to right when opened."""
    depth = {node.name: 0 for node in tree.nodes}
    for _ in tree.nodes:  # longest path, relaxed once per node (the graph is acyclic)
        for link in tree.links:
            depth[link.to_node.name] = max(depth[link.to_node.name], depth[link.from_node.name] + 1)
    rows: dict[int, int] = {}
    for node in tree.nodes:
        level = depth[node.name]
        node.location = (level * column, -rows.get(level, 0) * row)
        rows[level] = rows.get(level, 0) + 1


def write_asset_library(folder: Path = ASSETS_DIR) -> Path:
    """The asset library the extension ships: ``make_mix_group()`` marked as an asset in its catalog, and the catalog file.
    (``python -m mixmedia.addon.compositor`` rebuilds it; build it with the oldest Blender that can use it, 5.0.)"""
    check_blender()
    folder.mkdir(exist_ok=True)
    group = make_mix_group()
    try:
        group.asset_mark()
        group.asset_data.catalog_id = CATALOG_ID
        group.asset_data.description = group.description
        path = folder / ASSET_FILE
        bpy.data.libraries.write(str(path), {group}, fake_user=True, compress=True)
    finally:
        bpy.data.node_groups.remove(group)
    (folder / "blender_assets.cats.txt").write_text(f"VERSION 1\n\n{CATALOG_ID}:{CATALOG_PATH}:{CATALOG_PATH}\n", encoding="utf-8")
    return path


def register_asset_library() -> None:
    """The bundled library in the Asset Browser, the compositor's Asset Shelf and its Add menu (Blender 5.0+)."""
    libraries = bpy.context.preferences.filepaths.asset_libraries
    if bpy.app.version >= FIRST_BLENDER and ASSET_LIBRARY not in libraries:
        libraries.new(name=ASSET_LIBRARY, directory=str(ASSETS_DIR))


def unregister_asset_library() -> None:
    libraries = bpy.context.preferences.filepaths.asset_libraries
    library = libraries.get(ASSET_LIBRARY)
    if library is not None and Path(library.path) == ASSETS_DIR:
        libraries.remove(library)


class BlenderCompositor:
    """What the Compositor Filter node asks of its host (:data:`mixmedia.nodes.catalog.COMPOSITOR`)."""

    render = staticmethod(render_group)
    fingerprint = staticmethod(group_fingerprint)


@bpy.app.handlers.persistent
def keep_asset_library(*_args) -> None:
    """After a file (or the factory settings, which reset the preferences) is loaded, the library is there again."""
    register_asset_library()


def register() -> None:
    catalog.COMPOSITOR.host = BlenderCompositor
    register_asset_library()
    if keep_asset_library not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(keep_asset_library)


def unregister() -> None:
    catalog.COMPOSITOR.host = None
    if keep_asset_library in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(keep_asset_library)
    unregister_asset_library()


if __name__ == "__main__":
    print(write_asset_library())

