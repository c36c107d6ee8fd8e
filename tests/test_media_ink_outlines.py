"""Ink outlines whose marks follow the form: continuous contour lines, pen hatching along the edge flow."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.filters import apply
from mixmedia.engine.marks.common import gaussian, luma


def tangent_angle(grey: np.ndarray, sigma: float) -> np.ndarray:
    """Tangent angle (radians, y down, modulo π) of ``grey``'s structure tensor smoothed by ``sigma``."""
    gx, gy = cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1)
    jxx, jyy, jxy = (gaussian(v, sigma) for v in (gx * gx, gy * gy, gx * gy))
    return (0.5 * np.arctan2(2 * jxy, jxx - jyy) + np.pi / 2) % np.pi


def test_the_shadows_are_hatched_along_their_form_not_along_a_fixed_diagonal():
    yy, xx = np.mgrid[0:256, 0:256] - 128
    radius = np.hypot(yy, xx)
    rings = (0.3 + 0.1 * np.sin(radius / 6.0)).astype(np.float32)
    image = np.repeat(rings[..., None], 3, axis=2)
    out = luma(apply("ink_outlines", image, {"stroke_length": 8.0, "line_width": 1.2}, pixel_lengths=True))
    hatching = out - gaussian(out, 2.0)
    gap = np.abs(tangent_angle(hatching, 4.0) - tangent_angle(rings, 4.0)) % np.pi
    gap = np.degrees(np.minimum(gap, np.pi - gap))[(radius > 30) & (radius < 110)]
    assert np.median(gap) < 20.0, f"hatching {np.median(gap):.0f}° off the rings"


@pytest.mark.parametrize("name", ["coffee", "chelsea"])
def test_the_ink_lies_in_continuous_lines_not_specks(name):
    photo = cv2.resize((getattr(data, name)() / 255.0).astype(np.float32), (400, 300), interpolation=cv2.INTER_AREA)
    out = apply("ink_outlines", photo, {"stroke_length": 8.0, "line_width": 1.2}, pixel_lengths=True)
    ink = (luma(out) < 0.1) & (luma(photo) > 0.2)  # inked where the photo is not itself that dark
    count, _, stats, _ = cv2.connectedComponentsWithStats(ink.astype(np.uint8), connectivity=8)
    sizes = stats[1:, cv2.CC_STAT_AREA]
    assert count > 100
    specks, lines = sizes[sizes < 8].sum() / sizes.sum(), sizes[sizes >= 30].sum() / sizes.sum()
    assert specks < 0.2 and lines > 0.4, f"{specks:.0%} of the ink in specks under 8 px, {lines:.0%} in marks of 30 px or more"
