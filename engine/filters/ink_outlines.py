"""Ink outlines: the photo redrawn with dark pen lines over a darkened, smeared, high-contrast copy.

After Photoshop's "Ink Outlines" (stroke length, dark and light intensity), with every mark laid along the form:

* the direction of the marks is the edge tangent flow (the structure tensor's minor eigenvector at the stroke's
  scale, found on a half-size copy), which falls back to the 45° diagonal where the photo has no edge;
* the base is the photo smeared along that flow over ``stroke_length`` and pushed to higher contrast (shadows
  deepened by ``dark``, lights lifted by ``light``);
* the contours are coherent lines: an extended difference of Gaussians averaged along the flow (over the stroke
  length, in the same pass as the colour) before its tanh threshold (Kang, Lee and Chui's flow-based DoG, with
  straight segments for streamlines), so an edge gives one continuous pen line and not a row of specks;
* the shadows carry pen hatching, fine noise smeared along the flow and thresholded by the darkness, so dark
  areas read as inked, not merely dark, with strokes that follow their form, and even parallel lines where there
  is none.
"""

from __future__ import annotations

import numpy as np

from ..params import Param, seed_param
from ..marks.along_flow import form_strength, smear_along
from ..marks.common import enlarge, gaussian, luma, planes, shrink, value_noise
from ..marks.flow import edge_tangent_flow
from .registry import register

#: The colour of the ink.
INK = np.array([0.06, 0.05, 0.08], dtype=np.float32)

#: Samples along the smear of the base; pen strokes as long as this many noise cells (one cell: 1 px at 1 MP).
TAPS = 8.0
PEN_CELLS = 8.0

#: Spacing (in noise cells) of the even hatching laid where the photo has no form.
EVEN_PERIOD = 4.0

#: Below this form strength an area counts as plain (it gets the even hatching, fully at 0).
PLAIN_FORM = 0.3

#: Blur (in noise cells) of the pen hatching's streak field before its threshold.
PEN_BLUR = 0.8

#: Weight of the flow's 45° prior: a plain area's faint noise does not steer the hatching into swirls.
FLOW_PRIOR = 0.2


@register(
    "ink_outlines",
    label="Ink outlines",
    help="Dark pen contours along the edges and pen hatching that follows the forms in the shadows, over a smeared, "
         "high-contrast copy.",
    params=[
        Param("stroke_length", "float", 8.0, "length of the smear and of the pen strokes", min=1.0, max=128.0, length=True, mark=True),
        Param("line_width", "float", 1.2, "scale of the contour lines", min=0.5, max=16.0, length=True, mark=True),
        Param("dark", "float", 0.4, "how much the shadows are deepened", min=0.0, max=1.0),
        Param("light", "float", 0.2, "how much the lights are lifted", min=0.0, max=1.0),
        seed_param("random seed of the pen strokes"),
    ],
)
def ink_outlines(rgb, *, stroke_length, line_width, dark, light, seed):
    """A copy smeared along the edge flow and pushed to higher contrast, under coherent contours and hatching along the flow."""
    h, w = rgb.shape[:2]
    grey = luma(rgb)
    factor = 2.0 if min(h, w) >= 32 else 1.0
    small, sigma = shrink(grey, factor), max(1.0, 0.5 * stroke_length / factor)
    flow = edge_tangent_flow(small, sigma, prior_angle=45.0, prior=FLOW_PRIOR)
    # One pass smears the colour and the contours' band alike (the band: Kang's flow-based DoG).
    band = gaussian(grey, line_width) - gaussian(grey, 1.6 * line_width)
    smeared = smear_along(np.dstack([rgb, band]), flow, (stroke_length - 1) / 2, step=max(1.0, stroke_length / TAPS))
    colour, band = planes(smeared), np.ascontiguousarray(smeared[..., 3])
    shade = luma(smeared[..., :3])
    # The contrast curve: base = c·(1 − dark·(1 − shade)²) + light·shade²·(1 − c), per plane (numpy is fastest on planes).
    lift = np.float32(light) * shade * shade
    keep = 1.0 - np.float32(dark) * (1.0 - shade) ** 2 - lift
    contours = np.clip(np.tanh(80.0 * (-band - 0.01)), 0.0, 1.0)
    form = enlarge(form_strength(small, sigma), grey.shape)
    ink = np.maximum(contours, pen_strokes(shade, form, flow, stroke_length, seed))
    out = []
    for c, plane in enumerate(colour):
        base = plane * keep + lift
        out.append(base + ink * (INK[c] - base))
    return np.dstack(out)


def pen_strokes(grey: np.ndarray, form: np.ndarray, flow, length: float, seed: int) -> np.ndarray:
    """Ink in [0, 1]: pen hatching kept where it is above the local brightness. Where the photo has a form, the
    strokes are fine noise smeared ``length`` px each way along the flow; where it has hardly any (``form`` below
    :data:`PLAIN_FORM`: a plain dark sky), they become even, parallel lines at 45°, as a pen lays a flat tone. The
    pen is a noise cell wide (1 px at 1 MP, wider on large images, as the strokes are longer), so the streaks are
    made on a copy where a cell is a pixel and enlarged back."""
    cell = max(1.0, length / PEN_CELLS)
    h, w = grey.shape
    small = (max(1, round(h / cell)), max(1, round(w / cell)))
    noise = value_noise(small, 1.0, np.random.default_rng(seed))
    # Lightly blurred: neighbouring pixels' segments run in slightly different directions, and their nearest-pixel
    # taps would break a stroke into dashes.
    streaks = enlarge(gaussian(smear_along(noise[..., None], flow, length / cell)[..., 0], PEN_BLUR), grey.shape)
    streaks = (streaks - streaks.mean()) / (streaks.std() + 1e-6)  # unit-variance streak field
    yy, xx = np.ogrid[0:h, 0:w]
    phase = (2.0 * np.pi / (EVEN_PERIOD * cell * np.sqrt(2.0))) * (xx + yy).astype(np.float32)
    even = np.float32(np.sqrt(2.0)) * np.cos(phase)  # unit variance too: lines rising to the right
    plain = np.clip(1.0 - form / PLAIN_FORM, 0.0, 1.0)  # only where there is hardly any form
    field = streaks + plain * (even - streaks)
    tone = gaussian(grey, cell)  # the tone a stroke is laid for, not the grain under it (which would break it)
    return np.clip((0.55 - tone) * 4.0 + field * 0.6 - 0.8, 0.0, 1.0)
