"""The node editor's "Mixed Media" menu, which holds every operator of the add-on (so that menu search, F3, finds them:
it searches menus), and Ctrl G refused with a message in a Mixed Media tree.

Blender makes node groups only of the trees whose C type names a group node; a Python tree type cannot, so Blender's
Make Group does nothing in a Mixed Media tree. The add-on's own Ctrl G says so and what to do instead.
"""

from __future__ import annotations

import bpy

from .names import TREE_ID

#: The menu's operators, in the order a user meets them, with their icons.
MENU_OPERATORS = (("mixmedia.evaluate_tree", "PLAY"), ("mixmedia.build", "NODETREE"), ("mixmedia.design_gallery", "RENDER_STILL"),
                  ("mixmedia.use_look", "CHECKMARK"), ("mixmedia.bake_levels", "BRUSH_DATA"), (None, None),
                  ("mixmedia.import_preset", "IMPORT"), ("mixmedia.export_preset", "EXPORT"), ("mixmedia.render", "FILE_IMAGE"),
                  (None, None), ("mixmedia.make_group", "NODETREE"))
GROUP_REFUSED = ("Mixed Media trees have no node groups (Blender makes groups of its own tree types only): gather nodes in "
                 "a frame (Ctrl J), or export the tree as a preset to reuse it")


def in_mixmedia_tree(context) -> bool:
    return getattr(context.space_data, "tree_type", "") == TREE_ID and context.space_data.edit_tree is not None


class MIXMEDIA_MT_editor(bpy.types.Menu):
    """Every Mixed Media operator"""

    bl_idname = "MIXMEDIA_MT_editor"
    bl_label = "Mixed Media"

    def draw(self, context):
        layout = self.layout
        for idname, icon in MENU_OPERATORS:
            if idname is None:
                layout.separator()
            else:
                layout.operator(idname, icon=icon)


def draw_header_menu(self, context):
    if in_mixmedia_tree(context):
        self.layout.menu(MIXMEDIA_MT_editor.bl_idname)


class MIXMEDIA_OT_make_group(bpy.types.Operator):
    """Node groups are not available in Mixed Media trees: gather nodes in a frame (Ctrl J), or export a preset"""

    bl_idname = "mixmedia.make_group"
    bl_label = "Make Group"

    @classmethod
    def poll(cls, context):
        return in_mixmedia_tree(context)

    def execute(self, context):
        self.report({"ERROR"}, GROUP_REFUSED)
        return {"CANCELLED"}


_keymap_items: list = []


def register() -> None:
    bpy.utils.register_class(MIXMEDIA_MT_editor)
    bpy.utils.register_class(MIXMEDIA_OT_make_group)
    bpy.types.NODE_MT_editor_menus.append(draw_header_menu)
    keyconfig = bpy.context.window_manager.keyconfigs.addon
    if keyconfig is not None:  # None in a Blender without a window manager's key configurations (blender -b)
        keymap = keyconfig.keymaps.new(name="Node Editor", space_type="NODE_EDITOR")
        _keymap_items.append((keymap, keymap.keymap_items.new(MIXMEDIA_OT_make_group.bl_idname, "G", "PRESS", ctrl=True)))


def unregister() -> None:
    while _keymap_items:
        keymap, item = _keymap_items.pop()
        keymap.keymap_items.remove(item)
    bpy.types.NODE_MT_editor_menus.remove(draw_header_menu)
    bpy.utils.unregister_class(MIXMEDIA_OT_make_group)
    bpy.utils.unregister_class(MIXMEDIA_MT_editor)
