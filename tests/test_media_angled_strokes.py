"""Angled strokes that follow the form: along the edge direction where the photo has one, the diagonals elsewhere."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.filters import apply
from mixmedia.engine.marks.common import gaussian, luma


def orientation(grey: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Tangent angle (radians, y down, modulo π) and coherence of ``grey``'s structure tensor smoothed by ``sigma``."""
    gx, gy = cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1)
    jxx, jyy, jxy = (gaussian(v, sigma) for v in (gx * gx, gy * gy, gx * gy))
    normal = 0.5 * np.arctan2(2 * jxy, jxx - jyy)
    coherence = np.hypot(jxx - jyy, 2 * jxy) / (jxx + jyy + 1e-12)
    return (normal + np.pi / 2) % np.pi, coherence


def angle_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unsigned difference of two axial angles, in degrees in [0, 90]."""
    d = np.abs(a - b) % np.pi
    return np.degrees(np.minimum(d, np.pi - d))


def stroke_directions(out: np.ndarray) -> np.ndarray:
    """The direction of the strokes' own texture: the structure tensor of the fine detail only."""
    grey = luma(out)
    return orientation(grey - gaussian(grey, 2.0), 4.0)[0]


def rings(size: int, level: float) -> np.ndarray:
    """Soft concentric rings of tone around the centre (no detail finer than a few px), about ``level`` bright."""
    yy, xx = np.mgrid[0:size, 0:size] - size / 2
    grey = level + 0.12 * np.sin(np.hypot(yy, xx) / 6.0)
    return np.repeat(grey[..., None], 3, axis=2).astype(np.float32)


@pytest.mark.parametrize("level", [0.75, 0.3])
def test_strokes_run_around_rings_not_along_the_diagonals(level):
    image = rings(256, level)
    out = apply("angled_strokes", image, {"length": 15.0}, pixel_lengths=True)
    tangent, _ = orientation(luma(image), 4.0)
    yy, xx = np.mgrid[0:256, 0:256] - 128
    inside = (np.hypot(yy, xx) > 30) & (np.hypot(yy, xx) < 110)
    gap = angle_gap(stroke_directions(out), tangent)[inside]
    assert np.median(gap) < 20.0, f"strokes {np.median(gap):.0f}° off the rings"


@pytest.mark.parametrize("name", ["coffee", "chelsea", "rocket", "immunohistochemistry"])
def test_strokes_follow_the_photo_s_edges(name):
    photo = cv2.resize((getattr(data, name)() / 255.0).astype(np.float32), (400, 300), interpolation=cv2.INTER_AREA)
    smooth = gaussian(photo, 2.5)  # the photo's own fine detail gone: what fine detail the output has are the strokes
    out = apply("angled_strokes", smooth, {"length": 15.0}, pixel_lengths=True)
    tangent, coherence = orientation(luma(photo), 4.0)
    grey = gaussian(luma(photo), 2.0)
    strength = np.hypot(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))
    form = (coherence > 0.5) & (strength > np.percentile(strength, 80))
    gap = angle_gap(stroke_directions(out), tangent)[form]
    diagonal = np.minimum(angle_gap(np.full_like(tangent, np.pi / 4), tangent), angle_gap(np.full_like(tangent, 3 * np.pi / 4), tangent))[form]
    assert np.median(gap) < 20.0 and np.median(gap) < 0.7 * np.median(diagonal), (
        f"strokes {np.median(gap):.0f}° off the edges (the nearer diagonal: {np.median(diagonal):.0f}°)")


@pytest.mark.parametrize("level, rising", [(0.8, True), (0.2, False)])
def test_where_there_is_no_form_light_strokes_rise_and_dark_ones_fall(level, rising):
    rng = np.random.default_rng(1)
    plain = (level + 0.02 * rng.standard_normal((200, 200, 1))).repeat(3, axis=2).astype(np.float32)
    out = apply("angled_strokes", plain, {"length": 16.0}, pixel_lengths=True)
    direction = np.degrees(np.median(stroke_directions(out)))  # y down: a stroke rising to the right is at 135°
    assert abs(direction - (135.0 if rising else 45.0)) < 15.0, f"strokes at {direction:.0f}° (y down)"
