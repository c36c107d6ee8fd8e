"""The Blender ids and property names of mixmedia's tree, nodes and sockets, and the node types the add-on treats apart."""

from __future__ import annotations

import re

TREE_ID = "MixmediaNodeTree"
#: The photo's node (it shows a Blender image) and the node that reads a painted level map from one.
IMAGE_INPUT = "image_input"
PAINTED_LEVELS = "painted_levels"
#: A parameter ``p`` is the node property ``mm_p`` (Node has attributes called name, location, …).
PARAM_PREFIX = "mm_"


def socket_idname(socket_type) -> str:
    """The Blender socket class of a :class:`~mixmedia.nodes.sockets.SocketType`."""
    return f"MixmediaSocket_{socket_type.name}"


def node_idname(node_type_id: str) -> str:
    return "MixmediaNode_" + re.sub(r"\W", "_", node_type_id)
