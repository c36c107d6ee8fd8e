"""Temporal coherence for sequences: optical flow, the warping error, and carrying a render forward in time.

Flow is OpenCV's DIS optical flow on the grey input frames. ``flow[y, x]`` moves pixel (x, y) of the
first frame to where it is in the second, so :func:`warp` of the *second* frame by that flow lines
it up with the first. A pixel's flow is trusted when the forward and backward flows cancel (Ruder,
Dosovitskiy and Brox, "Artistic style transfer for videos", 2016); the rest is occluded or
disoccluded. The measure is Lai et al.'s warping error ("Learning blind video temporal
consistency", ECCV 2018), on values in [0, 1].
"""

from .crops import painted_around, repaint_boxes
from .layers import AnchoredLayers, add_base
from .levels import assign_levels, carry_forward, level_breaks, smoothed_breaks
from .motion import camera_matrix, camera_move, flow_copy, motion, optical_flow, pixel_grid, trusted, warp, warping_error

__all__ = ["AnchoredLayers", "add_base", "assign_levels", "camera_matrix", "camera_move", "carry_forward", "flow_copy",
           "level_breaks", "motion", "optical_flow", "painted_around", "pixel_grid", "repaint_boxes", "smoothed_breaks",
           "trusted", "warp", "warping_error"]
