"""The "Mixed Media" node tree, its typed sockets and one node class per mixmedia node type.

Everything here is generated at register time from :data:`mixmedia.nodes.NODE_TYPES` and
:data:`mixmedia.nodes.SOCKET_TYPES`: a node type registered in the node layer becomes a Blender
node, with its sockets, parameters (as ``bpy.props``, described by their help line) and a place in
the Add menu, without add-on code.
"""

from __future__ import annotations

import textwrap
import zlib

import bpy
import nodeitems_utils

from mixmedia.nodes import CATEGORIES, NODE_TYPES, SOCKET_TYPES, NodeType
from mixmedia.nodes.apps.gallery import COMBOS
from mixmedia.nodes.host_api import FILTERS, Param
from mixmedia.nodes.sockets import SocketType

from . import layout as node_layout
from . import compositor, convert, groups, levels, state, thumbnails
from .auto_update import request_update
from .binding import MOVING_SOURCES, moving_picture_frames
from .groups_operators import group_items
from .names import IMAGE_INPUT, PARAM_PREFIX, TREE_ID, node_idname, socket_idname

_INT_LIMIT = 2**31 - 1
#: Blender's highest frame number (MAXFRAME).
MAX_FRAME = 1048574
#: How the Image node picks the frame of a sequence or movie for the scene's frame, as Blender's image user does (the
#: Image Texture and compositor Image nodes' Frames, Start Frame, Offset, Cyclic and Auto Refresh): the one declaration
#: its properties and fields follow. They are Blender's, not the graph's: a preset holds no frame.
IMAGE_USER_PARAMS = (
    Param("frame_duration", "int", 1, "Number of images of the movie or sequence to use", min=0, max=MAX_FRAME, label="Frames"),
    Param("frame_start", "int", 1, "Global starting frame of the movie or sequence, assuming the first picture has a #1",
          min=-MAX_FRAME, max=MAX_FRAME, label="Start Frame"),
    Param("frame_offset", "int", 0, "Offset the number of the frame to use in the animation", min=-MAX_FRAME, max=MAX_FRAME,
          label="Offset"),
    Param("use_cyclic", "bool", False, "Cycle the images in the movie", label="Cyclic"),
    Param("use_auto_refresh", "bool", True, "Always refresh the image on frame changes (evaluates again with Auto Update)",
          label="Auto Refresh"),
)


def enum_items(names, descriptions=None):
    """Enum items numbered by a hash of their name: stored values survive added or reordered choices."""
    descriptions = descriptions or {}
    return [(n, n.replace("_", " ").capitalize(), descriptions.get(n, ""), zlib.crc32(n.encode()) & 0x7FFFFFFF) for n in names]


class MixmediaTree(bpy.types.NodeTree):
    """Mixed-media painting: detail levels, one artistic filter each, fused in the gradient domain"""

    bl_idname = TREE_ID
    bl_label = "Mixed Media"
    bl_icon = "BRUSHES_ALL"
    #: No group-interface settings (sockets, colour tag, node width) in the sidebar's Group tab: Blender 4.5 and 5.x read
    #: this; 4.2 and 4.3 show their Group tab for every node tree (measured in 4.3.2), with nothing to turn it off.
    bl_use_group_interface = False

    def update(self):
        """Blender calls this many times per edit: only mark links and ask for a (coalesced) re-run."""
        if not _ready or state.is_building(self):  # registering the tree class updates the file's trees before
            return  # their sockets are defined; a tree being built is updated once, when it is complete
        for user in groups.sync_users(self):  # a group's sockets changed: so may the results of the trees using it
            tree_changed(user)
        tree_changed(self)


def tree_changed(tree) -> None:
    """What an edit of ``tree`` calls for: a fake user (else the tree is not saved), links of wrong types marked red,
    and a (coalesced) automatic evaluation."""
    if not tree.use_fake_user:  # nothing else uses a Mixed Media tree
        tree.use_fake_user = True
    for link in tree.links:
        link.is_valid = link_joins_one_type(link)
    if tree.auto_update:
        request_update(tree)


def link_joins_one_type(link) -> bool:
    """Whether a link joins sockets of one type; a reroute carries the type of the socket that feeds it."""
    if link.to_node.bl_idname == "NodeReroute":
        return True
    source = convert.upstream(link.to_socket) if link.from_node.bl_idname == "NodeReroute" else link.from_socket
    return source is None or source.bl_idname == link.to_socket.bl_idname


def _tree_changed(self, context):
    request_update(self.id_data)


def _previews_toggled(self, context):
    """Previews off: forget them; on: the next evaluation makes them."""
    if not self.show_previews:
        thumbnails.forget(self)


def tree_properties() -> dict:
    """The tree's own settings: auto update, the preset's description and the paper's simple interface."""
    names = ["none"] + sorted(FILTERS)
    props = {
        "auto_update": bpy.props.BoolProperty(name="Auto Update", default=False, update=_tree_changed,
                                               description="Evaluate the tree again after every change"),
        "mm_description": bpy.props.StringProperty(name="Description", description="The preset's description"),
        "show_previews": bpy.props.BoolProperty(name="Previews", default=True, update=_previews_toggled,
                                                 description="Show a picture of each node's result in the node (after an evaluation)"),
        state.IDENTIFIER: bpy.props.StringProperty(name="Identifier", options={"HIDDEN"},
                                                   description="The tree's key to its volatile state (kept across renames)"),
    }
    descriptions = {spec.name: spec.help for spec in FILTERS.values()}
    looks = [",".join(combo) for combo in COMBOS]
    props["look"] = bpy.props.EnumProperty(
        name="Look", description="A look of the design gallery, numbered as its cells read (left to right, top to bottom)",
        items=[(look, f"{k + 1}: {look.replace(',', ' / ')}", "", number) for k, (look, _, _, number) in enumerate(enum_items(looks))])
    props.update(levels.interface_properties(enum_items(names, descriptions)))
    return props


def make_socket_class(socket_type: SocketType) -> type:
    def draw(self, context, layout, node, text):
        layout.label(text=text)

    def draw_color(self, context, node):
        return socket_type.color

    return type(f"MIXMEDIA_SOCKET_{socket_type.name}", (bpy.types.NodeSocket,), {
        "bl_idname": socket_idname(socket_type), "bl_label": socket_type.name.capitalize(), "__doc__": socket_type.help,
        "draw": draw, "draw_color": draw_color})


def param_property(param: Param):
    """The bpy property of one parameter: its kind, default, range and help."""
    common = {"name": param.title, "description": param.help, "update": _tree_changed}
    if param.kind == "float":
        limits = {k: v for k, v in (("min", param.min), ("max", param.max)) if v is not None}
        return bpy.props.FloatProperty(default=param.default, **limits, **common)
    if param.kind == "int":
        limits = {k: max(-_INT_LIMIT, min(_INT_LIMIT, int(v))) for k, v in (("min", param.min), ("max", param.max)) if v is not None}
        return bpy.props.IntProperty(default=param.default, **limits, **common)
    if param.kind == "bool":
        return bpy.props.BoolProperty(default=param.default, **common)
    if param.kind == "choice":
        return bpy.props.EnumProperty(items=enum_items(param.choices), default=param.default, **common)
    subtype = "FILE_PATH" if param.name.endswith("path") else "NONE"
    return bpy.props.StringProperty(default=param.default, subtype=subtype, **common)


def _image_chosen(self, context):
    """A sequence or movie chosen: its frames counted and numbered as Blender's Open Image sets an image user's."""
    frames = moving_picture_frames(self.blender_image)
    if frames is not None:
        self.frame_duration, self.frame_offset = frames
        self.frame_start = 1
    _tree_changed(self, context)


def _view_changed(self, context):
    """One node is viewed at a time."""
    if self.mm_view:
        for node in self.id_data.nodes:
            if node != self and getattr(node, "mm_view", False):
                node.mm_view = False
    _tree_changed(self, context)


class MixmediaNode:
    """Behaviour shared by every generated node class; ``mm_type`` is the node type id."""

    mm_type = ""

    @classmethod
    def poll(cls, tree):
        return tree.bl_idname == TREE_ID

    @property
    def node_type(self) -> NodeType:
        return NODE_TYPES[self.mm_type]

    def init(self, context):
        self.use_custom_color = True
        self.color = category_color(self.node_type.category)
        for socket in self.node_type.inputs:
            made = self.inputs.new(socket_idname(socket.type), socket.name.capitalize() + ("" if socket.required else " (optional)"),
                                   identifier=socket.name)
            made.description = socket.help or socket.type.help  # the socket's tooltip
        for socket in self.node_type.outputs:
            made = self.outputs.new(socket_idname(socket.type), socket.name.capitalize(), identifier=socket.name)
            made.description = socket.help or socket.type.help

    def draw_buttons(self, context, layout):
        row = layout.row(align=True)
        row.prop(self, "mm_view", text="View", icon="HIDE_OFF" if self.mm_view else "HIDE_ON", toggle=True)
        seconds = state.node_seconds(self)
        if seconds is not None:
            row.label(text=f"{seconds:.2f} s")
        self.draw_image(layout)
        self.draw_params(layout)
        if self.id_data.show_previews:
            icon = thumbnails.icon_id(self)
            if icon:
                layout.template_icon(icon_value=icon, scale=node_layout.PREVIEW_SCALE)

    def draw_image(self, layout):
        """The Image node's chooser and, for a sequence or movie, which of its frames the scene's frame shows."""
        if self.mm_type != IMAGE_INPUT:
            return
        layout.template_ID(self, "blender_image", open="image.open")
        if getattr(self.blender_image, "source", "") in MOVING_SOURCES:
            column = layout.column(align=True)
            for param in IMAGE_USER_PARAMS:
                column.prop(self, param.name)

    def draw_params(self, layout):
        if self.mm_type == compositor.FILTER_NODE:  # its group's inputs are its sockets
            compositor.draw_filter_params(self, layout)
            return
        for param in self.node_type.params:
            if param.kind == "string" and param.name == "image":
                layout.prop_search(self, PARAM_PREFIX + param.name, bpy.data, "images", text=param.title)
            elif param.kind == "choice":  # half for the title, half for the menu: a row shrinks both and cuts the title
                split = layout.split(factor=0.5)
                split.label(text=param.title)
                split.prop(self, PARAM_PREFIX + param.name, text="")
            else:
                layout.prop(self, PARAM_PREFIX + param.name, text=param.title)

    def draw_buttons_ext(self, context, layout):
        """The sidebar's Node panel: the node's help, its parameters and, bigger, its preview."""
        for line in textwrap.wrap(self.node_type.help, max(20, int(context.region.width / HELP_CHAR_WIDTH))):
            layout.label(text=line)
        layout.prop(self, "mm_view", text="View in \"MM Preview\"", icon="HIDE_OFF" if self.mm_view else "HIDE_ON", toggle=True)
        self.draw_image(layout)
        self.draw_params(layout)
        icon = thumbnails.icon_id(self) if self.id_data.show_previews else 0
        if icon:
            layout.template_icon(icon_value=icon, scale=SIDEBAR_PREVIEW_SCALE)


def make_node_class(node_type: NodeType) -> type:
    annotations = {PARAM_PREFIX + p.name: param_property(p) for p in node_type.params}
    if node_type.id == compositor.FILTER_NODE:
        annotations.update(compositor.filter_properties(node_type, _tree_changed))
    annotations["mm_view"] = bpy.props.BoolProperty(name="View", update=_view_changed,
                                                    description="Show this node's result in the image \"MM Preview\"")
    annotations[state.IDENTIFIER] = bpy.props.StringProperty(name="Identifier", options={"HIDDEN"},
                                                             description="The node's key to its preview and timing (kept across renames)")
    if node_type.id == IMAGE_INPUT:
        annotations["blender_image"] = bpy.props.PointerProperty(type=bpy.types.Image, name="Image", update=_image_chosen,
                                                                 description="The photo, or a sequence or movie (the frame the "
                                                                             "scene's frame shows); leave empty to read the path, "
                                                                             "or the image a render is given")
        annotations.update({param.name: param_property(param) for param in IMAGE_USER_PARAMS})
    return type(node_idname(node_type.id), (MixmediaNode, bpy.types.Node), {
        "bl_idname": node_idname(node_type.id), "bl_label": node_type.label, "__doc__": node_type.help,
        "bl_width_default": node_layout.node_width(node_type), "mm_type": node_type.id, "__annotations__": annotations})


#: Each category's colour in the theme's node editor, as Blender's own editors colour their node classes.
CATEGORY_THEME_COLORS = {"Input": "input_node", "Segment": "converter_node", "Portrait": "matte_node", "Filter": "filter_node",
                         "Fuse": "distor_node", "Color": "color_node", "Output": "output_node"}
#: How much of the category's colour tints a node's body (Blender mixes 0.4 of a class colour into a header).
CATEGORY_TINT = 0.3
SIDEBAR_PREVIEW_SCALE = 10.0
#: Pixels per character of the sidebar's text, to wrap a node's help into lines that fit.
HELP_CHAR_WIDTH = 7.5


def category_color(category: str) -> tuple[float, float, float]:
    """A node body colour for ``category``: the theme's node background tinted with the category's theme colour.

    Python nodes cannot choose their header colour in Blender 4.2-5.3 (``Node.color_tag`` is read-only and
    follows the C node class, which a Python node cannot set: every Python node gets the Input class's
    header), so the category shows in the body, through ``use_custom_color``/``color``, which every
    supported Blender has.
    """
    theme = bpy.context.preferences.themes[0].node_editor
    body = theme.node_backdrop[:3]
    tint = getattr(theme, CATEGORY_THEME_COLORS.get(category, "converter_node"))[:3]
    return tuple(b + CATEGORY_TINT * (t - b) for b, t in zip(body, tint))


class MixmediaCategory(nodeitems_utils.NodeCategory):
    @classmethod
    def poll(cls, context):
        return getattr(context.space_data, "tree_type", "") == TREE_ID


def node_categories() -> list[MixmediaCategory]:
    categories = []
    for name in CATEGORIES:
        items = [nodeitems_utils.NodeItem(node_idname(t.id)) for t in NODE_TYPES.values() if t.category == name]
        if items:
            categories.append(MixmediaCategory("MIXMEDIA_" + name.upper(), name, items=items))
    categories.append(MixmediaCategory("MIXMEDIA_GROUP", "Group", items=group_items))
    return categories


_registered: list[type] = []
_ready = False
CATEGORY_KEY = "MIXMEDIA_NODES"


def register() -> None:
    global _ready
    MixmediaTree.__annotations__ = tree_properties()
    classes = [make_socket_class(t) for t in SOCKET_TYPES.values()] + [make_node_class(t) for t in NODE_TYPES.values()] + [
        groups.MixmediaGroupNode, MixmediaTree]
    for cls in classes:
        bpy.utils.register_class(cls)
        _registered.append(cls)
    nodeitems_utils.register_node_categories(CATEGORY_KEY, node_categories())
    _ready = True


def unregister() -> None:
    global _ready
    _ready = False
    try:
        nodeitems_utils.unregister_node_categories(CATEGORY_KEY)
    except KeyError:  # register failed half-way
        pass
    while _registered:
        bpy.utils.unregister_class(_registered.pop())


def node_class(node_type_id: str):
    """The registered Blender class of a node type (registered classes are not in ``bpy.types``)."""
    return bpy.types.Node.bl_rna_get_subclass_py(node_idname(node_type_id))
