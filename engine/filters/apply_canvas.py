"""Apply canvas (after GEGL ``texturize-canvas``: light from the top right, depth 4).

A plain-weave canvas is synthesised, not tiled from a table: warp threads (vertical) and weft
threads (horizontal), each a rounded ridge ``thread`` px wide, cross over and under in a
checkerboard; each thread gets a slightly different thickness, and its fibres thicken and thin
along it (smooth noise a few threads long), so the weave is not a machine-made grid. The height
field is embossed by a light direction and added to the photo; the weave repeats every two
threads. The field costs a few outer products and one gather per thread direction.
"""

from __future__ import annotations

import numpy as np

from ..params import Param, seed_param
from .registry import register

#: Unit light directions (x right, y down) of the four choices.
LIGHTS = {"top-right": (1.0, -1.0), "top-left": (-1.0, -1.0), "bottom-left": (-1.0, 1.0), "bottom-right": (1.0, 1.0)}

#: Relative spread of the thread thicknesses, and of the fibres' thickness along a thread.
THREAD_VARIATION = 0.25
FIBRE_VARIATION = 0.35
#: Length of a fibre irregularity along its thread, in threads.
FIBRE_LENGTH = 3.0


def _threads(n: int, thread: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Along one axis of n px: the thread cross-section profile, its over/under sign, the crossing
    wave and each pixel's thread index."""
    t = np.arange(n, dtype=np.float64) / thread
    index = np.floor(t).astype(np.int64)
    thickness = 1.0 + THREAD_VARIATION * rng.standard_normal(index[-1] + 1)
    profile = np.sin(np.pi * (t - index)) * thickness[index]
    sign = np.where(index % 2 == 0, 1.0, -1.0)
    wave = np.cos(np.pi * (t - 0.5))
    return profile, sign, wave, index


def _fibres(length: int, index: np.ndarray, thread: float, rng: np.random.Generator) -> np.ndarray:
    """length × len(index): each thread's fibre thickness along it, 1 ± FIBRE_VARIATION.

    The noise has a knot every FIBRE_LENGTH threads along each thread, so it is the same weave at
    any image size (lengths scale with the image, the knots with them)."""
    knots = rng.random((int(np.ceil(length / (FIBRE_LENGTH * thread))) + 2, int(index[-1]) + 1))
    position = np.arange(length, dtype=np.float64) / (FIBRE_LENGTH * thread)
    below = position.astype(np.int64)
    ease = (1 - np.cos(np.pi * (position - below))) / 2  # a smooth step from one knot to the next
    along = knots[below] * (1 - ease)[:, None] + knots[below + 1] * ease[:, None]
    return (1.0 + FIBRE_VARIATION * (2 * along - 1))[:, index]


def canvas_height(shape: tuple[int, int], thread: float, seed: int) -> np.ndarray:
    """Height field of a plain weave, in [0, 2] (mostly below 1): warp over weft where column + row is even."""
    h, w = shape
    rng = np.random.default_rng(seed)
    warp_profile, warp_sign, weft_wave, warp_index = _threads(w, thread, rng)
    weft_profile, weft_sign, warp_wave, weft_index = _threads(h, thread, rng)
    # A warp thread rises where it crosses over (its sign times the wave along y is +1) and dips under.
    warp = warp_profile[None, :] * (0.5 + 0.5 * warp_sign[None, :] * warp_wave[:, None]) * _fibres(h, warp_index, thread, rng)
    weft = weft_profile[:, None] * (0.5 - 0.5 * weft_sign[:, None] * weft_wave[None, :]) * _fibres(w, weft_index, thread, rng).T
    return np.maximum(warp, weft).astype(np.float32)


@register(
    "apply_canvas",
    label="Apply canvas",
    help="The photo printed on woven canvas: an embossed thread texture over the whole image.",
    params=[
        Param("thread", "float", 7.0, "width of one canvas thread", min=1.0, max=100.0, length=True, mark=True),
        Param("depth", "float", 4.0, "strength of the relief", min=0.0, max=50.0),
        Param("light", "choice", "top-right", "where the light comes from", choices=tuple(LIGHTS)),
        seed_param("random seed for the thread thicknesses"),
    ],
)
def apply_canvas(rgb: np.ndarray, *, thread: float, depth: float, light: str, seed: int) -> np.ndarray:
    """The photo with the embossed relief of a woven canvas added: lit thread ridges, the colours otherwise kept."""
    height = canvas_height(rgb.shape[:2], thread, seed)
    gy, gx = np.gradient(height)
    lx, ly = LIGHTS[light]
    # Lambert term of the normal (-gx, -gy, 1); slopes scale with 1/thread, so multiplying by the
    # thread width keeps the relief the same at every image size.
    shade = -(gx * lx + gy * ly) * np.float32(thread / (np.pi * np.sqrt(2.0)))
    relief = np.float32(depth * 0.03) * (shade + 0.5 * (height - 0.5))
    return rgb + relief[..., None]
