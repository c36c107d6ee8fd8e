"""Coloured round dots laid one over another in a given order, anti-aliased at the rim (a pointillist's marks).

Each dot is composited over what is already there with its coverage (1 inside, falling to 0 over one pixel at the
rim), so later dots hide earlier ones and the canvas shows only where no dot reaches. The image is drawn in two row
bands at once; each band draws, in order, the part of every dot that falls in it, so the result does not depend on
the split.
"""

from __future__ import annotations

import numpy as np

from ..runtime.compiled import compiled, in_bands


def lay_dots(canvas: list[np.ndarray], ys: np.ndarray, xs: np.ndarray, radii: np.ndarray, colours: np.ndarray) -> None:
    """Draw dot k (centre ``ys[k]``, ``xs[k]`` in px, radius ``radii[k]``, colour ``colours[k]``) in index order onto the
    three H×W float32 planes ``canvas``, in place."""
    args = [np.ascontiguousarray(a, dtype=np.float32) for a in (ys, xs, radii, colours)]
    in_bands(_dot_rows, 0, canvas[0].shape[0], *args, canvas[0], canvas[1], canvas[2])


@compiled
def _dot_rows(ys, xs, radii, colours, red, green, blue, first, last):
    h, w = red.shape
    for k in range(ys.shape[0]):
        reach = radii[k] + 0.5
        top, bottom = max(first, int(np.ceil(ys[k] - reach))), min(last - 1, int(ys[k] + reach))
        if top > bottom:
            continue
        left, right = max(0, int(np.ceil(xs[k] - reach))), min(w - 1, int(xs[k] + reach))
        r, g, b = colours[k, 0], colours[k, 1], colours[k, 2]
        for y in range(top, bottom + 1):
            dy2 = (y - ys[k]) ** 2
            for x in range(left, right + 1):
                cover = reach - np.sqrt(dy2 + (x - xs[k]) ** 2)
                if cover <= 0.0:
                    continue
                if cover > 1.0:
                    cover = 1.0
                red[y, x] += cover * (r - red[y, x])
                green[y, x] += cover * (g - green[y, x])
                blue[y, x] += cover * (b - blue[y, x])
