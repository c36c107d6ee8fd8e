"""Newsprint halftone (after GEGL ``newsprint``: black on white, line pattern, period 12).

A screen is laid over the image at ``angle``: in ``line`` mode ink fills the middle of each
period with a line as wide as the ink fraction, in ``dot`` mode each cell holds a round dot
(white dots on ink past half coverage). The ink fraction is one minus the sRGB value, so the
print averages back to the photo's values (and blends with other media in the same space). Edges are antialiased from the exact distance to the ink
boundary, in pixels. ``cmyk`` prints four screens at the classic 30° separations.
"""

from __future__ import annotations

import numpy as np

from ..params import Param
from ..marks.common import luma
from .registry import register

#: Screen angle of each CMYK ink relative to the black screen, in degrees.
CMYK_ANGLES = {"c": 30.0, "m": -30.0, "y": 15.0, "k": 0.0}


def _screen_phase(shape: tuple[int, int], period: float, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed offsets from the nearest screen-cell centre, in pixels, across and along the screen.

    The screen lines run at ``angle`` degrees counter-clockwise from the horizontal (y points up).
    """
    h, w = shape
    cos, sin = np.float32(np.cos(np.deg2rad(angle)) / period), np.float32(np.sin(np.deg2rad(angle)) / period)
    y_up, x = -np.arange(h, dtype=np.float32)[:, None], np.arange(w, dtype=np.float32)[None, :]
    across = y_up * cos - x * sin
    along = x * cos + y_up * sin
    period = np.float32(period)
    return (across - np.floor(across) - 0.5) * period, (along - np.floor(along) - 0.5) * period


def _coverage(ink: np.ndarray, period: float, angle: float, pattern: str) -> np.ndarray:
    """Antialiased ink coverage in [0, 1] whose average over a cell is ``ink``."""
    across, along = _screen_phase(ink.shape, period, angle)
    if pattern == "line":
        return np.clip(ink * np.float32(period / 2) - np.abs(across) + 0.5, 0.0, 1.0)
    dot_area = np.minimum(ink, 1.0 - ink) * np.float32(period**2 / np.pi)
    dark = ink > 0.5
    # Past half coverage the white dots sit at the cell corners: shift both phases by half a period.
    half = np.float32(period / 2)
    across = np.where(dark, half - np.abs(across), across)
    along = np.where(dark, half - np.abs(along), along)
    inside = np.clip(np.sqrt(dot_area) - np.hypot(across, along) + 0.5, 0.0, 1.0)
    return np.where(dark, 1.0 - inside, inside)


@register(
    "newsprint",
    label="Newsprint",
    help="Halftone print: the photo's tones as ink lines or dots of varying width on paper.",
    params=[
        Param("period", "float", 12.0, "spacing of the halftone screen", min=1.0, max=200.0, length=True, mark=True),
        Param("angle", "float", 75.0, "screen angle in degrees (black ink)", min=-180.0, max=180.0),
        Param("pattern", "choice", "line", "halftone shape", choices=("line", "dot")),
        Param("color_model", "choice", "black", "black ink on white, or four CMYK inks", choices=("black", "cmyk")),
    ],
)
def newsprint(rgb: np.ndarray, *, period: float, angle: float, pattern: str, color_model: str) -> np.ndarray:
    """The photo as a printed halftone screen, black or CMYK, whose ink coverage averages back to the photo's values."""
    if color_model == "black":
        ink = 1.0 - luma(rgb)
        paper = 1.0 - _coverage(ink, period, angle, pattern)
        return np.repeat(paper[..., None], 3, axis=2)
    absorbed = [1.0 - np.ascontiguousarray(rgb[..., c]) for c in range(3)]
    black = np.minimum(np.minimum(absorbed[0], absorbed[1]), absorbed[2])
    keep = np.maximum(1.0 - black, 1e-6)
    planes = []
    for ink_name, cmy in zip("cmy", absorbed):
        colour_ink = np.clip((cmy - black) / keep, 0.0, 1.0)
        planes.append(1.0 - _coverage(colour_ink, period, angle + CMYK_ANGLES[ink_name], pattern))
    black_paper = 1.0 - _coverage(black, period, angle + CMYK_ANGLES["k"], pattern)
    return np.dstack([p * black_paper for p in planes])
