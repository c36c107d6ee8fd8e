"""Node groups of Mixed Media nodes: the group node, its sockets, and making and undoing a group.

A group is a Mixed Media tree of its own, with Blender's Group Input and Group Output nodes, whose interface sockets
are the links that crossed the cut when it was made. The group node is a ``NodeCustomGroup`` (so Blender counts the
tree's users, links it between files and lists it in the node's tree chooser), but Blender does not give a Python
group node its sockets: :func:`sync_sockets` makes them from the tree's interface, after every edit of either tree.
Blender's own Make Group, Ungroup and Edit Group act on the built-in tree types only; :mod:`.groups_operators` does them
here. An evaluation sees no groups: :mod:`.convert` flattens them.
"""

from __future__ import annotations

import bpy
from mathutils import Vector

from .names import TREE_ID

GROUP_NODE_ID = "MixmediaNodeGroup"
GROUP_INPUT, GROUP_OUTPUT = "NodeGroupInput", "NodeGroupOutput"
#: Nodes a group does not take in: frames hold no data, and a group has its own Group Input and Output.
NOT_GROUPED = {"NodeFrame", GROUP_INPUT, GROUP_OUTPUT}
#: Properties of a node that are not copied into or out of a group: Blender's own (read-only or set by the tree) and
#: the key to a node's volatile state (a copy gets its own).
NOT_COPIED = {"rna_type", "name", "type", "location", "parent", "select", "inputs", "outputs", "internal_links", "dimensions",
              "mm_identifier", "bl_idname", "bl_label", "bl_description", "bl_icon", "bl_static_type", "bl_width_default",
              "bl_width_min", "bl_width_max", "bl_height_default", "bl_height_min", "bl_height_max"}
#: Room between a group's nodes and its Group Input and Output nodes.
MARGIN = 80.0


def is_group_node(node) -> bool:
    return node.bl_idname == GROUP_NODE_ID


def is_group_tree(tree) -> bool:
    """Whether ``tree`` is a group (it has a Group Input or Output node) rather than a tree that paints a photo."""
    return any(node.bl_idname in (GROUP_INPUT, GROUP_OUTPUT) for node in tree.nodes)


def contains(tree, other) -> bool:
    """Whether ``tree`` is ``other`` or holds it in a group, at any depth."""
    if tree == other:
        return True
    return any(is_group_node(node) and node.node_tree is not None and contains(node.node_tree, other) for node in tree.nodes)


class MixmediaGroupNode(bpy.types.NodeCustomGroup):
    """A group of Mixed Media nodes: Tab goes in, Ctrl Alt G ungroups"""

    bl_idname = GROUP_NODE_ID
    bl_label = "Group"
    bl_icon = "NODETREE"
    bl_width_default = 180

    @classmethod
    def poll(cls, tree):
        return tree.bl_idname == TREE_ID

    def draw_buttons(self, context, layout):
        layout.template_ID(self, "node_tree")

    def draw_label(self):
        return self.node_tree.name if self.node_tree is not None else "Group"


def interface_sockets(tree, in_out: str) -> list:
    return [item for item in tree.interface.items_tree if item.item_type == "SOCKET" and item.in_out == in_out]


def sync_sockets(node) -> bool:
    """Give the group node the sockets of its tree's interface (names, types, order), keeping its links; whether it
    changed anything."""
    tree = node.node_tree
    changed = False
    for sockets, in_out in ((node.inputs, "INPUT"), (node.outputs, "OUTPUT")):
        wanted = interface_sockets(tree, in_out) if tree is not None else []
        if [(s.identifier, s.bl_idname) for s in sockets] != [(i.identifier, i.socket_type) for i in wanted]:
            rebuild_sockets(node, sockets, wanted, in_out)
            changed = True
        for socket, item in zip(sockets, wanted):
            if socket.name != item.name:
                socket.name = item.name
                changed = True
    return changed


def rebuild_sockets(node, sockets, wanted, in_out: str) -> None:
    links = node.id_data.links
    kept = [(link.from_socket, link.to_socket.identifier) if in_out == "INPUT" else (link.from_socket.identifier, link.to_socket)
            for socket in sockets for link in socket.links]
    sockets.clear()
    for item in wanted:
        made = sockets.new(item.socket_type, item.name, identifier=item.identifier)
        made.description = item.description
    for ends in kept:
        if in_out == "INPUT":
            target = by_identifier(sockets, ends[1])
            if target is not None:
                links.new(ends[0], target)
        else:
            source = by_identifier(sockets, ends[0])
            if source is not None:
                links.new(source, ends[1])


def by_identifier(sockets, identifier: str):
    return next((socket for socket in sockets if socket.identifier == identifier), None)


def sync_users(tree) -> list:
    """Bring every group node of ``tree`` and every group node that uses ``tree`` up to date; the trees whose group
    nodes changed (their results may have)."""
    changed = []
    for other in bpy.data.node_groups:
        if other.bl_idname != TREE_ID:
            continue
        nodes = [n for n in other.nodes if is_group_node(n) and (other == tree or n.node_tree == tree)]
        if any([sync_sockets(node) for node in nodes]) and other != tree:
            changed.append(other)
    return changed


def group_output(tree):
    """The Group Output node that gives the group's results (the active one, as Blender reads it), or None."""
    outputs = [node for node in tree.nodes if node.bl_idname == GROUP_OUTPUT]
    return next((node for node in outputs if node.is_active_output), outputs[0] if outputs else None)


def copy_node(node, nodes, offset: Vector):
    """A copy of ``node`` in ``nodes`` (another tree's), moved by ``offset``: its settings (only those set, so a preset
    written from it is the same document), size, mute, label and colour; a group node keeps its tree."""
    made = nodes.new(node.bl_idname)
    made.name = node.name  # Blender numbers it if the name is taken
    for prop in node.bl_rna.properties:
        name = prop.identifier
        if name in NOT_COPIED or prop.is_readonly and prop.type != "POINTER":
            continue
        if prop.is_runtime and not node.is_property_set(name):
            continue
        if prop.type == "POINTER" and (prop.is_readonly or name == "node_tree" and not is_group_node(node)):
            continue
        setattr(made, name, getattr(node, name))
    made.location = absolute_location(node) + offset
    if is_group_node(made):
        sync_sockets(made)
    return made


def absolute_location(node) -> Vector:
    """Where ``node`` is in its tree: before Blender 4.4 a node in a frame has its location relative to the frame's."""
    if hasattr(node, "location_absolute"):
        return Vector(node.location_absolute)
    location = Vector(node.location)
    parent = node.parent
    while parent is not None:
        location += parent.location
        parent = parent.parent
    return location
