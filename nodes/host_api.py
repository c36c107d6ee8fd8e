"""What a host of the node layer (the Blender add-on) uses of the engine, so that it imports the node layer only.

The add-on reads and writes Blender images (colour conversion, the engine's image check), reads a photo from
a file, asks the machine (signals, processes), lists the filters for its menus, writes presets atomically, gives the
kernels the threads its preferences allow and reports the engine's one error type.
"""

from __future__ import annotations

from ..engine.color import LAB_MIX, linear_to_srgb, srgb_to_linear
from ..engine.errors import MixmediaError
from ..engine.filters import FILTERS
from ..engine.io.files import write_bytes_atomically
from ..engine.io.images import check_image, read
from ..engine.runtime import machine
from ..engine.runtime.compiled import two_threads, use_threads
from ..engine.params import Param

__all__ = ["LAB_MIX", "FILTERS", "MixmediaError", "Param", "check_image", "linear_to_srgb", "machine", "read", "srgb_to_linear",
           "two_threads", "use_threads", "write_bytes_atomically"]
