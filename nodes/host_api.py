"""What a host of the node layer (the Blender add-on) uses of the engine, so that it imports the node layer only.

The add-on reads and writes Blender images (colour conversion, the engine's image check), reads a photo from
a file, lists the filters for its menus, writes presets atomically and reports the engine's one error type.
"""

from __future__ import annotations

from types import SimpleNamespace

from ..engine import color as _color
from ..engine.color import linear_to_srgb, srgb_to_linear
from ..engine.errors import MixmediaError
from ..engine.filters import FILTERS
from ..engine.imageio import check_image, read, write_bytes_atomically
from ..engine.params import Param

#: The engine's lαβ colour mix step by step (:mod:`mixmedia.engine.color`), its float32 constants, for a host that builds
#: the same mix of its own nodes (the add-on's compositor group): linear RGB → LMS, the floor before the logarithm,
#: natural-log LMS → lαβ and back, LMS → linear RGB.
LAB_MIX = SimpleNamespace(rgb_to_lms=_color._RGB_TO_LMS32, floor=float(_color._EPS), ln_lms_to_lab=_color._LN_LMS_TO_LAB,
                          lab_to_ln_lms=_color._LAB_TO_LN_LMS, lms_to_rgb=_color._LMS_TO_RGB)

__all__ = ["LAB_MIX", "FILTERS", "MixmediaError", "Param", "check_image", "linear_to_srgb", "read", "srgb_to_linear", "write_bytes_atomically"]
