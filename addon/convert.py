"""The one converter between a Blender "Mixed Media" tree and a mixmedia :class:`~mixmedia.nodes.Graph`.

A node's graph id is its Blender name (made a valid id: other characters become ``_``); a
parameter goes into the graph only if it was set on the node (``is_property_set``), so a preset
read into a tree and written back is the same document. Frames are ignored and reroutes followed;
a muted node stays in the graph, muted (the graph passes its inputs on as Blender draws it). Node groups are
flattened: the graph holds the nodes inside them, linked through the group's sockets, so the node layer and the
engine see an ordinary graph.
"""

from __future__ import annotations

import re

import bpy
import numpy as np

from mixmedia.nodes import NODE_TYPES, Graph
from mixmedia.nodes.host_api import MixmediaError

from . import layout, thumbnails
from .groups import GROUP_INPUT, GROUP_OUTPUT, absolute_location, by_identifier, group_output, is_group_node
from .names import PARAM_PREFIX, TREE_ID, node_idname
from .state import building

_NOT_ID = re.compile(r"[^A-Za-z0-9_\-]")
_LAYOUT_NODES = {"NodeFrame", "NodeReroute"}


def graph_ids(tree) -> dict[str, str]:
    """Blender node name → graph id, for every mixmedia node of ``tree`` and of its groups (a node inside a group is
    named by the group nodes leading to it: ``group/node``)."""
    ids: dict[str, str] = {}
    for path, node in flat_nodes(tree):
        name = path_name(path, node)
        base = _NOT_ID.sub("_", name.replace("/", "__"))
        base = base if re.match(r"[A-Za-z_]", base) else "n" + base
        candidate, k = base, 1
        while candidate in ids.values():
            candidate, k = f"{base}_{k}", k + 1
        ids[name] = candidate
    return ids


def path_name(path: tuple, node) -> str:
    return "/".join([group.name for group in path] + [node.name])


def flat_nodes(tree, path: tuple = (), trees: tuple = ()):
    """(path, node) for every node of ``tree`` that computes, with those inside its groups in their place: an evaluation
    sees no groups. ``path`` is the group nodes leading to the node."""
    trees = trees + (tree,)
    for node in tree.nodes:
        if node.bl_idname in _LAYOUT_NODES or node.bl_idname in (GROUP_INPUT, GROUP_OUTPUT):
            continue
        if not is_group_node(node):
            yield path, node
        elif node.node_tree is not None:
            if node.node_tree in trees:
                raise MixmediaError(f"node {node.name!r}: node group {node.node_tree.name!r} contains itself")
            yield from flat_nodes(node.node_tree, path + (node,), trees)


def tree_to_graph(tree) -> tuple[Graph, dict[str, str]]:
    """The graph of ``tree``, its groups flattened, and its Blender node name → graph id map; not validated here."""
    ids = graph_ids(tree)
    graph = Graph(name=tree.name, description=tree.mm_description)
    for path, node in flat_nodes(tree):
        node_type = getattr(node, "mm_type", "")
        name = path_name(path, node)
        if node_type not in NODE_TYPES:
            raise MixmediaError(f"node {name!r}: not a Mixed Media node ({node.bl_idname}); is its add-on or node type missing?")
        where = absolute_location(path[0]) + node.location if path else node.location
        entry = graph.add(ids[name], node_type, node_params(node), location=(float(where.x), float(where.y)))
        entry.muted = bool(node.mute)
        for socket in node.inputs:
            source, source_path = flat_upstream(socket, path)
            if source is not None:
                entry.inputs[socket.identifier] = (ids[path_name(source_path, source.node)], source.identifier)
    return graph, ids


def upstream(socket):
    """The output socket feeding ``socket`` through any reroutes, or None (muted links feed nothing)."""
    while socket.is_linked:
        link = socket.links[0]
        if link.is_muted:
            return None
        if link.from_node.bl_idname != "NodeReroute":
            return link.from_socket
        socket = link.from_node.inputs[0]
    return None


def flat_upstream(socket, path: tuple):
    """The mixmedia output feeding ``socket`` (of a node reached through the group nodes ``path``) and that output's
    path, through reroutes, group nodes and Group Input nodes; (None, path) if nothing feeds it. A muted group node
    passes on its first input of the output's type, as Blender draws it."""
    while (source := upstream(socket)) is not None:
        node = source.node
        if node.bl_idname == GROUP_INPUT:
            if not path:
                return None, path
            socket, path = by_identifier(path[-1].inputs, source.identifier), path[:-1]
        elif is_group_node(node) and node.mute:
            socket = next((s for s in node.inputs if s.bl_idname == source.bl_idname), None)
        elif is_group_node(node):
            output = group_output(node.node_tree) if node.node_tree is not None else None
            socket = by_identifier(output.inputs, source.identifier) if output is not None else None
            path = path + (node,)
        else:
            return source, path
        if socket is None:
            return None, path
    return None, path


def node_params(node) -> dict:
    values = {}
    for param in NODE_TYPES[node.mm_type].params:
        prop = PARAM_PREFIX + param.name
        if node.is_property_set(prop):
            value = getattr(node, prop)
            # Blender keeps floats in 32 bits: write the shortest decimal that is that float, so 0.3 stays 0.3.
            values[param.name] = float(str(np.float32(value))) if param.kind == "float" else value
    return values


def graph_to_tree(graph: Graph, tree) -> None:
    """Replace the nodes of ``tree`` by those of ``graph`` (node names = graph ids), laid out without overlaps, none selected.

    Linear in the graph's size as far as Python goes: the tree's own update runs once, at the end (not
    after every node and link), and locations, mute and selection are set in one ``foreach_set`` each
    (setting one node's location makes Blender update the whole tree).
    """
    for node in tree.nodes:  # removing a node does not drop the users its image pointers hold
        if getattr(node, "blender_image", None) is not None:
            node.blender_image = None
    thumbnails.forget(tree)
    with building(tree):
        tree.nodes.clear()
        tree.mm_description = graph.description
        created = {}
        for node in graph.nodes.values():
            if node.type not in NODE_TYPES:
                raise MixmediaError(f"node {node.id!r}: unknown node type {node.type!r}")
            bnode = tree.nodes.new(node_idname(node.type))
            bnode.name = node.id
            for name, value in node.params.items():
                setattr(bnode, PARAM_PREFIX + name, value)
            created[node.id] = bnode
        for node in graph.nodes.values():
            for name, (source, output) in node.inputs.items():
                tree.links.new(socket(created[source].outputs, output, source), socket(created[node.id].inputs, name, node.id))
        places = node_places(graph, [float(bnode.width) for bnode in created.values()])
        tree.nodes.foreach_set("location", [v for node_id in graph.nodes for v in places[node_id]])
        tree.nodes.foreach_set("mute", [node.muted for node in graph.nodes.values()])
        tree.nodes.foreach_set("select", [False] * len(created))
        if created:  # one update by Blender of the whole batch (muted nodes' pass-through): set one location the usual way
            first = tree.nodes[0]
            first.location = tuple(first.location)


def node_places(graph: Graph, widths: list[float]) -> dict[str, tuple[float, float]]:
    """Where the graph's nodes go: their own locations (a node without one goes right of the one before),
    moved apart where nodes of their drawn sizes would overlap."""
    boxes, x = {}, 0.0
    for node, width in zip(graph.nodes.values(), widths):
        w, h = layout.node_size(NODE_TYPES[node.type], width)
        left, top = node.location if node.location is not None else (x, 0.0)
        boxes[node.id] = (left, top, w, h)
        x = left + w + layout.GAP_X
    return layout.arrange(boxes)


def drawn_box(bnode) -> tuple[str, float, float, float, float]:
    """(name, x, y, width, height) of a Mixed Media node as Blender draws it (estimated: headless nothing is drawn)."""
    width, height = layout.node_size(NODE_TYPES[bnode.mm_type], bnode.width)
    return bnode.name, bnode.location.x, bnode.location.y, width, height


def place_below(tree, anchor, bnode) -> None:
    """Put ``bnode`` under ``anchor``, further down past any node it would overlap."""
    others = [drawn_box(n) for n in tree.nodes if n != bnode and getattr(n, "mm_type", "") in NODE_TYPES]
    _, x, y, _, height = drawn_box(anchor)
    bnode.location = (x, y - height - layout.GAP_Y)
    while hits := [box for box in others if layout.overlapping([drawn_box(bnode), box])]:
        bnode.location.y = min(box[2] - box[4] for box in hits) - layout.GAP_Y


def socket(sockets, identifier: str, node_id: str):
    """A socket by its identifier (the node type's socket name; the displayed name is capitalised)."""
    for candidate in sockets:
        if candidate.identifier == identifier:
            return candidate
    raise MixmediaError(f"node {node_id!r}: no socket named {identifier!r}")


def new_tree(graph: Graph, name: str = ""):
    tree = bpy.data.node_groups.new(name or graph.name or "Mixed Media", TREE_ID)
    graph_to_tree(graph, tree)
    return tree
