"""The "Mixed Media" compositor group the extension ships as an asset: its library registered with a catalog, the asset listed
and appended, and what it renders from a render's layers against the same re-mix computed here in numpy."""

from __future__ import annotations

import uuid

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.exr import read_multilayer
from mixmedia.nodes import cli

pytest.importorskip("OpenEXR")
#: Blender's YUV (BT.709), as its Separate/Combine Color nodes use it.
RGB_TO_YUV = np.array([[0.2126, 0.7152, 0.0722], [-0.09991, -0.33609, 0.436], [0.615, -0.55861, -0.05639]], np.float64)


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
    assert f"{compositor.CATALOG_ID}:Mixed Media:Mixed Media" in catalogs and uuid.UUID(compositor.CATALOG_ID)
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
    made = compositor.make_mix_group("made now")
    def value(socket):
        default = getattr(socket, "default_value", None)
        return tuple(round(v, 6) for v in default) if hasattr(default, "__len__") else default

    def shape(tree):
        return [(s.name, s.in_out, s.socket_type, value(s)) for s in tree.interface.items_tree]

    assert shape(group) == shape(made)  # the bundled file is up to date (python -m mixmedia.addon.compositor rebuilds it)
    assert {"Photo", "Painting", "Colour Mix", "Level 0", "Opacity 7"} <= {s.name for s in group.interface.items_tree}


def expected_mix(passes, opacities: dict[int, float], colour: float) -> np.ndarray:
    photo, painting = passes["photo"].astype(np.float64), passes["fuse2"].astype(np.float64)
    hidden = sum(passes[f"close_level{k}"] * (1.0 - opacity) for k, opacity in opacities.items())
    shown = np.clip(1.0 - hidden, 0.0, 1.0)[..., None]
    over = photo + shown * (painting - photo)
    yuv_over, yuv_photo = over @ RGB_TO_YUV.T, photo @ RGB_TO_YUV.T
    yuv = yuv_over.copy()
    yuv[..., 1:] = yuv_photo[..., 1:] + colour * (yuv_over[..., 1:] - yuv_photo[..., 1:])
    return yuv @ np.linalg.inv(RGB_TO_YUV).T


def render_mix(bpy, group, layers_path, opacities: dict[int, float], colour: float) -> np.ndarray:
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
    mix.inputs["Colour Mix"].default_value = colour
    tree.links.new(mix.outputs["Image"], out.inputs["Image"])
    width, height = compositor.image_size(image)
    try:
        return compositor.render_tree(tree, width, height)[..., :3]
    finally:
        bpy.data.node_groups.remove(tree)


def test_the_group_re_mixes_the_layers_in_the_compositor(blender5, layers):
    group = appended_group(blender5)
    passes = read_multilayer(layers)
    untouched = render_mix(blender5, group, layers, {0: 1.0, 1: 1.0, 2: 1.0}, 1.0)
    assert np.abs(untouched - passes["fuse2"]).max() <= 1e-4  # all opacities 1, colour from the painting: the painting
    graded = render_mix(blender5, group, layers, {1: 0.25, 2: 0.0}, 0.3)
    assert np.abs(graded - expected_mix(passes, {1: 0.25, 2: 0.0}, 0.3)).max() <= 1e-4
    assert np.abs(graded - untouched).mean() > 0.005  # the controls did something
    level2 = passes["close_level2"] > 0.5
    photo_only = render_mix(blender5, group, layers, {2: 0.0}, 1.0)
    assert np.abs(photo_only[level2] - passes["photo"][level2]).max() <= 1e-4  # opacity 0: the photo shows in that level
    assert np.abs(photo_only[~level2] - passes["fuse2"][~level2]).max() <= 1e-4
