"""A compositor node group as a level's medium: the groups a node may name, and the group's interface read as the
node's own parameters (:func:`group_params`), its settings text and its fingerprint."""

from __future__ import annotations

import hashlib

import bpy
import numpy as np

from mixmedia.nodes.host_api import MixmediaError, Param


COMPOSITOR_TREE = "CompositorNodeTree"


#: The first Blender whose compositor is a node group of the scene (``scene.compositing_node_group``).
FIRST_BLENDER = (5, 0, 0)
_WORK = "MM Compositor"  # prefix of the scene, tree and image a render makes and removes


def check_blender() -> None:
    if bpy.app.version < FIRST_BLENDER:
        raise MixmediaError(f"a compositor group as a filter needs Blender {'.'.join(map(str, FIRST_BLENDER[:2]))} or later; "
                            f"this is Blender {bpy.app.version_string}")


def compositor_groups() -> list[str]:
    return sorted(g.name for g in bpy.data.node_groups if g.bl_idname == COMPOSITOR_TREE and not g.name.startswith(_WORK))


def find_group(name: str):
    """The compositor node group ``name`` of the file; a MixmediaError naming it (and the groups there are) if there is none."""
    group = bpy.data.node_groups.get(name) if name else None
    if group is None or group.bl_idname != COMPOSITOR_TREE:
        there = ", ".join(repr(n) for n in compositor_groups()) or "none"
        what = f"no compositor node group named {name!r} in this file" if name else "no compositor node group chosen"
        raise MixmediaError(f"{what} (its compositor groups: {there})")
    return group


def group_sockets(group, in_out: str) -> list:
    return [item for item in group.interface.items_tree if item.item_type == "SOCKET" and item.in_out == in_out]


def image_sockets(group) -> tuple[str, str]:
    """The identifiers of the group's first colour input (takes the level's image) and first colour output (the painting)."""
    inputs = [s for s in group_sockets(group, "INPUT") if s.socket_type == "NodeSocketColor"]
    outputs = [s for s in group_sockets(group, "OUTPUT") if s.socket_type == "NodeSocketColor"]
    if not inputs or not outputs:
        raise MixmediaError(f"compositor group {group.name!r} needs a colour input and a colour output (its image in and out)")
    return inputs[0].identifier, outputs[0].identifier


#: The group input types a node sets for itself, as the kind of parameter each is. Colour, vector and menu inputs have no
#: parameter kind: they keep the group's own value.
PARAM_KINDS = {"NodeSocketFloat": "float", "NodeSocketInt": "int", "NodeSocketBool": "bool"}


#: Blender's "no limit" of a float or int input (±FLT_MAX, ±(2³¹ − 1) and beyond): no range.
_NO_LIMIT = 2**31 - 1


def group_params(group) -> tuple[Param, ...]:
    """The inputs of ``group`` a Compositor Filter node sets for itself, as parameters declared by the group's own
    interface: name, type, default, range and help (its description). The one declaration of them: the node's sockets,
    the check of a preset's settings and the values a render sets all follow from it. The image input is not among
    them, nor an input whose name a ``Name=value, …`` text cannot hold (a comma or an equals sign)."""
    return tuple(param for _, param in group_inputs(group))


def group_inputs(group) -> list[tuple[object, Param]]:
    """(interface socket, parameter) of each input of :func:`group_params`, in the group's order."""
    image_in, _ = image_sockets(group)
    inputs, names = [], set()
    for item in group_sockets(group, "INPUT"):
        kind = PARAM_KINDS.get(item.socket_type)
        if kind is None or item.identifier == image_in or set(item.name) & set(",="):
            continue
        if item.name in names:
            raise MixmediaError(f"compositor group {group.name!r} has two inputs named {item.name!r}: rename one")
        names.add(item.name)
        number = {"float": _decimal, "int": int, "bool": bool}[kind]
        limits = {key: number(getattr(item, f"{key}_value")) for key in ("min", "max")
                  if kind != "bool" and abs(getattr(item, f"{key}_value")) < _NO_LIMIT}
        default = number(item.default_value)
        help = item.description or f"the group's input {item.name!r}"
        inputs.append((item, Param(item.name, kind, default, help, label=item.name, **limits)))
    return inputs


def _decimal(value: float) -> float:
    """The shortest decimal that is Blender's 32-bit ``value`` (0.3, not 0.30000001192092896)."""
    return float(str(np.float32(value)))


def group_settings(group, text: str) -> dict[str, object]:
    """``Name=value, …`` as values for the group's inputs by name, each checked against its parameter (type, range)."""
    known = {param.name: param for param in group_params(group)}
    values = {}
    for entry in filter(None, (part.strip() for part in text.split(","))):
        name, sep, value = (part.strip() for part in entry.partition("="))
        if not sep:
            raise MixmediaError(f"settings {text!r}: expected Name=value, got {entry!r}")
        if name not in known:
            raise MixmediaError(f"compositor group {group.name!r} has no input {name!r} (its inputs: {', '.join(known) or 'none'})")
        values[name] = known[name].parse(value, f"compositor group {group.name!r}")
    return values


def settings_text(values: dict[str, object]) -> str:
    """The ``Name=value, …`` text of ``values`` (what a preset stores): floats as their shortest 32-bit decimal."""
    def text(value):
        if isinstance(value, bool):
            return str(value).lower()
        return np.format_float_positional(np.float32(value), trim="-") if isinstance(value, float) else str(value)

    return ", ".join(f"{name}={text(value)}" for name, value in values.items())


def group_fingerprint(name: str) -> str:
    """A hash of what the group computes (its nodes, their settings and links, nested groups), so an edit re-renders."""
    group = bpy.data.node_groups.get(name)
    if group is None:
        return f"{name}:missing"
    digest = hashlib.sha1()
    _hash_tree(group, digest, set())
    return digest.hexdigest()


def _hash_tree(tree, digest, seen: set) -> None:
    if tree.name in seen:
        return
    seen.add(tree.name)
    for item in tree.interface.items_tree:
        digest.update(repr((item.item_type, item.name, getattr(item, "default_value", None))).encode())
    for node in tree.nodes:
        digest.update(repr((node.bl_idname, node.name, node.mute)).encode())
        for prop in node.bl_rna.properties:
            if not prop.is_readonly and prop.identifier not in ("location", "location_absolute", "width", "height", "select", "name"):
                digest.update(repr((prop.identifier, _plain(getattr(node, prop.identifier, None)))).encode())
        for socket in node.inputs:
            digest.update(repr((socket.identifier, _plain(getattr(socket, "default_value", None)))).encode())
        sub = getattr(node, "node_tree", None)
        if sub is not None:
            _hash_tree(sub, digest, seen)
    for link in tree.links:
        digest.update(repr((link.from_node.name, link.from_socket.identifier, link.to_node.name, link.to_socket.identifier, link.is_muted)).encode())


def _plain(value):
    if hasattr(value, "__len__") and not isinstance(value, str):
        try:
            return tuple(value)
        except TypeError:
            return None
    return value if isinstance(value, (int, float, str, bool, type(None))) else getattr(value, "name", None)




def socket_by_identifier(sockets, identifier: str):
    """The socket of ``sockets`` whose identifier is ``identifier``."""
    return next(s for s in sockets if s.identifier == identifier)
