"""The "Mixed Media" compositor group the extension ships as an asset: its library registered with a catalog, the asset listed
and appended, and what it renders from a render's layers against the same re-mix by the engine (its lαβ colour mix)."""

from __future__ import annotations

import uuid

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.color import color_mix, linear_to_srgb, srgb_to_linear
from mixmedia.engine.io.exr import read_multilayer
from mixmedia.nodes.apps import cli

pytest.importorskip("OpenEXR")
#: How close the group's re-mix (the compositor's 32-bit math nodes on exact linear values) comes to the engine's (its
#: sRGB curves from tables within 2e-5), in linear light: 2e-6 measured on bpy 5.0.1.
MIX_TOLERANCE = 1e-5


@pytest.fixture(scope="module")
def layers(tmp_path_factory):
    folder = tmp_path_factory.mktemp("layers")
    cv2.imwrite(str(folder / "coffee.png"), cv2.resize(data.coffee(), (120, 80), interpolation=cv2.INTER_AREA)[..., ::-1])
    assert cli.main(["render", str(folder / "coffee.png"), "-o", str(folder / "out.exr")]) == 0
    return folder / "out.exr"


def test_the_library_is_registered_with_a_catalog_and_lists_the_asset(blender5):
    from mixmedia.addon import compositor

    library = blender5.context.preferences.filepaths.asset_libraries[compositor.ASSET_LIBRARY]
    assert library.path.rstrip("/") == str(compositor.ASSETS_DIR)
    catalogs = (compositor.ASSETS_DIR / "blender_assets.cats.txt").read_text().splitlines()
    entry = f"{compositor.CATALOG_ID}:Compositing/Creative/Mixed Media:Compositing-Creative-Mixed Media"
    assert entry in catalogs and uuid.UUID(compositor.CATALOG_ID)  # under Blender's "Creative", ticked on the Asset Shelf
    with blender5.data.libraries.load(str(compositor.ASSETS_DIR / compositor.ASSET_FILE), assets_only=True) as (found, _):
        assert found.node_groups == [compositor.MIX_GROUP]


def appended_group(bpy):
    from mixmedia.addon import compositor

    with bpy.data.libraries.load(str(compositor.ASSETS_DIR / compositor.ASSET_FILE), assets_only=True) as (found, wanted):
        wanted.node_groups = found.node_groups
    (group,) = wanted.node_groups
    return group


def test_the_appended_asset_is_the_group_the_add_on_makes(blender5):
    from mixmedia.addon import compositor

    group = appended_group(blender5)
    assert group.bl_idname == "CompositorNodeTree" and group.asset_data is not None
    assert group.asset_data.catalog_id == compositor.CATALOG_ID
    assert group.default_group_node_width == compositor.MIX_NODE_WIDTH  # "Colour Mix" and its value both show
    made = compositor.make_mix_group("made now")
    def value(socket):
        default = getattr(socket, "default_value", None)
        return tuple(round(v, 6) for v in default) if hasattr(default, "__len__") else default

    def shape(tree):
        return [(s.name, s.in_out, s.socket_type, value(s)) for s in tree.interface.items_tree]

    assert shape(group) == shape(made)  # the bundled file is up to date (python -m mixmedia.addon.compositor.assets rebuilds it)
    assert {"Photo", "Painting", "Colour Mix", "Level 0", "Opacity 7"} <= {s.name for s in group.interface.items_tree}


def expected_mix(passes, opacities: dict[int, float], colour: float) -> np.ndarray:
    """The re-mix by the engine: each level's painting over the photo at its opacity, in linear light as the compositor
    mixes, then the engine's colour mix of that and the photo."""
    photo, painting = passes["photo"], passes["fuse2"]
    hidden = sum(passes[f"close_level{k}"] * (1.0 - opacity) for k, opacity in opacities.items())
    over = photo + np.clip(1.0 - hidden, 0.0, 1.0)[..., None] * (painting - photo)
    return srgb_to_linear(color_mix(linear_to_srgb(over), linear_to_srgb(photo), colour))


def render_mix(bpy, group, layers_path, opacities: dict[int, float], colour: float | None = None) -> np.ndarray:
    """The group in the compositor on the render's layers: photo, last fusion stage, level masks; ``colour`` None keeps its
    default."""
    from mixmedia.addon import compositor

    image = bpy.data.images.load(str(layers_path))
    tree = bpy.data.node_groups.new("grade", "CompositorNodeTree")
    tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    source, mix, out = tree.nodes.new("CompositorNodeImage"), tree.nodes.new("CompositorNodeGroup"), tree.nodes.new("NodeGroupOutput")
    source.image, mix.node_tree = image, group
    tree.links.new(source.outputs["photo"], mix.inputs["Photo"])
    tree.links.new(source.outputs["fuse2"], mix.inputs["Painting"])
    for k in range(3):
        tree.links.new(source.outputs[f"close_level{k}"], mix.inputs[f"Level {k}"])
    for k, opacity in opacities.items():
        mix.inputs[f"Opacity {k}"].default_value = opacity
    if colour is not None:
        mix.inputs["Colour Mix"].default_value = colour
    tree.links.new(mix.outputs["Image"], out.inputs["Image"])
    width, height = compositor.image_size(image)
    try:
        return compositor.render_tree(tree, width, height)[..., :3]
    finally:
        bpy.data.node_groups.remove(tree)


def test_the_group_re_mixes_the_layers_as_the_engine_does(blender5, layers):
    group = appended_group(blender5)
    passes = read_multilayer(layers)
    as_rendered = render_mix(blender5, group, layers, {})
    assert np.abs(as_rendered - passes["Combined"][..., :3]).max() <= MIX_TOLERANCE  # its defaults: the render's result
    graded = render_mix(blender5, group, layers, {1: 0.25, 2: 0.0}, 0.3)
    assert np.abs(graded - expected_mix(passes, {1: 0.25, 2: 0.0}, 0.3)).max() <= MIX_TOLERANCE
    assert np.abs(graded - as_rendered).mean() > 0.005  # the controls did something
    painting = render_mix(blender5, group, layers, {}, 1.0)
    assert np.abs(painting - passes["fuse2"]).max() <= 1e-4  # colour from the painting: the painting, through lαβ and back
    level2 = passes["close_level2"] > 0.5
    photo_there = render_mix(blender5, group, layers, {2: 0.0}, 1.0)
    assert np.abs(photo_there - expected_mix(passes, {2: 0.0}, 1.0)).max() <= MIX_TOLERANCE
    assert np.abs(photo_there[level2] - passes["photo"][level2]).max() <= 1e-4  # opacity 0: the photo shows in that level
    assert np.abs(photo_there[~level2] - passes["fuse2"][~level2]).max() <= 1e-4


def test_the_groups_colour_mix_is_the_color_mix_nodes_parameter(blender5):
    from mixmedia.nodes import NODE_TYPES

    alpha = next(p for p in NODE_TYPES["color_mix"].params if p.name == "alpha")
    colour = appended_group(blender5).interface.items_tree["Colour Mix"]
    assert (colour.default_value, colour.min_value, colour.max_value, colour.description) == (alpha.default, alpha.min, alpha.max, alpha.help)
