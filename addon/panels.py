"""The node editor's sidebar ("Mixed Media" tab): evaluate, the paper's simple interface, the active node."""

from __future__ import annotations

import bpy

from mixmedia.nodes import NODE_TYPES
from mixmedia.nodes.sockets import LEVELS

from . import levels, state
from .animation import SETTINGS, MixmediaRenderSettings
from .names import TREE_ID


class MixmediaPanel:
    bl_space_type = "NODE_EDITOR"
    bl_region_type = "UI"
    bl_category = "Mixed Media"

    @classmethod
    def poll(cls, context):
        return getattr(context.space_data, "tree_type", "") == TREE_ID and context.space_data.edit_tree is not None


class MIXMEDIA_PT_tree(MixmediaPanel, bpy.types.Panel):
    bl_label = "Mixed Media"

    def draw(self, context):
        tree = context.space_data.edit_tree
        layout = self.layout
        row = layout.row(align=True)
        row.operator("mixmedia.evaluate_tree", icon="PLAY")
        row.prop(tree, "auto_update", text="", icon="FILE_REFRESH")
        row.prop(tree, "show_previews", text="", icon="IMAGE_DATA")
        fraction = state.progress(tree)
        if fraction is not None:
            layout.label(text=f"Updating… {fraction:.0%}", icon="TIME")
        tree_state = state.lookup(tree)
        if tree_state is not None and tree_state.error:
            layout.label(text=tree_state.error, icon="ERROR")
        row = layout.row(align=True)
        row.operator("mixmedia.import_preset", icon="IMPORT")
        row.operator("mixmedia.export_preset", icon="EXPORT")


class MIXMEDIA_PT_simple(MixmediaPanel, bpy.types.Panel):
    """Brooks' simple interface: the number of levels, then one filter per level"""

    bl_label = "Levels and Filters"

    def draw(self, context):
        tree = context.space_data.edit_tree
        layout = self.layout
        layout.prop(tree, "levels")
        found = levels.tree_levels(tree)
        if not found:
            layout.label(text="No detail levels fused in this tree", icon="INFO")
        elif len(found) != tree.levels:
            layout.label(text=f"The tree has {len(found)} levels: Build makes {tree.levels}", icon="INFO")
        column = layout.column(align=True)
        for k, title in enumerate(levels.level_titles(tree, tree.levels)):
            if k < len(found) and found[k].medium is None:  # painted by a node that is not one of the filters
                column.label(text=f"{title}: {found[k].node.name}", icon="NODE")
            else:
                column.prop(tree, f"filter_{k}", text=title)
        layout.operator("mixmedia.build", icon="NODETREE")
        box = layout.box()
        box.label(text="Design Gallery", icon="IMAGE_DATA")
        box.operator("mixmedia.design_gallery", icon="RENDER_STILL")
        box.prop(tree, "look", text="")
        box.operator("mixmedia.use_look", text="Use Look", icon="CHECKMARK")


class MIXMEDIA_PT_node(MixmediaPanel, bpy.types.Panel):
    bl_label = "Node"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and hasattr(context.space_data.edit_tree.nodes.active, "mm_type")

    def draw(self, context):
        node = context.space_data.edit_tree.nodes.active
        self.layout.label(text=node.name, icon="NODE")
        node.draw_buttons_ext(context, self.layout)
        if any(s.type == LEVELS for s in NODE_TYPES[node.mm_type].outputs):
            self.layout.operator("mixmedia.bake_levels", icon="BRUSH_DATA").node = node.name


class MIXMEDIA_PT_render_frames(bpy.types.Panel):
    """The scene's painting of its rendered frames by a Mixed Media tree (Output properties)"""

    bl_label = "Mixed Media"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "output"
    bl_options = {"DEFAULT_CLOSED"}

    def draw_header(self, context):
        self.layout.prop(getattr(context.scene, SETTINGS), "use_painting", text="")

    def draw(self, context):
        settings = getattr(context.scene, SETTINGS)
        layout = self.layout
        layout.use_property_split = True
        layout.active = settings.use_painting
        shown = {"suffix": settings.placement == "SUFFIX", "directory": settings.placement == "FOLDER"}
        for name in MixmediaRenderSettings.__annotations__:
            if name != "use_painting" and shown.get(name, True):
                layout.prop(settings, name)


#: The node editor's panels, and the properties editor's.
CLASSES = (MIXMEDIA_PT_tree, MIXMEDIA_PT_simple, MIXMEDIA_PT_node)
SCENE_CLASSES = (MIXMEDIA_PT_render_frames,)

register, unregister = bpy.utils.register_classes_factory(CLASSES + SCENE_CLASSES)
