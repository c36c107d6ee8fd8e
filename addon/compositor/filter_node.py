"""The Compositor Filter node in Blender: its group's interface declares the node's own parameters, which the node holds
as sockets and a preset as its settings text; settings it cannot apply are kept, and named, not lost."""

from __future__ import annotations

import bpy

from mixmedia.nodes.host_api import MixmediaError

from ..names import PARAM_PREFIX
from .groups import COMPOSITOR_TREE, group_inputs, group_settings, settings_text


#: The Compositor Filter node type (:mod:`mixmedia.nodes.catalog`), whose Blender node is bound here.
FILTER_NODE = "compositor_filter"


#: A Compositor Filter node's ID property for settings it could not apply (its group missing, or the text not fitting
#: the group), kept as given so that nothing is lost and a render names what is wrong.
_PENDING = "mm_settings_pending"


def filter_properties(node_type, changed) -> dict:
    """The node's two parameters as Blender binds them: choosing the group gives the node one socket per group input
    (:func:`sync_inputs`); the settings are the text of those sockets' values (what a preset stores), and setting the text
    sets them. ``changed`` is the tree's update callback."""
    group, settings = (next(p for p in node_type.params if p.name == name) for name in ("group", "settings"))

    def group_chosen(node, context):
        sync_inputs(node)
        changed(node, context)

    return {PARAM_PREFIX + group.name: bpy.props.StringProperty(name=group.title, description=group.help, update=group_chosen),
            PARAM_PREFIX + settings.name: bpy.props.StringProperty(name=settings.title, description=settings.help,
                                                                   get=get_settings, set=set_settings, update=changed)}


def node_group(node):
    """The compositor group the node names, or None."""
    group = bpy.data.node_groups.get(node.mm_group) if node.mm_group else None
    return group if group is not None and group.bl_idname == COMPOSITOR_TREE else None


def input_sockets(node) -> list:
    """The node's sockets of its group's inputs: those after the node type's own (the image)."""
    return list(node.inputs)[len(node.node_type.inputs):]


def socket_idname(item) -> str:
    """The socket type of a group input with its subtype (a factor's slider, an angle in degrees), as a group node shows it."""
    subtyped = item.socket_type + getattr(item, "subtype", "NONE").title().replace("_", "")
    return subtyped if hasattr(bpy.types, subtyped) else item.socket_type


def usable_inputs(node) -> list | None:
    """:func:`group_inputs` of the node's group, or None if it has no usable group."""
    group = node_group(node)
    try:
        return group_inputs(group) if group is not None else None
    except MixmediaError:
        return None


def sync_inputs(node) -> None:
    """One socket per parameter of the node's group, in its order: a socket of the same name and type keeps its value, a
    new one takes the group's default; settings the node kept because they did not fit are applied if they fit now. A
    missing or unusable group leaves the sockets alone (so renaming a group loses no values)."""
    inputs = usable_inputs(node)
    if inputs is None:
        return
    match_sockets(node, inputs)
    if _PENDING in node:
        set_settings(node, node[_PENDING])


def match_sockets(node, inputs) -> None:
    wanted = {param.name: (socket_idname(item), param) for item, param in inputs}
    for socket in input_sockets(node):
        if wanted.get(socket.name, ("",))[0] != socket.bl_idname:
            node.inputs.remove(socket)
    have = {socket.name: socket for socket in input_sockets(node)}
    first = len(node.node_type.inputs)
    for position, (name, (idname, param)) in enumerate(wanted.items(), start=first):
        socket = have.get(name)
        if socket is None:
            socket = node.inputs.new(idname, name, identifier=name)
            socket.default_value = param.default
        described = f"{param.help} ({param.kind}{_range(param)})"
        socket.description = described if len(described.encode()) < _DESCRIPTION_BYTES else param.help
        index = list(node.inputs).index(socket)
        if index != position:
            node.inputs.move(index, position)


#: What a socket's description holds (Blender cuts it there).
_DESCRIPTION_BYTES = 64


def _range(param) -> str:
    return f" in [{param.min:g}, {param.max:g}]" if param.min is not None and param.max is not None else ""


def get_settings(node) -> str:
    """The node's settings: its group sockets' values as ``Name=value, …``, or the text it could not apply."""
    if _PENDING in node:
        return node[_PENDING]
    return settings_text({socket.name: socket.default_value for socket in input_sockets(node)})


def set_settings(node, text: str) -> None:
    """Set the node's group sockets from ``text``, checked against the group; the inputs it leaves out take the group's
    defaults. Text that does not fit (or a missing group) is kept as given, for a render to report (an error raised
    here would only be printed by Blender)."""
    inputs, values = usable_inputs(node), None
    if inputs is not None:
        try:
            values = group_settings(node_group(node), text)
        except MixmediaError:
            pass
    if values is None:
        node[_PENDING] = text
        return
    if _PENDING in node:
        del node[_PENDING]
    match_sockets(node, inputs)
    sockets = {socket.name: socket for socket in input_sockets(node)}
    for _, param in inputs:
        sockets[param.name].default_value = values.get(param.name, param.default)


def filter_problem(node) -> tuple[str, bool]:
    """What is wrong with the node's group or settings, as a line for the node ('' if nothing), and whether choosing the
    group again (:class:`UpdateGroupInputs`) mends it (its group's inputs changed since)."""
    group = node_group(node)
    if group is None:
        return (f"No compositor group {node.mm_group!r}" if node.mm_group else ""), False
    try:
        inputs = group_inputs(group)
        if _PENDING in node:
            group_settings(group, node[_PENDING])
    except MixmediaError as error:
        return str(error), False
    if [(s.name, s.bl_idname) for s in input_sockets(node)] != [(p.name, socket_idname(item)) for item, p in inputs]:
        return "The group's inputs changed", True
    return "", False


def draw_filter_params(node, layout) -> None:
    """The node's group menu and what is wrong with it; the group's inputs are the node's sockets, drawn by Blender."""
    layout.prop_search(node, PARAM_PREFIX + "group", bpy.data, "node_groups", text="Group")
    problem, mendable = filter_problem(node)
    if problem:
        layout.label(text=problem, icon="ERROR")
    if mendable:
        layout.context_pointer_set("node", node)
        layout.operator(UpdateGroupInputs.bl_idname, icon="FILE_REFRESH")


class UpdateGroupInputs(bpy.types.Operator):
    """Give this Compositor Filter node the inputs its group has now (same-named inputs keep their values)"""

    bl_idname = "mixmedia.update_group_inputs"
    bl_label = "Update Inputs"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return getattr(getattr(context, "node", None), "mm_type", "") == FILTER_NODE

    def execute(self, context):
        sync_inputs(context.node)
        return {"FINISHED"}
