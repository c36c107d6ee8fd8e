"""The node editor's group operators in a Mixed Media tree, on Blender's keys: Make Group (Ctrl G), Ungroup (Ctrl Alt G,
Alt G), Edit Group (Tab in and out, Ctrl Tab out), and the Add menu's Group items (every group of the file that may go
into the tree being edited). Blender's own operators for these act on its built-in tree types only."""

from __future__ import annotations

import bpy
import nodeitems_utils

from mixmedia.nodes.host_api import MixmediaError

from .groups import GROUP_NODE_ID, contains, is_group_node, is_group_tree
from .groups_edit import make_group, ungroup
from .names import TREE_ID


def in_mixmedia_tree(context) -> bool:
    return getattr(context.space_data, "tree_type", "") == TREE_ID and context.space_data.edit_tree is not None


def is_selected_group(node) -> bool:
    return node.select and is_group_node(node) and node.node_tree is not None


class InMixmediaTree:
    """The group operators' poll: a Mixed Media tree is being edited."""

    @classmethod
    def poll(cls, context):
        return in_mixmedia_tree(context)


class MIXMEDIA_OT_make_group(InMixmediaTree, bpy.types.Operator):
    """Make a group of the selected nodes: the links that cross the cut become the group's sockets"""

    bl_idname = "mixmedia.make_group"
    bl_label = "Make Group"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        tree = context.space_data.edit_tree
        try:
            node = make_group(tree, [node for node in tree.nodes if node.select])
        except MixmediaError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"made the group {node.node_tree.name!r} (Tab goes in)")
        return {"FINISHED"}


class MIXMEDIA_OT_ungroup(InMixmediaTree, bpy.types.Operator):
    """Put the nodes of the selected groups back in their place"""

    bl_idname = "mixmedia.ungroup"
    bl_label = "Ungroup"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        tree = context.space_data.edit_tree
        chosen = [node for node in tree.nodes if is_selected_group(node)]
        if not chosen:
            self.report({"ERROR"}, "select a group node to ungroup")
            return {"CANCELLED"}
        for node in chosen:
            ungroup(tree, node)
        return {"FINISHED"}


class MIXMEDIA_OT_edit_group(InMixmediaTree, bpy.types.Operator):
    """Go into the selected group to edit it, or back out of the group being edited"""

    bl_idname = "mixmedia.edit_group"
    bl_label = "Edit Group"

    exit: bpy.props.BoolProperty(name="Exit", description="Only go back out of the group being edited")

    def execute(self, context):
        space = context.space_data
        node = space.edit_tree.nodes.active
        if not self.exit and node is not None and is_selected_group(node):
            space.path.append(node.node_tree, node=node)
            return {"FINISHED"}
        if len(space.path) > 1:
            space.path.pop()
            return {"FINISHED"}
        return {"CANCELLED"}


def group_items(context):
    """The Add menu's Group items: every group of the file except those that would contain the tree being edited."""
    edited = getattr(context.space_data, "edit_tree", None) if context is not None else None
    for tree in sorted(bpy.data.node_groups, key=lambda t: t.name):
        if tree.bl_idname == TREE_ID and is_group_tree(tree) and edited is not None and not contains(tree, edited):
            yield nodeitems_utils.NodeItem(GROUP_NODE_ID, label=tree.name, settings={"node_tree": f"bpy.data.node_groups[{tree.name!r}]"})


CLASSES = (MIXMEDIA_OT_make_group, MIXMEDIA_OT_ungroup, MIXMEDIA_OT_edit_group)
#: (operator, key, modifiers, properties): Blender's keys for its group operators.
KEYS = ((MIXMEDIA_OT_make_group, "G", {"ctrl": True}, {}), (MIXMEDIA_OT_ungroup, "G", {"ctrl": True, "alt": True}, {}),
        (MIXMEDIA_OT_ungroup, "G", {"alt": True}, {}), (MIXMEDIA_OT_edit_group, "TAB", {}, {}),
        (MIXMEDIA_OT_edit_group, "TAB", {"ctrl": True}, {"exit": True}))
_keymap_items: list = []


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    keyconfig = bpy.context.window_manager.keyconfigs.addon
    if keyconfig is None:  # no window manager's key configurations (blender -b)
        return
    keymap = keyconfig.keymaps.new(name="Node Editor", space_type="NODE_EDITOR")
    for operator, key, modifiers, properties in KEYS:
        item = keymap.keymap_items.new(operator.bl_idname, key, "PRESS", **modifiers)
        for name, value in properties.items():
            setattr(item.properties, name, value)
        _keymap_items.append((keymap, item))


def unregister() -> None:
    while _keymap_items:
        keymap, item = _keymap_items.pop()
        keymap.keymap_items.remove(item)
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
