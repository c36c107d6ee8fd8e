"""Making a group of nodes and undoing one, as Blender's Make Group (Ctrl G) and Ungroup (Ctrl Alt G) do in its own
editors: the links that cross the cut become the group's inputs and outputs (one per output socket feeding across,
named after the socket inside), the group node goes where the nodes were, and every link is kept."""

from __future__ import annotations

import bpy
from mathutils import Vector

from mixmedia.nodes.host_api import MixmediaError

from .groups import (GROUP_INPUT, GROUP_NODE_ID, GROUP_OUTPUT, MARGIN, NOT_GROUPED, absolute_location, by_identifier, copy_node,
                     group_output, is_group_node, sync_sockets)
from .names import TREE_ID
from .state import building


def make_group(tree, nodes, name: str = "Mixed Media Group"):
    """Move ``nodes`` of ``tree`` into a new group tree; the group node that replaces them."""
    nodes = [node for node in nodes if node.bl_idname not in NOT_GROUPED]
    if not nodes:
        raise MixmediaError("select the nodes to group (frames and Group Input/Output nodes are not grouped)")
    chosen = {node.name for node in nodes}
    group = bpy.data.node_groups.new(name, TREE_ID)
    group.use_fake_user = True  # listed in the Add menu's Group items even while no group node uses it
    center = sum((absolute_location(node) for node in nodes), Vector((0.0, 0.0))) / len(nodes)
    with building(group):
        copies = {node.name: copy_node(node, group.nodes, -center) for node in nodes}
        inputs, outputs = group.nodes.new(GROUP_INPUT), group.nodes.new(GROUP_OUTPUT)
        left = min(copy.location.x for copy in copies.values()) - MARGIN - inputs.width
        inputs.location, outputs.location = (left, 0.0), (max(c.location.x + c.width for c in copies.values()) + MARGIN, 0.0)
        crossing = link_inside(tree, group, chosen, copies, inputs, outputs)
        group.nodes.foreach_set("select", [False] * len(group.nodes))
    with building(tree):
        node = tree.nodes.new(GROUP_NODE_ID)
        node.node_tree = group
        sync_sockets(node)
        node.location = center
        for outer_socket, identifier, kind in crossing:
            if kind == "INPUT":
                tree.links.new(outer_socket, by_identifier(node.inputs, identifier))
            else:
                tree.links.new(by_identifier(node.outputs, identifier), outer_socket)
        for chosen_node in nodes:
            tree.nodes.remove(chosen_node)
        node.select = True
        tree.nodes.active = node
    return node


def link_inside(tree, group, chosen, copies, inputs, outputs) -> list:
    """Link the copies in ``group`` as the chosen nodes were linked, through new interface sockets where a link crossed
    the cut; the outer ends of the crossing links, to link the group node to."""
    made: dict = {}  # the outer (input) or inner (output) socket an interface socket stands for -> its identifier
    crossing = []
    for link in list(tree.links):
        source_in, target_in = link.from_node.name in chosen, link.to_node.name in chosen
        if source_in and target_in:
            group.links.new(copy_socket(copies, link.from_socket, "outputs"), copy_socket(copies, link.to_socket, "inputs"))
        elif target_in:
            inner = copy_socket(copies, link.to_socket, "inputs")
            identifier = interface_socket(group, made, link.from_socket, inner, "INPUT")
            group.links.new(by_identifier(inputs.outputs, identifier), inner)
            crossing.append((link.from_socket, identifier, "INPUT"))
        elif source_in:
            inner = copy_socket(copies, link.from_socket, "outputs")
            key = (link.from_node.name, link.from_socket.identifier)
            fresh = key not in made
            identifier = interface_socket(group, made, key, inner, "OUTPUT")
            if fresh:
                group.links.new(inner, by_identifier(outputs.inputs, identifier))
            crossing.append((link.to_socket, identifier, "OUTPUT"))
    return crossing


def interface_socket(group, made: dict, key, inner, in_out: str) -> str:
    """The identifier of the group's interface socket for ``key``, made the first time (named and typed after the inner
    socket ``inner``)."""
    key = key if isinstance(key, tuple) else (key.node.name, key.identifier)
    if key not in made:
        item = group.interface.new_socket(inner.name, in_out=in_out, socket_type=inner.bl_idname)
        item.description = inner.description
        made[key] = item.identifier
    return made[key]


def copy_socket(copies, socket, side: str):
    return by_identifier(getattr(copies[socket.node.name], side), socket.identifier)


def ungroup(tree, node) -> list:
    """Put the nodes of the group node ``node`` back into ``tree`` in its place, linked as they were through the group;
    the nodes put back. The group's tree stays (other group nodes may use it)."""
    if not is_group_node(node) or node.node_tree is None:
        raise MixmediaError(f"node {node.name!r} is not a node group")
    group = node.node_tree
    inner = [n for n in group.nodes if n.bl_idname not in NOT_GROUPED]
    with building(tree):
        copies = {n.name: copy_node(n, tree.nodes, absolute_location(node)) for n in inner}
        feeds = {s.identifier: s.links[0].from_socket for s in node.inputs if s.is_linked}
        fed = {s.identifier: [link.to_socket for link in s.links] for s in node.outputs}
        output = group_output(group)
        for link in group.links:
            source, target = link.from_node, link.to_node
            if source.bl_idname == GROUP_INPUT and target.name in copies and link.from_socket.identifier in feeds:
                tree.links.new(feeds[link.from_socket.identifier], copy_socket(copies, link.to_socket, "inputs"))
            elif target == output and source.name in copies:
                for outer in fed.get(link.to_socket.identifier, []):
                    tree.links.new(copy_socket(copies, link.from_socket, "outputs"), outer)
            elif source.name in copies and target.name in copies:
                tree.links.new(copy_socket(copies, link.from_socket, "outputs"), copy_socket(copies, link.to_socket, "inputs"))
        tree.nodes.remove(node)
        for made in copies.values():
            made.select = True
    return list(copies.values())
