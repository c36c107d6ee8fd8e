"""One property per filter of the second half of the library that its medium must have.

The generic contract (shape, determinism, input untouched, ...) is in test_filters.py; these tests
check that each filter does what its medium does, on real photos.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage import data
from sklearn.datasets import load_sample_image

from mixmedia.engine.filters import apply
from mixmedia.engine.marks.common import gaussian, luma


def as_float(image: np.ndarray, size: tuple[int, int] | None = None) -> np.ndarray:
    rgb = (image / 255.0).astype(np.float32)
    return cv2.resize(rgb, size, interpolation=cv2.INTER_AREA) if size else rgb


@pytest.fixture(scope="module")
def astronaut():
    return as_float(data.astronaut(), (256, 256))


@pytest.fixture(scope="module")
def coffee():
    return as_float(data.coffee(), (300, 200))


@pytest.fixture(scope="module")
def china():
    return as_float(load_sample_image("china.jpg"), (320, 214))


def gradient_magnitude(grey: np.ndarray) -> np.ndarray:
    return cv2.magnitude(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))


def lag_correlation(plane: np.ndarray, dy: int, dx: int) -> float:
    """Correlation of ``plane`` with itself shifted by (dy, dx), dx ≥ 0."""
    h, w = plane.shape
    top, bottom = max(0, -dy), h - max(0, dy)
    a = plane[top:bottom, : w - dx]
    b = plane[top + dy : bottom + dy, dx:]
    return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])


# Tie order of value_propagate at radius 1: own row, row above, row below; within a row own
# column, left, right (the pixel itself first of all).
PREFERENCE = [(dy, dx) for dy in (0, -1, 1) for dx in (0, -1, 1)]


def literal_value_propagate(rgb: np.ndarray, brighter: bool) -> np.ndarray:
    """GEGL's 3×3 value propagation written out pixel by pixel."""
    h, w, _ = rgb.shape
    out = np.empty_like(rgb)
    for y in range(h):
        for x in range(w):
            best, best_key = None, None
            for dy, dx in PREFERENCE:
                p = rgb[min(max(y + dy, 0), h - 1), min(max(x + dx, 0), w - 1)]
                key = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
                key = key if brighter else -key
                if best is None or key > best_key:
                    best, best_key = p, key
            out[y, x] = best
    return out


@pytest.mark.parametrize("mode", ["white", "black"])
def test_value_propagate_equals_literal_3x3(astronaut, mode):
    patch = np.ascontiguousarray(astronaut[60:100, 90:140])
    out = apply("value_propagate", patch, {"mode": mode, "radius": 1}, pixel_lengths=True)
    np.testing.assert_array_equal(out, literal_value_propagate(patch, mode == "white"))


def test_soft_glow_never_darker_and_glows(coffee):
    out = apply("soft_glow", coffee)
    assert (out >= coffee - 1e-6).all()
    assert out.mean() > coffee.mean() + 0.03


def test_apply_canvas_adds_a_weave_periodic_in_two_threads(coffee):
    mid = 0.25 + 0.5 * coffee  # keep away from clipping so out − in is the texture itself
    relief = (apply("apply_canvas", mid, {"thread": 4.0}, pixel_lengths=True) - mid)[..., 1]
    assert relief.std() > 0.01
    for dy, dx in ((0, 8), (8, 0)):
        assert lag_correlation(relief, dy, dx) > 0.5, "the texture repeats every two threads"
    assert lag_correlation(relief, 0, 2) < 0.3, "half a thread away it does not"


def test_canvas_threads_thicken_and_thin_along_their_length():
    from mixmedia.engine.filters.apply_canvas import canvas_height

    height = canvas_height((400, 40), 8.0, seed=3)
    warp_centre = height[:, 4]  # the middle of the first warp thread
    peaks = [warp_centre[y:y + 16].max() for y in range(0, 400, 16)]  # where it crosses over, every two threads
    assert np.std(peaks) > 0.03 * np.mean(peaks), "a machine-perfect thread"
    bigger = canvas_height((1600, 160), 32.0, seed=3)  # the same canvas at 4× the size
    assert np.corrcoef(cv2.resize(bigger, (40, 400), interpolation=cv2.INTER_AREA).ravel(), height.ravel())[0, 1] > 0.9


@pytest.mark.parametrize("model", ["black", "cmyk"])
def test_newsprint_is_binary_ink_that_keeps_the_tones(china, model):
    out = apply("newsprint", china, {"period": 8.0, "color_model": model}, pixel_lengths=True)
    solid = ((out < 0.1) | (out > 0.9)).mean()
    assert solid > 0.75, f"only {solid:.0%} of the values are paper or full ink"
    tone = lambda im: gaussian(luma(im), 8.0)  # noqa: E731  (a screen period averaged away)
    assert np.corrcoef(tone(out).ravel(), tone(china).ravel())[0, 1] > 0.9


def test_accented_edges_changes_the_photo_along_its_edges(china):
    out = apply("accented_edges", china)
    change = np.abs(out - china).sum(axis=2)
    edges = gradient_magnitude(gaussian(luma(china), 1.0))
    assert np.corrcoef(change.ravel(), edges.ravel())[0, 1] > 0.5
    flat = edges < np.percentile(edges, 50)
    assert change[flat].mean() < 0.1 * change[~flat].mean()


def test_stylization_is_opencvs(astronaut):
    bgr = cv2.cvtColor(np.round(astronaut * 255).astype(np.uint8), cv2.COLOR_RGB2BGR)
    reference = cv2.cvtColor(cv2.stylization(bgr, sigma_s=30.0, sigma_r=0.45), cv2.COLOR_BGR2RGB) / 255.0
    out = apply("stylization", astronaut, {"sigma_s": 30.0}, pixel_lengths=True)
    assert np.abs(reference - astronaut).mean() > 0.05
    assert np.abs(out - reference).mean() < 0.01


def test_pencil_sketch_draws_dark_lines_on_edges_over_light_paper(coffee):
    out = luma(apply("pencil_sketch", coffee))
    edges = gradient_magnitude(gaussian(luma(coffee), 1.0))
    strong, flat = edges > np.percentile(edges, 95), edges < np.percentile(edges, 50)
    light = gaussian(luma(coffee), 2.0) > 0.6  # the tone follows the photo's value: compare with light paper
    assert out[strong].mean() < out[flat & light].mean() - 0.1
