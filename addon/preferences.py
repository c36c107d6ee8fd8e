"""The add-on's preferences (Preferences > Add-ons, or Get Extensions, > Mixed Media): where the compiled kernels are
kept, and how many threads the kernels run on.

The kernels' cache folder is numba's (``NUMBA_CACHE_DIR``), read when the first kernel loads: set at Blender's start
(this module registers before anything runs), a change takes effect at once if no kernel has loaded yet, else at the
next start, and the panel says which.
"""

from __future__ import annotations

import os
import sys

import bpy

from mixmedia.nodes.host_api import machine, two_threads, use_threads

#: The add-on's package: ``bl_ext.<repository>.mixmedia`` as an extension, ``mixmedia.addon`` registered from source.
PACKAGE = __package__
CACHE_VARIABLE = "NUMBA_CACHE_DIR"


def _applied(self, context):
    apply(self)


class MixmediaPreferences(bpy.types.AddonPreferences):
    bl_idname = PACKAGE

    cache_folder: bpy.props.StringProperty(
        name="Cache Folder", subtype="DIR_PATH", update=_applied,
        description="Folder where the compiled kernels are kept (numba's cache); empty: beside the add-on's modules, "
                    "with the kernels it ships")
    threads: bpy.props.IntProperty(
        name="Threads", default=0, min=0, max=2, update=_applied,
        description="Threads the kernels run on: 0 = as many as the machine's cores allow (two at most), 1 = one, "
                    "leaving the other cores to Blender")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "cache_folder")
        if self.cache_folder and os.environ.get(CACHE_VARIABLE) != bpy.path.abspath(self.cache_folder):
            layout.label(text="The kernels are loaded already: the folder is used from Blender's next start", icon="INFO")
        layout.prop(self, "threads")
        layout.label(text=f"The kernels run on {2 if two_threads() else 1} thread(s) of {machine.usable_cores()} usable core(s)",
                     icon="PREFERENCES")


def apply(preferences) -> None:
    """The preferences into effect: the kernels' threads now, the cache folder if no kernel has loaded yet."""
    use_threads(preferences.threads or machine.usable_cores())
    if preferences.cache_folder and "numba" not in sys.modules:
        os.environ[CACHE_VARIABLE] = bpy.path.abspath(preferences.cache_folder)


def current():
    """The add-on's preferences, or None where it was registered without being enabled (from source, in tests)."""
    addon = bpy.context.preferences.addons.get(PACKAGE)
    return addon.preferences if addon is not None else None


def register() -> None:
    bpy.utils.register_class(MixmediaPreferences)
    preferences = current()
    if preferences is not None:
        apply(preferences)


def unregister() -> None:
    bpy.utils.unregister_class(MixmediaPreferences)
