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
from .fuse import fuse
from .imageio import Picture, read, write
from .morphology import close_levels


def face_mask(rgb, **params):
    """The facial-area mask (bool H×W), or None when no face is found; see :mod:`mixmedia.engine.face`."""
    from .face import face_mask as compute

    return compute(rgb, **params)


__all__ = ["MixmediaError", "Picture", "close_levels", "cluster", "color_mix", "detail_map", "face_mask", "filters", "fuse", "read", "write"]
