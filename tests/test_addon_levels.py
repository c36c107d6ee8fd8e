"""The sidebar's Levels and Filters in real Blender (the bpy module): it shows the tree it looks at, and a level's menu
changes that level's node in place."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from mixmedia import nodes

from tests.test_addon import drawn_boxes, photo_tree

PAPER = ["watercolor", "oil", "pencil"]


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


def test_a_preset_with_a_face_level_shows_it(blank, photo_path):
    from mixmedia.addon.convert import new_tree

    from mixmedia.addon.levels import level_titles

    tree = new_tree(nodes.load_preset("portrait"), "portrait")
    assert tree.levels == 3 and menus(tree) == ["oil", "pencil", "watercolor"]
    assert level_titles(tree, 3) == ["Low", "High", "Face"]  # two detail levels, then the face's
    assert level_titles(photo_tree(blank, photo_path, PAPER + ["oil"]), 4) == ["Low", "Level 2", "Level 3", "High"]


def test_a_menu_changes_its_node_in_place_keeping_its_links_and_shared_settings(blank, photo_path):
    from mixmedia.addon import evaluate

    tree = photo_tree(blank, photo_path, PAPER)
    node = tree.nodes["paint1"]
    node.mm_stroke_length, node.mm_seed, node.location, node.label = 7, 11, (123.0, -456.0), "middle"
    node.mm_view = True
    links, count = links_of(node), len(tree.nodes)
    tree.filter_1 = "impressionist"
    swapped = tree.nodes["paint1"]
    assert swapped.mm_type == "filter.impressionist" and len(tree.nodes) == count
    assert (swapped.mm_stroke_length, swapped.mm_seed, tuple(swapped.location), swapped.label) == (7, 11, (123.0, -456.0), "middle")
    assert not swapped.is_property_set("mm_brush")  # not set on the oil node: the impressionist's default
    assert swapped.mm_view and [n.name for n in tree.nodes if getattr(n, "mm_view", False)] == ["paint1"]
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


# --- the habits of Blender's editors: tooltips, menus, Ctrl G, preferences --------------------------------------------


def test_tooltips_come_from_the_declarations(blank):
    from mixmedia.addon import tree as addon_tree
    from mixmedia.addon.names import PARAM_PREFIX

    tree = blank.data.node_groups.new("tips", "MixmediaNodeTree")
    for node_type in nodes.NODE_TYPES.values():
        cls = addon_tree.node_class(node_type.id)
        assert cls.bl_rna.description == node_type.help, node_type.id  # the Add menu's tooltip
        for param in node_type.params:
            assert cls.bl_rna.properties[PARAM_PREFIX + param.name].description == param.help, (node_type.id, param.name)
        node = tree.nodes.new(cls.bl_idname)
        for declared, socket in zip((*node_type.inputs, *node_type.outputs), (*node.inputs, *node.outputs)):
            assert socket.description == (declared.help or declared.type.help) != "", (node_type.id, declared.name)


def test_every_operator_is_in_the_mixed_media_menu_so_menu_search_finds_it(blank):
    import bpy

    from mixmedia.addon import groups_operators, menus, operators

    listed = {idname for idname, _ in menus.MENU_OPERATORS if idname}
    registered = {cls.bl_idname for cls in (*operators.CLASSES, *groups_operators.CLASSES)}
    assert registered <= listed
    assert all(getattr(bpy.ops.mixmedia, idname.split(".")[1]).get_rna_type().name for idname in listed)  # each one exists
    assert menus.draw_header_menu in bpy.types.NODE_MT_editor_menus._dyn_ui_initialize()


def test_the_preferences_set_the_kernels_threads_and_cache_folder(blank, tmp_path, monkeypatch):
    import sys

    from mixmedia.addon import preferences
    from mixmedia.nodes.host_api import two_threads

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    cls = preferences.MixmediaPreferences
    assert cls.bl_rna.properties["threads"].description and cls.bl_rna.properties["cache_folder"].subtype == "DIR_PATH"
    wanted = SimpleNamespace(threads=1, cache_folder=str(tmp_path))
    try:
        monkeypatch.setitem(sys.modules, "numba", sys.modules.get("numba", object()))  # a kernel has loaded: too late
        preferences.apply(wanted)
        assert not two_threads() and "NUMBA_CACHE_DIR" not in preferences.os.environ
        monkeypatch.delitem(sys.modules, "numba")  # none has: numba will look there
        preferences.apply(wanted)
        assert preferences.os.environ["NUMBA_CACHE_DIR"] == str(tmp_path)
    finally:
        preferences.apply(SimpleNamespace(threads=0, cache_folder=""))
    from mixmedia.nodes.host_api import machine

    assert two_threads() == (machine.usable_cores() > 1)


def test_a_pasted_node_not_linked_yet_does_not_stop_evaluate(blank, photo_path):
    from mixmedia.addon import evaluate
    from mixmedia.addon.names import node_idname

    tree = photo_tree(blank, photo_path, PAPER)
    before = evaluate.evaluate(tree).output.copy()
    stray = tree.nodes.new(node_idname("filter.oil"))  # its image input unlinked
    assert np.array_equal(evaluate.evaluate(tree).output, before)
    stray.mm_view = True  # viewed, it runs, and says what it lacks
    from mixmedia.engine.errors import MixmediaError

    with pytest.raises(MixmediaError, match="required input 'image' is not linked"):
        evaluate.evaluate(tree)
