"""The sidebar's Levels and Filters in real Blender (the bpy module): it shows the tree it looks at, and a level's menu
changes that level's node in place."""

from __future__ import annotations

import numpy as np
import pytest

from mixmedia import nodes

from tests.test_addon import drawn_boxes, photo_tree

PAPER = ["watercolor", "oil", "pencil"]


@pytest.fixture
def blank(bpy):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy


@pytest.fixture(scope="module")
def photo_path(tmp_path_factory):
    import cv2
    from skimage import data

    from mixmedia import engine
    from mixmedia.engine.io.images import Picture

    rgb = cv2.resize(data.coffee(), (96, 64), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    return engine.write(tmp_path_factory.mktemp("photo") / "coffee.png", Picture(rgb))


def menus(tree) -> list[str]:
    return [getattr(tree, f"filter_{k}") for k in range(tree.levels)]


def links_of(node) -> set[tuple[str, str, str, str]]:
    return {(link.from_node.name, link.from_socket.identifier, link.to_node.name, link.to_socket.identifier)
            for socket in (*node.inputs, *node.outputs) for link in socket.links}


def test_the_menus_show_the_filters_of_the_tree_they_look_at(blank, photo_path):
    tree = photo_tree(blank, photo_path, PAPER)
    assert tree.levels == 3 and menus(tree) == PAPER
    other = photo_tree(blank, photo_path, ["oil", "none", "cartoon", "ink_outlines"], name="four")
    assert other.levels == 4 and menus(other) == ["oil", "none", "cartoon", "ink_outlines"]
    tree.nodes["paint2"].mute = True  # a muted filter passes the photo on: the level shows the photo
    assert menus(tree) == ["watercolor", "oil", "none"]


def test_a_preset_with_a_face_level_shows_it(blank):
    from mixmedia.addon.convert import new_tree

    tree = new_tree(nodes.load_preset("portrait"), "portrait")
    assert tree.levels == 3 and menus(tree) == ["oil", "pencil", "watercolor"]


def test_a_menu_changes_its_node_in_place_keeping_its_links_and_shared_settings(blank, photo_path):
    from mixmedia.addon import evaluate

    tree = photo_tree(blank, photo_path, PAPER)
    node = tree.nodes["paint1"]
    node.mm_stroke_length, node.mm_seed, node.location, node.label = 7, 11, (123.0, -456.0), "middle"
    links, count = links_of(node), len(tree.nodes)
    tree.filter_1 = "impressionist"
    swapped = tree.nodes["paint1"]
    assert swapped.mm_type == "filter.impressionist" and len(tree.nodes) == count
    assert (swapped.mm_stroke_length, swapped.mm_seed, tuple(swapped.location), swapped.label) == (7, 11, (123.0, -456.0), "middle")
    assert not swapped.is_property_set("mm_brush")  # not set on the oil node: the impressionist's default
    assert links_of(swapped) == links
    assert menus(tree) == ["watercolor", "impressionist", "pencil"]
    assert tree.nodes["photo"].blender_image is not None  # nothing else rebuilt
    result = evaluate.evaluate(tree)
    assert result.output.shape == (64, 96, 3)


def test_none_mutes_the_node_and_a_filter_brings_it_back_with_its_settings(blank, photo_path):
    from mixmedia.addon import evaluate
    from mixmedia.addon.convert import tree_to_graph

    tree = photo_tree(blank, photo_path, PAPER)
    tree.nodes["paint0"].mm_wash = 12.5
    tree.filter_0 = "none"
    assert tree.nodes["paint0"].mute and menus(tree) == ["none", "oil", "pencil"]
    muted = evaluate.evaluate(tree).output.copy()
    tree.filter_0 = "watercolor"
    assert not tree.nodes["paint0"].mute and tree.nodes["paint0"].mm_wash == pytest.approx(12.5)
    assert tree_to_graph(tree)[0].nodes["paint0"].params == {"wash": 12.5}
    assert np.abs(evaluate.evaluate(tree).output - muted).mean() > 0.005  # painted again


def test_a_level_painted_by_the_photo_gets_a_new_filter_node_between(blank, photo_path):
    from mixmedia.addon import layout

    tree = photo_tree(blank, photo_path, ["oil", "none", "pencil"])
    assert "paint1" not in tree.nodes
    tree.filter_1 = "cartoon"
    (added,) = [n for n in tree.nodes if n.mm_type == "filter.cartoon"]
    assert links_of(added) == {("photo", "image", added.name, "image"), (added.name, "image", "fuse1", "source")}
    assert menus(tree) == ["oil", "cartoon", "pencil"]
    assert [pair for pair in layout.overlapping(drawn_boxes(tree)) if added.name in pair] == []


def test_a_level_painted_by_another_node_is_named_not_changed(blank, photo_path):
    tree = photo_tree(blank, photo_path, PAPER)
    reroute = tree.nodes.new("NodeReroute")
    tree.links.new(tree.nodes["paint1"].outputs["image"], reroute.inputs[0])
    tree.links.new(reroute.outputs[0], tree.nodes["fuse1"].inputs["source"])
    assert menus(tree) == PAPER  # through a reroute
    color = tree.nodes["color"]
    tree.links.new(color.outputs["image"], tree.nodes["fuse1"].inputs["source"])
    from mixmedia.addon.levels import tree_levels

    assert tree_levels(tree)[1].medium is None and tree_levels(tree)[1].node == color
    tree.filter_1 = "pencil"  # not a filter's node: left as it is
    assert tree.nodes["fuse1"].inputs["source"].links[0].from_node == color


def test_more_levels_are_chosen_then_built(blank, photo_path):
    tree = photo_tree(blank, photo_path, PAPER)
    tree.levels = 4
    assert tree.levels == 4 and len([n for n in tree.nodes if n.mm_type.startswith("filter.")]) == 3  # chosen, not built
    tree.filter_3 = "ink_outlines"
    assert menus(tree) == PAPER + ["ink_outlines"]
    assert blank.ops.mixmedia.build(tree=tree.name) == {"FINISHED"}
    assert tree.levels == 4 and menus(tree) == PAPER + ["ink_outlines"]
    assert tree.nodes["paint3"].mm_type == "filter.ink_outlines"
    tree.levels = 4
    assert tree.mm_chosen_levels == 0  # the tree's own count: nothing chosen


def test_an_empty_tree_offers_the_default_look_to_build(blank):
    tree = blank.data.node_groups.new("empty", "MixmediaNodeTree")
    assert tree.levels == 3 and menus(tree) == list(nodes.DEFAULT_FILTERS)


def test_bake_levels_gives_the_levels_colours_as_a_palette_and_a_hard_edged_brush(blank, photo_path):
    from mixmedia.addon import painting
    from mixmedia.nodes.pictures import level_palette

    tree = photo_tree(blank, photo_path, PAPER)
    assert blank.ops.mixmedia.bake_levels(tree=tree.name, node="close") == {"FINISHED"}
    palette = blank.context.scene.tool_settings.image_paint.palette
    assert palette.name == painting.PALETTE
    assert np.allclose([swatch.color[:] for swatch in palette.colors], level_palette(3), atol=1e-6)
    brush = blank.data.brushes[painting.BRUSH]
    falloff = next(name for name in painting.FALLOFF_PRESETS if hasattr(brush, name))
    assert getattr(brush, falloff) == "CONSTANT" and brush.strength == 1.0 and brush.asset_data is not None
    assert blank.ops.mixmedia.bake_levels(tree=tree.name, node="close") == {"FINISHED"}  # again: the same palette and brush
    assert len(palette.colors) == 3 and list(blank.data.brushes).count(brush) == 1 and len(blank.data.palettes) == 1
