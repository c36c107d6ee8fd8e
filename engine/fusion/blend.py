"""Blend control (Brooks, Fig. 10–11): from a hard-edged composite to the full gradient blend, no re-solve.

The fused stage differs from the hard composite (``src`` inside Ω, ``base`` outside) only by the
membrane correction d = fused − src inside Ω, which is largest at the seam and fades into Ω.
:func:`blend` keeps d at the seam and ramps it down linearly with the distance from the seam:

    weight(p) = clip(1 − dist(p) / width, 0, 1)    for p in Ω, dist = Euclidean px to the nearest pixel outside Ω
    result    = src + weight · (fused − src)        inside Ω;   base outside Ω

* width = 0: the hard composite, seams and all;
* width ≥ the deepest point of Ω (or ``math.inf``): exactly the fused stage;
* in between: the seam is still hidden (weight 1 there) but ``src`` keeps its own colours beyond
  ``width`` px from it — the gradient blend confined to a band, a soft edge of adjustable width.

That weight is the second mask of the paper: Ω's complement with a linear outer gradient of width
``width`` reaching into Ω. One width for the whole seam, or a per-pixel width map (for one width
per boundary / level: ``np.asarray(widths, np.float32)[levels]``). It costs one distance transform
(which a slider moving over one mask computes once) and one compiled pass over the image.
"""

from __future__ import annotations

import cv2
import numpy as np

from . import pixel_kernels as kernels
from ..runtime.compiled import in_bands
from ..errors import MixmediaError
from ..params import Param

#: The slider: declared in px of a 1-MP image (``params.scale_lengths`` converts it).
BLEND_WIDTH = Param(
    "blend_width",
    "float",
    1000.0,
    "Width of the band along each seam where the gradient blend acts; 0 is a hard-edged composite, "
    "the maximum (or more than the regions' depth) is the full gradient blend",
    min=0.0,
    max=1000.0,
    length=True,
    unlimited_at_max=True,
)


def seam_distance(mask: np.ndarray) -> np.ndarray:
    """Euclidean distance (px, float32) from each pixel of ``mask`` to the nearest pixel outside it; 0 outside.

    A mask with no pixel outside it has no seam: its distance is infinite.
    """
    if mask.all():
        return np.full(mask.shape, np.inf, np.float32)
    # The 5×5 chamfer metric is within 2 % of Euclidean and 4× faster than the exact transform.
    return cv2.distanceTransform(mask.view(np.uint8), cv2.DIST_L2, 5)


def blend(
    base: np.ndarray, src: np.ndarray, fused: np.ndarray, mask: np.ndarray, width: float | np.ndarray,
    distance: np.ndarray | None = None,
) -> np.ndarray:
    """Mix the hard composite and the fused stage with a ramp of ``width`` px from the seam (see module doc).

    Parameters
    ----------
    base, src, fused : float32 H×W×3 — the stage's inputs and :func:`fuse`'s output for them
    mask : bool H×W, the stage's Ω
    width : px of this image (scalar ≥ 0, ``math.inf``, or an H×W map of them)
    distance : ``seam_distance(mask)``, if already at hand (a slider moving over one mask)

    Returns
    -------
    float32 H×W×3: ``base`` outside ``mask``; ``src`` at weight 0, ``fused`` at weight 1.
    """
    if not (base.shape == src.shape == fused.shape) or mask.shape != base.shape[:2] or mask.dtype != bool or base.shape[2:] != (3,):
        raise MixmediaError(f"blend: base, source and fused must be H×W×3 and the mask bool H×W: {base.shape}, {src.shape}, "
                            f"{fused.shape}, {mask.shape}")
    width = np.asarray(width, np.float32)
    if width.shape not in ((), mask.shape) or not (width >= 0).all():
        raise MixmediaError(f"blend: width must be ≥ 0, one number or one per pixel {mask.shape}")
    distance = seam_distance(mask) if distance is None else np.asarray(distance, np.float32)
    if distance.shape != mask.shape:
        raise MixmediaError(f"blend: the seam distances {distance.shape} are not those of the mask {mask.shape}")
    images = (np.asarray(image, np.float32) for image in (base, src, fused))
    out = np.empty(base.shape, np.float32)
    in_bands(kernels.ramp_blend, 0, mask.shape[0], *images, distance, np.broadcast_to(width, mask.shape), out)
    return out
