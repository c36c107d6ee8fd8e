"""Blender's compositor, headless: compositor node groups as a level's medium, the stages as a multilayer image.

The compositor renders a plain ``CompositorNodeTree`` of built-in nodes only (a Python-defined
node in a compositor tree that renders crashes Blender): an Image node with the level's image,
the user's group, a Group Output. It renders in a scene of its own (the user's scene is left
alone) to a 32-bit OpenEXR with the Standard view transform, so nothing is tone-mapped, and the
file is read back (a Render Result has no pixels headless). Blender 5.0 gave the compositor its
node-group form (``scene.compositing_node_group``); older Blenders are refused with their version.

The Compositor Filter node is bound here too: its group's interface declares the node's own parameters
(:func:`.groups.group_params`), which the node holds as sockets and a preset as its settings text.
"""

from __future__ import annotations

import bpy

from mixmedia.nodes import catalog

from .assets import (ASSET_FILE, ASSET_LIBRARY, ASSETS_DIR, CATALOG_ID, MIX_GROUP, MIX_NODE_WIDTH, make_mix_group,
                     register_asset_library, unregister_asset_library)
from .filter_node import (FILTER_NODE, UpdateGroupInputs, draw_filter_params, filter_problem, filter_properties,
                          input_sockets)
from .groups import FIRST_BLENDER, group_fingerprint, group_params
from .render import image_size, render_group, render_pass, render_tree, write_stages_image

__all__ = ["ASSETS_DIR", "ASSET_FILE", "ASSET_LIBRARY", "CATALOG_ID", "FILTER_NODE", "FIRST_BLENDER", "MIX_GROUP",
           "MIX_NODE_WIDTH", "draw_filter_params", "filter_problem", "filter_properties", "group_params", "image_size",
           "input_sockets", "make_mix_group", "register", "register_asset_library", "render_group", "render_pass",
           "render_tree", "unregister", "write_stages_image"]


class BlenderCompositor:
    """What the Compositor Filter node asks of its host (:data:`mixmedia.nodes.catalog.COMPOSITOR`)."""

    render = staticmethod(render_group)
    fingerprint = staticmethod(group_fingerprint)


@bpy.app.handlers.persistent
def keep_asset_library(*_args) -> None:
    """After a file (or the factory settings, which reset the preferences) is loaded, the library is there again."""
    register_asset_library()


def register() -> None:
    bpy.utils.register_class(UpdateGroupInputs)
    catalog.COMPOSITOR.host = BlenderCompositor
    register_asset_library()
    if keep_asset_library not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(keep_asset_library)


def unregister() -> None:
    catalog.COMPOSITOR.host = None
    if keep_asset_library in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(keep_asset_library)
    unregister_asset_library()
    bpy.utils.unregister_class(UpdateGroupInputs)
