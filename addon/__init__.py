"""mixmedia in Blender: a "Mixed Media" node editor whose nodes are generated from the node layer.

This package is both ``mixmedia.addon`` and the root of the Blender extension (see
blender_manifest.toml beside it). Its modules import bpy, so they are imported by
:func:`register` only: ``python -m mixmedia.addon.build`` needs no Blender.

Every Blender from blender.org ships numpy; a distribution's Blender may not (Debian's ``blender``
does not depend on ``python3-numpy``). Without it, :func:`register` prints one message naming what
to install, and the add-on's preferences show it, instead of a traceback.
"""

_PARTS = ("preferences", "thumbnails", "auto_update", "compositor", "tree", "animation", "operators", "menus", "panels")
#: What register() registered: the parts, or the preferences that say what is missing.
_registered: list = []


def _modules():
    import importlib

    return [importlib.import_module(f".{name}", __name__) for name in _PARTS]


def missing_numpy_lines() -> list[str]:
    """What to install when this Python cannot import numpy (a few short lines), else nothing."""
    import sys

    try:
        import numpy
    except ImportError:
        pass
    else:
        if hasattr(numpy, "ndarray"):
            return []
        del sys.modules["numpy"]  # a folder named numpy with no numpy in it (a namespace package): not numpy
    distribution = " (Debian, Ubuntu: sudo apt install python3-numpy)" if sys.platform.startswith("linux") else ""
    return [f"Mixed Media needs numpy, which this Blender's Python {sys.version_info.major}.{sys.version_info.minor} lacks:",
            f"install your distribution's python3-numpy package{distribution},",
            f'or run "{sys.executable}" -m pip install numpy; then restart Blender.']


def _missing_numpy_preferences(lines: list[str]):
    """Add-on preferences whose panel shows ``lines`` (where a user looks when an add-on does nothing)."""
    import bpy

    class MissingNumpyPreferences(bpy.types.AddonPreferences):
        bl_idname = __package__

        def draw(self, context):
            column = self.layout.column(align=True)
            for index, line in enumerate(lines):
                column.label(text=line, icon="ERROR" if index == 0 else "BLANK1")

    return MissingNumpyPreferences


def register() -> None:
    lines = missing_numpy_lines()
    if lines:
        import bpy

        print(" ".join(lines))
        preferences = _missing_numpy_preferences(lines)
        bpy.utils.register_class(preferences)
        _registered.append(preferences)
        return
    for module in _modules():
        module.register()
        _registered.append(module)
    start_kernel_library()


def start_kernel_library() -> bool:
    """Where the zip carries no library of kernels compiled ahead of time that this Blender can load (the Windows and
    macOS zips, which cannot be compiled where the zips are built), start building one in a low-priority background
    process, once per install, where this machine has a C compiler: the Evaluates after it import no numba. Whether
    one was started."""
    import os
    import sys

    from mixmedia.nodes.apps.precompile import start_background_build

    if "python" not in os.path.basename(sys.executable).lower():
        return False  # a Blender whose sys.executable is Blender itself: no Python to run the build with
    return start_background_build(sys.executable, [entry for entry in sys.path if entry])


def unregister() -> None:
    import bpy

    for part in reversed(_registered):
        if isinstance(part, type):
            bpy.utils.unregister_class(part)
        else:
            part.unregister()
    _registered.clear()
