"""Blender's compositor, headless: compositor node groups as a level's medium, the stages as a multilayer image.

The compositor renders a plain ``CompositorNodeTree`` of built-in nodes only (a Python-defined
node in a compositor tree that renders crashes Blender): an Image node with the level's image,
the user's group, a Group Output. It renders in a scene of its own (the user's scene is left
alone) to a 32-bit OpenEXR with the Standard view transform, so nothing is tone-mapped, and the
file is read back (a Render Result has no pixels headless). Blender 5.0 gave the compositor its
node-group form (``scene.compositing_node_group``); older Blenders are refused with their version.

The Compositor Filter node is bound here too: its group's interface declares the node's own parameters
(:func:`group_params`), which the node holds as sockets and a preset as its settings text.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import threading
from pathlib import Path

import bpy
import numpy as np

from mixmedia.nodes import NODE_TYPES, catalog
from mixmedia.nodes.host_api import LAB_MIX, MixmediaError, Param, linear_to_srgb

from . import bridge
from .names import PARAM_PREFIX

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


#: The group input types a node sets for itself, as the kind of parameter each is. Colour, vector and menu inputs have no
#: parameter kind: they keep the group's own value.
PARAM_KINDS = {"NodeSocketFloat": "float", "NodeSocketInt": "int", "NodeSocketBool": "bool"}
#: Blender's "no limit" of a float or int input (±FLT_MAX, ±(2³¹ − 1) and beyond): no range.
_NO_LIMIT = 2**31 - 1


def group_params(group) -> tuple[Param, ...]:
    """The inputs of ``group`` a Compositor Filter node sets for itself, as parameters declared by the group's own
    interface: name, type, default, range and help (its description). The one declaration of them: the node's sockets,
    the check of a preset's settings and the values a render sets all follow from it. The image input is not among
    them, nor an input whose name a ``Name=value, …`` text cannot hold (a comma or an equals sign)."""
    return tuple(param for _, param in group_inputs(group))


def group_inputs(group) -> list[tuple[object, Param]]:
    """(interface socket, parameter) of each input of :func:`group_params`, in the group's order."""
    image_in, _ = image_sockets(group)
    inputs, names = [], set()
    for item in group_sockets(group, "INPUT"):
        kind = PARAM_KINDS.get(item.socket_type)
        if kind is None or item.identifier == image_in or set(item.name) & set(",="):
            continue
        if item.name in names:
            raise MixmediaError(f"compositor group {group.name!r} has two inputs named {item.name!r}: rename one")
        names.add(item.name)
        number = {"float": _decimal, "int": int, "bool": bool}[kind]
        limits = {key: number(getattr(item, f"{key}_value")) for key in ("min", "max")
                  if kind != "bool" and abs(getattr(item, f"{key}_value")) < _NO_LIMIT}
        default = number(item.default_value)
        help = item.description or f"the group's input {item.name!r}"
        inputs.append((item, Param(item.name, kind, default, help, label=item.name, **limits)))
    return inputs


def _decimal(value: float) -> float:
    """The shortest decimal that is Blender's 32-bit ``value`` (0.3, not 0.30000001192092896)."""
    return float(str(np.float32(value)))


def group_settings(group, text: str) -> dict[str, object]:
    """``Name=value, …`` as values for the group's inputs by name, each checked against its parameter (type, range)."""
    known = {param.name: param for param in group_params(group)}
    values = {}
    for entry in filter(None, (part.strip() for part in text.split(","))):
        name, sep, value = (part.strip() for part in entry.partition("="))
        if not sep:
            raise MixmediaError(f"settings {text!r}: expected Name=value, got {entry!r}")
        if name not in known:
            raise MixmediaError(f"compositor group {group.name!r} has no input {name!r} (its inputs: {', '.join(known) or 'none'})")
        values[name] = known[name].parse(value, f"compositor group {group.name!r}")
    return values


def settings_text(values: dict[str, object]) -> str:
    """The ``Name=value, …`` text of ``values`` (what a preset stores): floats as their shortest 32-bit decimal."""
    def text(value):
        if isinstance(value, bool):
            return str(value).lower()
        return np.format_float_positional(np.float32(value), trim="-") if isinstance(value, float) else str(value)

    return ", ".join(f"{name}={text(value)}" for name, value in values.items())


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
#: Under Blender's own "Creative" compositing catalog: the compositor's Asset Shelf shows only the catalogs ticked in its
#: catalog selector, Blender ticks its own, and there is no Python API to tick one of ours (bpy 5.0); a catalog of its
#: own would be on the shelf only once the user ticked it (seen in Blender 5.2.2). The Add menu lists it there too.
CATALOG_PATH = "Compositing/Creative/Mixed Media"
#: Level inputs of the group: as many as the add-on's levels.
MIX_LEVELS = 8
#: Width of a node of the group, in which "Colour Mix" and its value both show (at Blender's 140 the name is cut short,
#: seen in Blender 5.2.2).
MIX_NODE_WIDTH = 180


def make_mix_group(name: str = MIX_GROUP):
    """The compositor group that re-mixes the layers of a render (see :mod:`mixmedia.nodes.passes`) for grading:

    each level's painting shows at its opacity over the photo (1 − Σ level·(1 − opacity), so a level mask left
    unlinked keeps the painting), then the add-on's Color Mix (its ``alpha`` is the group's Colour Mix, default and
    help included) of that result and the photo: in lαβ, as the engine computes it (:data:`LAB_MIX`), of the
    compositor's own math nodes. With every opacity 1 and the fusion stage before the render's colour mix as the
    painting, it gives the render's result. Scene-linear in, scene-linear out.
    """
    group = bpy.data.node_groups.new(name, COMPOSITOR_TREE)
    group.description = "Re-mix a Mixed Media render's layers: per-level opacity over the photo, colour from painting or photo"
    group.default_group_node_width = MIX_NODE_WIDTH
    face = group.interface
    for label, help in (("Photo", "the 'photo' layer"), ("Painting", "a fusion stage, e.g. the last 'fuse' layer")):
        face.new_socket(label, in_out="INPUT", socket_type="NodeSocketColor", description=help)
    alpha = next(p for p in NODE_TYPES["color_mix"].params if p.name == "alpha")
    colour = face.new_socket("Colour Mix", in_out="INPUT", socket_type="NodeSocketFloat", description=alpha.help)
    colour.subtype, colour.min_value, colour.max_value, colour.default_value = "FACTOR", alpha.min, alpha.max, alpha.default
    for k in range(MIX_LEVELS):
        level = face.new_socket(f"Level {k}", in_out="INPUT", socket_type="NodeSocketFloat",
                                description=f"the mask of level {k} (a '…_level{k}' layer)")
        level.min_value, level.max_value, level.default_value = 0.0, 1.0, 0.0
        opacity = face.new_socket(f"Opacity {k}", in_out="INPUT", socket_type="NodeSocketFloat",
                                  description=f"how much of the painting shows in level {k}")
        opacity.subtype, opacity.min_value, opacity.max_value, opacity.default_value = "FACTOR", 0.0, 1.0, 1.0
    face.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    build = GroupBuilder(group)
    given, result = build.node("NodeGroupInput"), build.node("NodeGroupOutput")
    hidden = None
    for k in range(MIX_LEVELS):
        part = build.math("MULTIPLY", given.outputs[f"Level {k}"], build.math("SUBTRACT", 1.0, given.outputs[f"Opacity {k}"]))
        hidden = part if hidden is None else build.math("ADD", hidden, part)
    over = build.node("ShaderNodeMix", data_type="RGBA", clamp_factor=True)
    build.link(build.math("SUBTRACT", 1.0, hidden), over.inputs["Factor"])
    build.link(given.outputs["Photo"], _socket(over.inputs, "A_Color"))
    build.link(given.outputs["Painting"], _socket(over.inputs, "B_Color"))
    painted_rgba = build.node("CompositorNodeSeparateColor", mode="RGB")
    build.link(_socket(over.outputs, "Result_Color"), painted_rgba.inputs[0])
    painted = build.lab(painted_rgba)
    photo = build.lab(given.outputs["Photo"], channels=(1, 2))
    mixed = [painted[0]] + [build.mix(given.outputs["Colour Mix"], photo[k], painted[k]) for k in (1, 2)]
    combined = build.node("CompositorNodeCombineColor", mode="RGB")
    for channel, value in enumerate(build.linear_rgb(mixed)):
        build.link(value, combined.inputs[channel])
    build.link(painted_rgba.outputs[3], combined.inputs[3])
    build.link(combined.outputs[0], result.inputs["Image"])
    arrange(group)
    return group


class GroupBuilder:
    """Compositor nodes of a group, made and linked in one call each: the arithmetic of :func:`make_mix_group`."""

    def __init__(self, group):
        self.nodes, self.links = group.nodes, group.links

    def node(self, idname: str, **settings):
        node = self.nodes.new(idname)
        for key, value in settings.items():
            setattr(node, key, value)
        return node

    def link(self, value, socket) -> None:
        """``socket`` takes ``value``: a number, or an output socket linked to it."""
        if isinstance(value, float):
            socket.default_value = value
        else:
            self.links.new(value, socket)

    def math(self, operation: str, *operands, clamp: bool = False):
        node = self.node("ShaderNodeMath", operation=operation, use_clamp=clamp)
        for socket, value in zip(node.inputs, operands):
            self.link(float(value) if isinstance(value, (int, float, np.floating)) else value, socket)
        return node.outputs[0]

    def mix(self, factor, a, b):
        """a + factor·(b − a)."""
        node = self.node("ShaderNodeMix", data_type="FLOAT")
        self.link(factor, node.inputs["Factor"])
        self.link(a, _socket(node.inputs, "A_Float"))
        self.link(b, _socket(node.inputs, "B_Float"))
        return _socket(node.outputs, "Result_Float")

    def transform(self, matrix, values, rows=None) -> list:
        """matrix · values, each row a chain of multiply-adds (of the rows asked for)."""
        out = []
        for row in range(len(matrix)) if rows is None else rows:
            total = self.math("MULTIPLY", values[0], matrix[row][0])
            for value, weight in zip(values[1:], matrix[row][1:]):
                total = self.math("MULTIPLY_ADD", value, weight, total)
            out.append(total)
        return out

    def lab(self, colour, channels=(0, 1, 2)) -> dict:
        """Channel -> output of the lαβ of a scene-linear colour (an output, or a Separate Color node of it): clipped to
        [0, 1], to LMS, floored, natural log, to lαβ (the engine's :func:`~mixmedia.engine.color.rgb_to_lab`)."""
        split = colour if hasattr(colour, "outputs") else self.node("CompositorNodeSeparateColor", mode="RGB")
        if split is not colour:
            self.link(colour, split.inputs[0])
        rgb = [self.math("MAXIMUM", split.outputs[c], 0.0, clamp=True) for c in range(3)]
        lms = [self.math("MAXIMUM", value, LAB_MIX.floor) for value in self.transform(LAB_MIX.rgb_to_lms, rgb)]
        logs = [self.math("LOGARITHM", value, np.e) for value in lms]
        return dict(zip(channels, self.transform(LAB_MIX.ln_lms_to_lab, logs, rows=channels)))

    def linear_rgb(self, lab: list) -> list:
        """The scene-linear RGB of lαβ values, clipped to [0, 1] (the engine's :func:`~mixmedia.engine.color.lab_to_rgb`)."""
        lms = [self.math("EXPONENT", value) for value in self.transform(LAB_MIX.lab_to_ln_lms, lab)]
        return [self.math("MAXIMUM", value, 0.0, clamp=True) for value in self.transform(LAB_MIX.lms_to_rgb, lms)]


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
    simple_name = CATALOG_PATH.replace("/", "-")  # the catalog file's third field, as Blender writes it
    (folder / "blender_assets.cats.txt").write_text(f"VERSION 1\n\n{CATALOG_ID}:{CATALOG_PATH}:{simple_name}\n", encoding="utf-8")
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


#: The Compositor Filter node type (:mod:`mixmedia.nodes.catalog`), whose Blender node is bound here.
FILTER_NODE = "compositor_filter"
#: A Compositor Filter node's ID property for settings it could not apply (its group missing, or the text not fitting
#: the group), kept as given so that nothing is lost and a render names what is wrong.
_PENDING = "mm_settings_pending"


def filter_properties(node_type, changed) -> dict:
    """The node's two parameters as Blender binds them: choosing the group gives the node one socket per group input
    (:func:`sync_inputs`); the settings are the text of those sockets' values (what a preset stores), and setting the text
    sets them. ``changed`` is the tree's update callback."""
    group, settings = (next(p for p in node_type.params if p.name == name) for name in ("group", "settings"))

    def group_chosen(node, context):
        sync_inputs(node)
        changed(node, context)

    return {PARAM_PREFIX + group.name: bpy.props.StringProperty(name=group.title, description=group.help, update=group_chosen),
            PARAM_PREFIX + settings.name: bpy.props.StringProperty(name=settings.title, description=settings.help,
                                                                   get=get_settings, set=set_settings, update=changed)}


def node_group(node):
    """The compositor group the node names, or None."""
    group = bpy.data.node_groups.get(node.mm_group) if node.mm_group else None
    return group if group is not None and group.bl_idname == COMPOSITOR_TREE else None


def input_sockets(node) -> list:
    """The node's sockets of its group's inputs: those after the node type's own (the image)."""
    return list(node.inputs)[len(node.node_type.inputs):]


def socket_idname(item) -> str:
    """The socket type of a group input with its subtype (a factor's slider, an angle in degrees), as a group node shows it."""
    subtyped = item.socket_type + getattr(item, "subtype", "NONE").title().replace("_", "")
    return subtyped if hasattr(bpy.types, subtyped) else item.socket_type


def usable_inputs(node) -> list | None:
    """:func:`group_inputs` of the node's group, or None if it has no usable group."""
    group = node_group(node)
    try:
        return group_inputs(group) if group is not None else None
    except MixmediaError:
        return None


def sync_inputs(node) -> None:
    """One socket per parameter of the node's group, in its order: a socket of the same name and type keeps its value, a
    new one takes the group's default; settings the node kept because they did not fit are applied if they fit now. A
    missing or unusable group leaves the sockets alone (so renaming a group loses no values)."""
    inputs = usable_inputs(node)
    if inputs is None:
        return
    match_sockets(node, inputs)
    if _PENDING in node:
        set_settings(node, node[_PENDING])


def match_sockets(node, inputs) -> None:
    wanted = {param.name: (socket_idname(item), param) for item, param in inputs}
    for socket in input_sockets(node):
        if wanted.get(socket.name, ("",))[0] != socket.bl_idname:
            node.inputs.remove(socket)
    have = {socket.name: socket for socket in input_sockets(node)}
    first = len(node.node_type.inputs)
    for position, (name, (idname, param)) in enumerate(wanted.items(), start=first):
        socket = have.get(name)
        if socket is None:
            socket = node.inputs.new(idname, name, identifier=name)
            socket.default_value = param.default
        described = f"{param.help} ({param.kind}{_range(param)})"
        socket.description = described if len(described.encode()) < _DESCRIPTION_BYTES else param.help
        index = list(node.inputs).index(socket)
        if index != position:
            node.inputs.move(index, position)


#: What a socket's description holds (Blender cuts it there).
_DESCRIPTION_BYTES = 64


def _range(param) -> str:
    return f" in [{param.min:g}, {param.max:g}]" if param.min is not None and param.max is not None else ""


def get_settings(node) -> str:
    """The node's settings: its group sockets' values as ``Name=value, …``, or the text it could not apply."""
    if _PENDING in node:
        return node[_PENDING]
    return settings_text({socket.name: socket.default_value for socket in input_sockets(node)})


def set_settings(node, text: str) -> None:
    """Set the node's group sockets from ``text``, checked against the group; the inputs it leaves out take the group's
    defaults. Text that does not fit (or a missing group) is kept as given, for a render to report (an error raised
    here would only be printed by Blender)."""
    inputs, values = usable_inputs(node), None
    if inputs is not None:
        try:
            values = group_settings(node_group(node), text)
        except MixmediaError:
            pass
    if values is None:
        node[_PENDING] = text
        return
    if _PENDING in node:
        del node[_PENDING]
    match_sockets(node, inputs)
    sockets = {socket.name: socket for socket in input_sockets(node)}
    for _, param in inputs:
        sockets[param.name].default_value = values.get(param.name, param.default)


def filter_problem(node) -> tuple[str, bool]:
    """What is wrong with the node's group or settings, as a line for the node ('' if nothing), and whether choosing the
    group again (:class:`UpdateGroupInputs`) mends it (its group's inputs changed since)."""
    group = node_group(node)
    if group is None:
        return (f"No compositor group {node.mm_group!r}" if node.mm_group else ""), False
    try:
        inputs = group_inputs(group)
        if _PENDING in node:
            group_settings(group, node[_PENDING])
    except MixmediaError as error:
        return str(error), False
    if [(s.name, s.bl_idname) for s in input_sockets(node)] != [(p.name, socket_idname(item)) for item, p in inputs]:
        return "The group's inputs changed", True
    return "", False


def draw_filter_params(node, layout) -> None:
    """The node's group menu and what is wrong with it; the group's inputs are the node's sockets, drawn by Blender."""
    layout.prop_search(node, PARAM_PREFIX + "group", bpy.data, "node_groups", text="Group")
    problem, mendable = filter_problem(node)
    if problem:
        layout.label(text=problem, icon="ERROR")
    if mendable:
        layout.context_pointer_set("node", node)
        layout.operator(UpdateGroupInputs.bl_idname, icon="FILE_REFRESH")


class UpdateGroupInputs(bpy.types.Operator):
    """Give this Compositor Filter node the inputs its group has now (same-named inputs keep their values)"""

    bl_idname = "mixmedia.update_group_inputs"
    bl_label = "Update Inputs"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return getattr(getattr(context, "node", None), "mm_type", "") == FILTER_NODE

    def execute(self, context):
        sync_inputs(context.node)
        return {"FINISHED"}


class BlenderCompositor:
    """What the Compositor Filter node asks of its host (:data:`mixmedia.nodes.catalog.COMPOSITOR`)."""

    render = staticmethod(render_group)
    fingerprint = staticmethod(group_fingerprint)


@bpy.app.handlers.persistent
def keep_asset_library(*_args) -> None:
    """After a file (or the factory settings, which reset the preferences) is loaded, the library is there again."""
    register_asset_library()


def register() -> None:
    bpy.utils.register_class(UpdateGroupInputs)
    catalog.COMPOSITOR.host = BlenderCompositor
    register_asset_library()
    if keep_asset_library not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(keep_asset_library)


def unregister() -> None:
    catalog.COMPOSITOR.host = None
    if keep_asset_library in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(keep_asset_library)
    unregister_asset_library()
    bpy.utils.unregister_class(UpdateGroupInputs)


if __name__ == "__main__":
    print(write_asset_library())

