"""The node editor's "Mixed Media" menu, which holds every operator of the add-on (so that menu search, F3, finds them:
it searches menus), with the group operators and their keys (:mod:`.groups_operators`)."""

from __future__ import annotations

import bpy

from . import groups_operators
from .groups_operators import in_mixmedia_tree

#: The menu's operators, in the order a user meets them, with their icons.
MENU_OPERATORS = (("mixmedia.evaluate_tree", "PLAY"), ("mixmedia.build", "NODETREE"), ("mixmedia.design_gallery", "RENDER_STILL"),
                  ("mixmedia.use_look", "CHECKMARK"), ("mixmedia.bake_levels", "BRUSH_DATA"), (None, None),
                  ("mixmedia.import_preset", "IMPORT"), ("mixmedia.export_preset", "EXPORT"), ("mixmedia.render", "FILE_IMAGE"),
                  (None, None), ("mixmedia.make_group", "NODETREE"), ("mixmedia.ungroup", "NODETREE"),
                  ("mixmedia.edit_group", "NODETREE"))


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


def register() -> None:
    groups_operators.register()
    bpy.utils.register_class(MIXMEDIA_MT_editor)
    bpy.types.NODE_MT_editor_menus.append(draw_header_menu)


def unregister() -> None:
    bpy.types.NODE_MT_editor_menus.remove(draw_header_menu)
    bpy.utils.unregister_class(MIXMEDIA_MT_editor)
    groups_operators.unregister()
