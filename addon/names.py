"""The Blender ids and property names of mixmedia's tree, nodes and sockets, and the node types the add-on treats apart
(the photo's node shows a Blender image; a Painted Levels node reads one)."""

from __future__ import annotations

import re

from mixmedia.nodes.declaration import IMAGE_INPUT, PAINTED_LEVELS

TREE_ID = "MixmediaNodeTree"
#: A parameter ``p`` is the node property ``mm_p`` (Node has attributes called name, location, …).
PARAM_PREFIX = "mm_"


def socket_idname(socket_type) -> str:
    """The Blender socket class of a :class:`~mixmedia.nodes.sockets.SocketType`."""
    return f"MixmediaSocket_{socket_type.name}"


def node_idname(node_type_id: str) -> str:
    return "MixmediaNode_" + re.sub(r"\W", "_", node_type_id)


__all__ = ["IMAGE_INPUT", "PAINTED_LEVELS", "PARAM_PREFIX", "TREE_ID", "node_idname", "socket_idname"]
