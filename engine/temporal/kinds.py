"""A sequence's region kinds kept steady: each kind's share of the vote carried along the flow, and a pixel's kind held.

Read on each frame alone, the kinds flicker: a region whose cues hover at a rule's threshold (texture just
rough enough, lines just square enough) flips whole between two kinds from one frame to the next, and the
edges between kinds jitter with the noise. So, where the flow is trusted, the shares of the majority vote
(:func:`..segment.regions.kind_shares`) are the last frame's, followed along the flow, blended with this frame's
(``memory`` of the carried: a flip of one frame is outvoted, a lasting change wins within a few frames), and
a pixel keeps the kind it had unless another kind's share passes it by ``hold``. Where the flow is not
trusted (occluded, new to the frame) both are this frame's own. Both are layers of
:class:`.layers.AnchoredLayers`, so they move with what they describe as the painting does.
"""

from __future__ import annotations

import numpy as np

from ..segment.regions import NOT_CARRIED, kinds_from_shares
from .layers import AnchoredLayers


def carried_kinds(layers: AnchoredLayers, layer: str, shares: np.ndarray, faces: np.ndarray | None, min_area: float,
                  memory: float, hold: float) -> np.ndarray:
    """uint8 H×W kinds of this frame from its ``shares`` (uint8 H×W×kinds) and those ``layers`` carry as ``layer``;
    both are kept in ``layers`` for the next frame (after :meth:`.layers.AnchoredLayers.advance` to this one)."""
    carried = layers.carried(f"{layer}.shares", shares, "linear")
    trusted = ~layers.repainted
    if memory > 0 and trusted.any():
        blended = memory * carried[trusted] + (1 - memory) * shares[trusted].astype(np.float32)
        shares = shares.copy()
        shares[trusted] = blended + 0.5
    layers.paint(f"{layer}.shares", shares)
    previous = layers.carried(layer, np.full(shares.shape[:2], NOT_CARRIED, np.uint8), "nearest")
    kinds = kinds_from_shares(shares, faces, min_area, previous, hold)
    layers.paint(layer, kinds)
    return kinds
