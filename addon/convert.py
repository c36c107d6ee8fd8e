"""The one converter between a Blender "Mixed Media" tree and a mixmedia :class:`~mixmedia.nodes.Graph`.

A node's graph id is its Blender name (made a valid id: other characters become ``_``); a
parameter goes into the graph only if it was set on the node (``is_property_set``), so a preset
read into a tree and written back is the same document. Frames are ignored and reroutes followed;
a muted node stays in the graph, muted (the graph passes its inputs on as Blender draws it).
"""

from __future__ import annotations

import re

import bpy
import numpy as np

from mixmedia.nodes import NODE_TYPES, Graph
from mixmedia.nodes.host_api import MixmediaError

from . import layout, thumbnails
from .names import PARAM_PREFIX, TREE_ID, node_idname
from .state import building

_NOT_ID = re.compile(r"[^A-Za-z0-9_\-]")
_LAYOUT_NODES = {"NodeFrame", "NodeReroute"}


def graph_ids(tree) -> dict[str, str]:
    """Blender node name → graph id, for every mixmedia node of ``tree``."""
    ids: dict[str, str] = {}
    for node in tree.nodes:
        if node.bl_idname in _LAYOUT_NODES:
            continue
        base = _NOT_ID.sub("_", node.name)
        base = base if re.match(r"[A-Za-z_]", base) else "n" + base
        candidate, k = base, 1
        while candidate in ids.values():
            candidate, k = f"{base}_{k}", k + 1
        ids[node.name] = candidate
    return ids


def tree_to_graph(tree) -> tuple[Graph, dict[str, str]]:
    """The graph of ``tree`` and its Blender node name → graph id map; the graph is not validated here."""
    ids = graph_ids(tree)
    graph = Graph(name=tree.name, description=tree.mm_description)
    for node in tree.nodes:
        if node.name not in ids:
            continue
        node_type = getattr(node, "mm_type", "")
        if node_type not in NODE_TYPES:
            raise MixmediaError(f"node {node.name!r}: not a Mixed Media node ({node.bl_idname}); is its add-on or node type missing?")
        entry = graph.add(ids[node.name], node_type, node_params(node), location=(float(node.location.x), float(node.location.y)))
        entry.muted = bool(node.mute)
        for socket in node.inputs:
            source = upstream(socket)
            if source is not None:
                entry.inputs[socket.identifier] = (ids[source.node.name], source.identifier)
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
