"""The bundled asset library: one .blend holding the "Mixed Media" compositor group (the paper's staged fusion and
colour mix built of Blender's own nodes), and its catalog, registered as a library in the user's preferences.

    python -m mixmedia.addon.compositor.assets      # rebuild the bundled file (with the oldest Blender that can use it)
"""

from __future__ import annotations

from pathlib import Path

import bpy
import numpy as np

from mixmedia.nodes import NODE_TYPES
from mixmedia.nodes.host_api import LAB_MIX

from .groups import COMPOSITOR_TREE, FIRST_BLENDER, check_blender, socket_by_identifier


#: The bundled asset library: one .blend with the "Mixed Media" compositor group, and its catalog.
ASSETS_DIR = Path(__file__).resolve().parent.parent / "assets"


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
    build.link(given.outputs["Photo"], socket_by_identifier(over.inputs, "A_Color"))
    build.link(given.outputs["Painting"], socket_by_identifier(over.inputs, "B_Color"))
    painted_rgba = build.node("CompositorNodeSeparateColor", mode="RGB")
    build.link(socket_by_identifier(over.outputs, "Result_Color"), painted_rgba.inputs[0])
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
        self.link(a, socket_by_identifier(node.inputs, "A_Float"))
        self.link(b, socket_by_identifier(node.inputs, "B_Float"))
        return socket_by_identifier(node.outputs, "Result_Float")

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
        [0, 1], to LMS, raised by the offset, natural log, to lαβ (the engine's :func:`~mixmedia.engine.color.rgb_to_lab`)."""
        split = colour if hasattr(colour, "outputs") else self.node("CompositorNodeSeparateColor", mode="RGB")
        if split is not colour:
            self.link(colour, split.inputs[0])
        rgb = [self.math("MAXIMUM", split.outputs[c], 0.0, clamp=True) for c in range(3)]
        lms = [self.math("ADD", value, LAB_MIX.offset) for value in self.transform(LAB_MIX.rgb_to_lms, rgb)]
        logs = [self.math("LOGARITHM", value, np.e) for value in lms]
        return dict(zip(channels, self.transform(LAB_MIX.ln_lms_to_lab, logs, rows=channels)))

    def linear_rgb(self, lab: list) -> list:
        """The scene-linear RGB of lαβ values, clipped to [0, 1] (the engine's :func:`~mixmedia.engine.color.lab_to_rgb`)."""
        lms = [self.math("SUBTRACT", self.math("EXPONENT", value), LAB_MIX.offset) for value in self.transform(LAB_MIX.lab_to_ln_lms, lab)]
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
    (``python -m mixmedia.addon.compositor.assets`` rebuilds it; build it with the oldest Blender that can use it, 5.0.)"""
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


if __name__ == "__main__":
    print(write_asset_library())
