"""Node groups of Mixed Media nodes in real Blender (the bpy module): made and undone as Blender's Ctrl G and Ctrl Alt G
do, their sockets named after the links, reused, nested, refused where a group would contain itself, flattened for an
evaluation (the same result as the tree without groups), for Export Preset and across save and reopen."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from mixmedia.engine.errors import MixmediaError
from tests.test_addon import headless, photo_tree


def same_graph(first, second) -> bool:
    """Whether two graphs are the same document but for the order of their nodes."""
    def document(graph):
        data = json.loads(graph.to_json())
        data["nodes"] = sorted(data["nodes"], key=lambda node: node["id"])
        return data

    return document(first) == document(second)


@pytest.fixture
def grouped(blank, photo_path):
    """The standard tree, evaluated, then its oil and watercolour nodes made a group."""
    from mixmedia.addon import evaluate, groups_edit

    tree = photo_tree(blank, photo_path)
    ungrouped = evaluate.evaluate(tree).output
    node = groups_edit.make_group(tree, [tree.nodes["paint0"], tree.nodes["paint1"]])
    return SimpleNamespace(tree=tree, node=node, ungrouped=ungrouped)


def test_make_group_moves_the_nodes_and_turns_crossing_links_into_named_sockets(grouped):
    tree, node = grouped.tree, grouped.node
    assert "paint0" not in tree.nodes and "paint1" not in tree.nodes
    inner = node.node_tree
    assert sorted(n.name for n in inner.nodes) == ["Group Input", "Group Output", "paint0", "paint1"]
    assert inner.nodes["paint0"].mm_type == "filter.oil" and inner.nodes["paint1"].mm_type == "filter.watercolor"
    assert [s.name for s in node.inputs] == ["Image"] and [s.name for s in node.outputs] == ["Image", "Image"]  # one per feed
    assert node.inputs[0].links[0].from_node.name == "photo"
    fed = sorted((link.to_node.name, link.to_socket.identifier) for s in node.outputs for link in s.links)
    assert fed == [("fuse1", "base"), ("fuse1", "source")]
    assert node.select and tree.nodes.active == node


def test_a_grouped_tree_evaluates_to_the_result_of_the_tree_without_groups(grouped, photo_path):
    from mixmedia.addon import evaluate
    from mixmedia.addon.convert import tree_to_graph

    result = evaluate.evaluate(grouped.tree)
    assert np.array_equal(result.output, grouped.ungrouped)
    graph, ids = tree_to_graph(grouped.tree)
    assert ids["Group/paint0"] == "Group__paint0" and graph.nodes["Group__paint0"].type == "filter.oil"
    assert np.abs(headless(grouped.tree, photo_path) - grouped.ungrouped).max() < 1e-4  # the exported preset: flat


def test_ungroup_puts_the_nodes_back_linked_as_before(blank, photo_path):
    from mixmedia.addon import groups_edit
    from mixmedia.addon.convert import tree_to_graph

    tree = photo_tree(blank, photo_path)
    tree.nodes["paint0"].mm_brush = 7
    original, _ = tree_to_graph(tree)
    node = groups_edit.make_group(tree, [tree.nodes["paint0"], tree.nodes["paint1"], tree.nodes["fuse1"]])
    put_back = groups_edit.ungroup(tree, node)
    assert sorted(n.name for n in put_back) == ["fuse1", "paint0", "paint1"] and "Group" not in tree.nodes
    assert same_graph(tree_to_graph(tree)[0], original)
    assert tree.nodes["paint0"].is_property_set("mm_brush") and not tree.nodes["paint1"].is_property_set("mm_wash")  # only what was set


def test_a_group_is_reused_nested_and_evaluates_the_same(grouped):
    from mixmedia.addon import evaluate, groups_edit
    from mixmedia.addon.convert import tree_to_graph

    tree, inner = grouped.tree, grouped.node.node_tree
    outer = groups_edit.make_group(tree, [grouped.node, tree.nodes["fuse1"], tree.nodes["mask1"]])
    assert sorted(s.name for s in outer.inputs) == ["Image", "Levels"] and [s.name for s in outer.outputs] == ["Image"]
    assert np.array_equal(evaluate.evaluate(tree).output, grouped.ungrouped)
    second = tree.nodes.new("MixmediaNodeGroup")
    second.node_tree = inner  # the inner group used a second time, in the outer tree
    tree.update()
    assert [s.name for s in second.inputs] == ["Image"] and len(second.outputs) == 2
    tree.links.new(tree.nodes["photo"].outputs["image"], second.inputs[0])
    tree.links.new(second.outputs[1], tree.nodes["fuse2"].inputs["base"])
    flat, _ = tree_to_graph(tree)
    assert sorted(i for i, n in flat.nodes.items() if n.type == "filter.watercolor") == ["Group_001__Group__paint1", "Group__paint1"]
    assert flat.nodes["fuse2"].inputs["base"] == ("Group__paint1", "image")
    assert np.abs(evaluate.evaluate(tree).output - grouped.ungrouped).max() > 0.01  # the second copy's watercolour took the first fusion's place


def test_a_group_that_would_contain_itself_is_not_offered_and_not_taken(grouped, blank):
    from mixmedia.addon import groups, groups_operators

    inner = grouped.node.node_tree
    assert groups.contains(grouped.tree, inner) and not groups.contains(inner, grouped.tree)
    listed = lambda edited: [item.label for item in groups_operators.group_items(SimpleNamespace(space_data=SimpleNamespace(edit_tree=edited)))]  # noqa: E731
    assert listed(grouped.tree) == ["Mixed Media Group"] and listed(inner) == []  # the Add menu offers no group holding the tree
    loop = inner.nodes.new("MixmediaNodeGroup")
    loop.node_tree = inner  # Blender refuses it too: the pointer stays empty
    assert loop.node_tree is None


def test_the_group_nodes_sockets_follow_the_groups_interface(grouped):
    inner = grouped.node.node_tree
    item = next(i for i in inner.interface.items_tree if i.item_type == "SOCKET" and i.in_out == "INPUT")
    item.name = "Photo"
    inner.interface.new_socket("Second", in_out="INPUT", socket_type=item.socket_type)
    inner.update()
    assert [s.name for s in grouped.node.inputs] == ["Photo", "Second"]
    assert grouped.node.inputs[0].links[0].from_node.name == "photo"  # the link kept


def test_a_muted_group_passes_its_first_input_of_the_type_on(grouped):
    from mixmedia.addon.convert import tree_to_graph

    grouped.node.mute = True
    graph, _ = tree_to_graph(grouped.tree)
    assert graph.nodes["fuse1"].inputs["base"] == ("photo", "image") and "Group__paint0" in graph.nodes


def test_groups_survive_save_and_reopen(grouped, blank, tmp_path):
    from mixmedia.addon import evaluate

    blend = tmp_path / "grouped.blend"
    blank.ops.wm.save_as_mainfile(filepath=str(blend))
    blank.ops.wm.read_factory_settings(use_empty=True)
    blank.ops.wm.open_mainfile(filepath=str(blend))
    tree = blank.data.node_groups["painting"]
    node = tree.nodes["Group"]
    assert [s.name for s in node.inputs] == ["Image"] and all(s.is_linked for s in node.outputs)
    assert np.array_equal(evaluate.evaluate(tree).output, grouped.ungrouped)


def test_make_group_with_nothing_chosen_says_what_to_do(blank):
    from mixmedia.addon import groups_edit, groups_operators

    tree = blank.data.node_groups.new("t", "MixmediaNodeTree")
    with pytest.raises(MixmediaError, match="select the nodes to group"):
        groups_edit.make_group(tree, [])
    space = SimpleNamespace(tree_type="MixmediaNodeTree", edit_tree=tree)
    assert groups_operators.MIXMEDIA_OT_make_group.poll(SimpleNamespace(space_data=space))
    assert not groups_operators.MIXMEDIA_OT_make_group.poll(SimpleNamespace(space_data=SimpleNamespace(tree_type="ShaderNodeTree",
                                                                                                       edit_tree=None)))


def test_a_file_whose_groups_are_trees_of_their_own_still_has_one_tree_to_render(grouped, blank):
    from mixmedia.addon.binding import find_tree

    assert len([t for t in blank.data.node_groups if t.bl_idname == "MixmediaNodeTree"]) == 2
    assert find_tree(SimpleNamespace(space_data=None)) == grouped.tree


def test_an_evaluate_inside_a_group_evaluates_the_tree_it_was_entered_from(grouped):
    from mixmedia.addon.binding import find_tree

    space = SimpleNamespace(node_tree=grouped.tree, edit_tree=grouped.node.node_tree)
    assert find_tree(SimpleNamespace(space_data=space)) == grouped.tree



def test_links_through_reroutes_are_valid_where_the_types_meet(grouped):
    tree = grouped.tree
    reroute = tree.nodes.new("NodeReroute")
    tree.links.new(grouped.node.outputs[0], reroute.inputs[0])
    right = tree.links.new(reroute.outputs[0], tree.nodes["fuse2"].inputs["base"])
    wrong = tree.links.new(reroute.outputs[0], tree.nodes["mask2"].inputs["levels"])
    tree.update()
    assert right.is_valid and not wrong.is_valid
