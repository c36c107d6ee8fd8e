"""mixmedia in Blender: a "Mixed Media" node editor whose nodes are generated from the node layer.

This package is both ``mixmedia.addon`` and the root of the Blender extension (see
blender_manifest.toml beside it). Its modules import bpy, so they are imported by
:func:`register` only: ``python -m mixmedia.addon.build`` needs no Blender.
"""

_PARTS = ("thumbnails", "auto_update", "compositor", "tree", "animation", "operators", "panels")


def _modules():
    import importlib

    return [importlib.import_module(f".{name}", __name__) for name in _PARTS]


def register() -> None:
    for module in _modules():
        module.register()


def unregister() -> None:
    for module in reversed(_modules()):
        module.unregister()
