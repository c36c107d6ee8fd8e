"""mixmedia's engine: the image algorithms, numpy arrays in and out, no graph and no Blender.

The stages, in the order of Brooks' method:
:func:`detail_map` → :func:`cluster` → :func:`close_levels` → :mod:`filters` → :func:`fuse`
→ :func:`color_mix`; portraits add :func:`face_mask`.
"""

from . import filters
from .cluster import cluster
from .color import color_mix
from .detail import detail_map
from .errors import MixmediaError
from .face import face_mask
from .blend import blend
from .fuse import fuse, fuse_all
from .imageio import Picture, read, write
from .morphology import close_levels


__all__ = ["MixmediaError", "Picture", "blend", "close_levels", "cluster", "color_mix", "detail_map", "face_mask", "filters", "fuse", "fuse_all", "read", "write"]
