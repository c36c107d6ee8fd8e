"""The painted media (oil, impressionist, paint daubs): strokes follow the form, small features survive,
strokes are solid with soft ends, results are reproducible and keep the image's size and range."""

import cv2
import numpy as np
import pytest

from mixmedia.engine.filters import apply
from mixmedia.engine.marks.brush import DRYING
from mixmedia.engine.marks.strokes import bristle_table, draw_strokes
from mixmedia.engine.marks.common import luma

PAINTED = ["oil", "impressionist", "paint_daubs"]
STROKED = ["oil", "impressionist"]


def rings(size: int = 192, period: float = 64.0, noise: float = 0.06, seed: int = 0):
    """Concentric colour rings (isophotes are circles) with a grain of small blobs for the media to
    smear; and the unit tangent of the circles (x, y) at every pixel."""
    yy, xx = np.mgrid[:size, :size].astype(np.float32) - (size - 1) / 2
    radius = np.hypot(xx, yy) + 1e-6
    wave = 0.5 + 0.3 * np.sin(2 * np.pi * radius / period)
    rgb = np.stack([wave, 0.8 * wave + 0.1, 1.0 - wave], axis=-1)
    grain = cv2.GaussianBlur(np.random.default_rng(seed).normal(0.0, 1.0, rgb.shape).astype(np.float32), (0, 0), 1.5)
    rgb += noise * grain / grain.std()
    return np.clip(rgb, 0, 1).astype(np.float32), np.stack([-yy / radius, xx / radius], axis=-1)


def texture_alignment(out: np.ndarray, tangent: np.ndarray, sigma: float = 6.0) -> float:
    """Mean cos² between the orientation of ``out``'s fine texture (its structure tensor's minor
    eigenvector) and ``tangent``: 1 = the texture runs along the isophotes, 0.5 = no relation."""
    grey = luma(out)
    fine = grey - cv2.GaussianBlur(grey, (0, 0), 3.0)
    gx, gy = cv2.Sobel(fine, cv2.CV_32F, 1, 0), cv2.Sobel(fine, cv2.CV_32F, 0, 1)
    jxx, jyy, jxy = (cv2.GaussianBlur(p, (0, 0), sigma) for p in (gx * gx, gy * gy, gx * gy))
    gradient = 0.5 * np.arctan2(2 * jxy, jxx - jyy)
    along = np.stack([-np.sin(gradient), np.cos(gradient)], axis=-1)
    cosine = (along * tangent).sum(axis=-1)
    inner = np.s_[16:-16, 16:-16]  # away from the frame and the centre's undefined tangent
    mask = np.hypot(*np.mgrid[: out.shape[0], : out.shape[1]] - (out.shape[0] - 1) / 2) > 12
    return float((cosine**2)[inner][mask[inner]].mean())


@pytest.mark.parametrize("name", PAINTED)
def test_the_painted_texture_runs_along_the_isophotes(name):
    photo, tangent = rings()
    out = apply(name, photo, pixel_lengths=True)
    assert texture_alignment(out, tangent) > 0.75
    # the noise of the photo itself has no direction: the measure is not biased towards the circles
    assert abs(texture_alignment(photo, tangent) - 0.5) < 0.1


@pytest.mark.parametrize("name", STROKED)
def test_a_small_dark_disk_survives_because_finer_brushes_repaint_it(name):
    size = 128
    yy, xx = np.mgrid[:size, :size]
    rng = np.random.default_rng(3)
    photo = np.clip(0.7 + rng.normal(0, 0.02, (size, size, 3)), 0, 1).astype(np.float32)
    disk = np.hypot(yy - 64.0, xx - 64.0) <= 4.0  # an eye or a mouth corner at 1 MP: 8 px across
    photo[disk] = 0.1
    core = np.hypot(yy - 64.0, xx - 64.0) <= 2.0
    painted = luma(apply(name, photo, pixel_lengths=True))
    assert painted[core].mean() < 0.3
    broad_only = luma(apply(name, photo, {"layers": 1}, pixel_lengths=True))
    assert broad_only[core].mean() > painted[core].mean() + 0.1  # it is the finer brushes that keep it


@pytest.mark.parametrize("name", STROKED)
def test_same_seed_same_pixels_another_seed_other_strokes(name):
    photo, _ = rings(160)
    first = apply(name, photo, {"seed": 4}, pixel_lengths=True)
    np.testing.assert_array_equal(first, apply(name, photo, {"seed": 4}, pixel_lengths=True))
    assert np.abs(first - apply(name, photo, {"seed": 5}, pixel_lengths=True)).mean() > 0.005


@pytest.mark.parametrize("name", PAINTED)
@pytest.mark.parametrize("shape", [(1, 1), (2, 5), (7, 3), (37, 53)])
def test_any_size_keeps_its_shape_and_range(name, shape):
    photo = np.random.default_rng(1).random((*shape, 3), dtype=np.float32)
    out = apply(name, photo)
    assert out.shape == photo.shape and out.dtype == np.float32
    assert np.isfinite(out).all() and out.min() >= 0.0 and out.max() <= 1.0


def one_stroke(angle_deg: float, radius: float = 5.0, length: float = 40.0, size: int = 96):
    """A black stroke (no tone streaks, the full dry brush) drawn once on white, from the centre along ``angle_deg``;
    the canvas and the stroke's start and end points."""
    theta = np.deg2rad(angle_deg)
    start = np.array([size / 2 - 0.5 * length * np.cos(theta), size / 2 - 0.5 * length * np.sin(theta)])
    steps = 8
    points = np.zeros((1, steps + 1, 2), np.float32)
    for i in range(steps + 1):
        points[0, i] = start + (length * i / steps) * np.array([np.cos(theta), np.sin(theta)])
    canvas = np.ones((size, size, 3), np.float32)
    height = np.zeros((size, size), np.float32)
    draw_strokes(
        np.zeros(1, np.int64), points, np.array([steps + 1]), np.zeros((1, 3), np.float32), np.array([100]),
        bristle_table(np.random.default_rng(0)), np.float32(radius), np.float32(6.0), np.float32(0.0),
        np.float32(DRYING), np.float32(1.0), np.float32(1.0), canvas, height,
    )
    return canvas[..., 0], points[0, 0], points[0, -1]


def distance_to_segment(shape, a, b):
    yy, xx = np.mgrid[: shape[0], : shape[1]].astype(np.float64)
    d = b - a
    t = np.clip(((xx - a[0]) * d[0] + (yy - a[1]) * d[1]) / (d @ d), 0, 1)
    return np.hypot(xx - (a[0] + t * d[0]), yy - (a[1] + t * d[1])), t


@pytest.mark.parametrize("angle", np.arange(0.0, 180.0, 22.5))
def test_a_stroke_at_any_angle_is_solid_inside_soft_at_its_side_streaky_and_ragged_at_its_end(angle):
    radius = 5.0
    canvas, a, b = one_stroke(angle, radius)
    distance, t = distance_to_segment(canvas.shape, a, b)
    body = (distance < radius - 1) & (t > 0) & (t < 0.9)
    assert (canvas[body] <= DRYING + 1e-6).all()  # no hole, no seam, whatever the angle
    start, late = body & (t < 0.1), body & (t > 0.7)
    assert canvas[late].std() > 2 * canvas[start].std() + 0.02  # the weak bristles run dry: streaks towards the end
    assert (canvas[distance > radius + 1] == 1.0).all()
    rim = (np.abs(distance - radius) < 0.5) & (t > 0) & (t < 1)
    assert ((canvas[rim] > 0.02) & (canvas[rim] < 0.98)).mean() > 0.5  # anti-aliased, not stair-stepped
    past_end = (distance < radius - 1) & (t == 1.0)  # the cap beyond the last point
    assert np.ptp(canvas[past_end]) > 0.5  # a dry-brush tail: some bristles reach further than others


def test_oil_on_a_flat_colour_is_a_low_bristle_texture_not_lit_tubes():
    # broad strokes on a sky once stood out as embossed worms, lit ±16 % of the colour
    flat = np.full((300, 400, 3), 0.6, np.float32)
    deviation = apply("oil", flat, pixel_lengths=True) - 0.6
    assert np.percentile(np.abs(deviation), 98) < 0.06
    assert deviation.std() > 0.003  # still paint, not a flat fill
