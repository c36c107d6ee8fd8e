"""Stage fusion: the fast solvers against the direct sparse solve, degenerate masks, blend, fuse_all."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from skimage import data

from mixmedia.engine import poisson
from mixmedia.engine.poisson import multigrid, scratch
from mixmedia.engine.fusion.blend import blend, seam_distance
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.fusion.fuse import fuse, fuse_all

LEVEL = 1 / 255


def _bench():
    """bench/fuse.py as a module (it imports bench/timing.py as ``timing``, as it does when run as a script)."""
    folder = str(Path(__file__).parents[1] / "bench")
    if folder not in sys.path:
        sys.path.append(folder)
    spec = importlib.util.spec_from_file_location("bench_fuse", Path(folder) / "fuse.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _photo_pair(h: int, w: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A crop of the astronaut as base and a blurred, hue-shifted pencil sketch of it as source."""
    photo = data.astronaut()
    rng = np.random.default_rng(seed)
    y, x = rng.integers(0, photo.shape[0] - h), rng.integers(0, photo.shape[1] - w)
    crop = np.ascontiguousarray(photo[y : y + h, x : x + w])
    _, sketch = cv2.pencilSketch(crop, sigma_s=20, sigma_r=0.08, shade_factor=0.05)
    return crop.astype(np.float32) / 255, sketch[..., ::-1].astype(np.float32) / 255


def _blob_mask(h: int, w: int, seed: int, coverage: float, slivers: int) -> np.ndarray:
    """Thresholded smooth noise (pieces and holes of all sizes) plus a few 1-px lines either way."""
    rng = np.random.default_rng(seed)
    noise = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), rng.uniform(1, 4))
    mask = noise > np.quantile(noise, 1 - coverage)
    for _ in range(slivers):
        if rng.random() < 0.5:
            mask[rng.integers(h), rng.integers(w // 2) :] = rng.random() < 0.5
        else:
            mask[rng.integers(h // 2) :, rng.integers(w)] = rng.random() < 0.5
    return mask


def _check_exact(base: np.ndarray, src: np.ndarray, mask: np.ndarray) -> None:
    reference = fuse(base, src, mask, method="direct")
    result = fuse(base, src, mask)
    assert np.abs(result - reference).max() <= 0.5 * LEVEL
    assert np.array_equal(result[~mask], base[~mask])


@settings(max_examples=12, deadline=None)
@given(
    h=st.integers(30, 80),
    w=st.integers(30, 80),
    seed=st.integers(0, 2**16),
    coverage=st.floats(0.05, 0.95),
    slivers=st.integers(0, 4),
)
def test_exact_matches_direct_on_random_masks(h, w, seed, coverage, slivers):
    base, src = _photo_pair(h, w, seed)
    _check_exact(base, src, _blob_mask(h, w, seed, coverage, slivers))


def _degenerate(name: str, h: int = 48, w: int = 64) -> np.ndarray:
    mask = np.zeros((h, w), bool)
    if name == "full":
        mask[:] = True
    elif name == "row sliver":
        mask[h // 2, 3:-3] = True
    elif name == "column sliver on the frame":
        mask[:, 0] = True
    elif name == "checkerboard":
        mask[(np.indices((h, w)).sum(0) % 2) == 0] = True
    elif name == "frame ring":
        mask[:] = True
        mask[4:-4, 4:-4] = False
    elif name == "free piece and hole":
        mask[:] = True
        mask[10:30, 20:22] = False  # a wall: the whole mask is one piece around it, anchored
        mask[:, 40] = False  # the right part is cut off and touches the wall only
    return mask


@pytest.mark.parametrize(
    "name", ["empty", "full", "row sliver", "column sliver on the frame", "checkerboard", "frame ring", "free piece and hole"]
)
def test_exact_matches_direct_on_degenerate_masks(name):
    base, src = _photo_pair(48, 64, seed=len(name))
    mask = _degenerate(name)
    _check_exact(base, src, mask)
    if name == "empty":
        assert np.array_equal(fuse(base, src, mask), base)


def _check_fast(base: np.ndarray, src: np.ndarray, mask: np.ndarray) -> None:
    """The preview: RMS error at most one level against the direct solve, pixels outside Ω bit for bit."""
    reference = fuse(base, src, mask, method="direct")
    fast = fuse(base, src, mask, method="fast")
    assert fast.dtype == np.float32 and np.all(np.isfinite(fast))
    if mask.any():
        assert np.sqrt(np.mean((fast - reference)[mask] ** 2)) <= LEVEL
    assert np.array_equal(fast[~mask], base[~mask])


@settings(max_examples=10, deadline=None)
@given(
    h=st.integers(30, 90),
    w=st.integers(30, 90),
    seed=st.integers(0, 2**16),
    coverage=st.floats(0.05, 0.95),
    slivers=st.integers(0, 4),
)
def test_fast_is_within_a_level_on_random_masks(h, w, seed, coverage, slivers):
    base, src = _photo_pair(h, w, seed)
    _check_fast(base, src, _blob_mask(h, w, seed, coverage, slivers))


@pytest.mark.parametrize(
    "name", ["empty", "full", "row sliver", "column sliver on the frame", "checkerboard", "frame ring", "free piece and hole"]
)
def test_fast_is_within_a_level_on_degenerate_masks(name):
    base, src = _photo_pair(48, 64, seed=len(name))
    _check_fast(base, src, _degenerate(name))


@pytest.mark.parametrize("seed", [1, 2])
def test_fast_and_exact_on_a_large_mask_solved_in_two_bands(seed):
    """Big enough (300 rows) for the two-thread passes on the first levels, pieces touching the frame."""
    base, src = _photo_pair(300, 260, seed)
    mask = _blob_mask(300, 260, seed, 0.5, 3)
    mask[:, :3] = True  # a strip along the frame, joined to many pieces
    assert multigrid.Hierarchy(mask).levels[1].schedule is not None
    _check_fast(base, src, mask)
    _check_exact(base, src, mask)


def test_two_band_passes_equal_the_whole_pass_bit_for_bit():
    _, src = _photo_pair(300, 280, seed=9)
    mask = _blob_mask(300, 280, 9, 0.45, 2)
    hierarchy = multigrid.Hierarchy(mask)
    rng = np.random.default_rng(0)
    start = np.where(mask[..., None], rng.random(src.shape, np.float32), src)
    fused = start.copy()
    hierarchy.bind(fused, np.zeros_like(src))
    level, coarse = hierarchy.levels[0], hierarchy.levels[1]
    assert level.schedule is not None
    coarse.values[:] = rng.random(coarse.values.shape).astype(np.float32)
    results = []
    for schedule in (level.schedule, None):
        level.schedule = schedule
        fused[:] = start
        level.smooth_and_restrict(coarse.rhs, False)
        largest = level.correct_and_smooth(coarse.values, np.float32(1.4))
        results.append((fused.copy(), coarse.rhs.copy(), largest))
    (values_a, rhs_a, largest_a), (values_b, rhs_b, largest_b) = results
    assert np.array_equal(values_a, values_b) and np.array_equal(rhs_a, rhs_b) and largest_a == largest_b
    assert not np.array_equal(values_a, start)


def test_reused_work_arrays_give_the_same_result_as_new_ones():
    """The levels of one solve serve the next of the same size: nothing of the first may leak into the second."""
    base, src = _photo_pair(150, 200, seed=4)
    first_mask, second_mask = _blob_mask(150, 200, 4, 0.7, 2), _blob_mask(150, 200, 5, 0.3, 2)
    poisson.release_scratch()
    fresh = [fuse(base, src, second_mask, method) for method in ("fast", "exact")]
    poisson.release_scratch()
    poisoned = np.full_like(base, np.nan)  # NaN boundary values: NaN work arrays
    for method in ("fast", "exact"):
        assert np.isnan(fuse(poisoned, src, first_mask, method)[first_mask]).all()
    reused = [fuse(base, src, second_mask, method) for method in ("fast", "exact")]
    for a, b in zip(fresh, reused):
        assert np.array_equal(a, b)


def test_fast_falls_back_for_other_channel_counts_and_dtypes():
    base, src = _photo_pair(60, 70, seed=8)
    mask = _blob_mask(60, 70, 8, 0.5, 1)
    four = lambda image: np.dstack([image, image[..., :1]])  # noqa: E731
    _check_fast(four(base), four(src), mask)
    doubled = fuse(base.astype(np.float64), src.astype(np.float64), mask, "fast")
    assert np.abs(doubled - fuse(base, src, mask, "fast")).max() < 1e-5


@pytest.mark.parametrize("channels", [1, 4])
def test_multigrid_solves_any_number_of_channels(channels):
    """Channels go through the solver three at a time: one and four exercise the padding of a group."""
    base, src = _photo_pair(50, 70, seed=channels)
    omega = _blob_mask(50, 70, channels, 0.5, 2)
    outside = np.dstack([base - src] * 2)[..., :channels]
    planes = outside[..., 0] if channels == 1 else outside
    exact = poisson.membrane_multigrid(planes, omega)
    assert exact.shape == planes.shape
    assert np.abs(exact - poisson.membrane_direct(planes, omega)).max() <= 0.5 * LEVEL


def test_whole_image_keeps_source_gradients_and_base_mean():
    base, src = _photo_pair(40, 50, seed=3)
    out = fuse(base, src, np.ones((40, 50), bool))
    assert np.allclose(out - src, (base - src).mean(axis=(0, 1)), atol=1e-5)


@pytest.fixture(scope="module")
def realistic():
    base, src, mask = _bench().realistic_stage(0.08)
    return base, src, mask, fuse(base, src, mask, method="direct")


def test_exact_and_fast_on_a_realistic_stage(realistic):
    base, src, mask, reference = realistic
    exact = fuse(base, src, mask)
    fast = fuse(base, src, mask, method="fast")
    assert np.abs(exact - reference).max() <= 0.5 * LEVEL
    assert np.sqrt(np.mean((fast - reference)[mask] ** 2)) <= LEVEL
    assert np.array_equal(fast[~mask], base[~mask])
    # The seam has gone: across the mask's edges the fused image steps about as much as the source
    # does there (the seams follow detail), far less than the hard paste.
    hard = np.where(mask[..., None], src, base)
    seam = mask[:, 1:] != mask[:, :-1]
    jump = lambda image: np.abs(np.diff(image, axis=1))[seam].mean()  # noqa: E731
    assert jump(exact) < min(0.6 * jump(hard), 1.25 * jump(src))


def test_blend_endpoints_and_ramp(realistic):
    base, src, mask, fused = realistic
    hard = blend(base, src, fused, mask, 0.0)
    assert np.array_equal(hard[mask], src[mask]) and np.array_equal(hard[~mask], base[~mask])
    assert np.array_equal(blend(base, src, fused, mask, math.inf), fused)
    deepest = float(seam_distance(mask).max())
    assert np.allclose(blend(base, src, fused, mask, 2 * deepest)[mask], fused[mask], atol=0.5 * np.abs(fused - src).max())
    gaps = [np.abs(blend(base, src, fused, mask, w) - fused).mean() for w in (2.0, 8.0, 32.0)]
    assert gaps[0] > gaps[1] > gaps[2]
    per_pixel = blend(base, src, fused, mask, np.full(mask.shape, 8.0, np.float32))
    assert np.array_equal(per_pixel, blend(base, src, fused, mask, 8.0))
    assert np.array_equal(blend(base, src, fused, mask, 8.0, seam_distance(mask)), per_pixel)
    whole = np.ones_like(mask)  # no seam: no ramp, only the two ends
    assert np.array_equal(blend(base, src, fused, whole, 1e6), src)
    assert np.array_equal(blend(base, src, fused, whole, math.inf), fused)
    with pytest.raises(MixmediaError, match="width"):
        blend(base, src, fused, mask, -1.0)
    with pytest.raises(MixmediaError, match="seam distances"):
        blend(base, src, fused, mask, 8.0, seam_distance(mask)[:2, :2])


def test_fuse_all_one_region_is_identity_and_offset_regions_join():
    base, _ = _photo_pair(60, 80, seed=5)
    levels = (_blob_mask(60, 80, 5, 0.4, 0)).astype(np.uint8)
    assert np.abs(fuse_all([base], np.zeros_like(levels)) - base).max() < 1e-5
    out = fuse_all([base, base + 0.3], levels)
    # Gradients agree everywhere, so the single solve removes the offset: base plus a constant.
    assert np.abs(out - base - (out - base).mean()).max() < 1e-4
    with pytest.raises(MixmediaError, match="level 2"):
        fuse_all([base, base], levels * 2)


def test_bad_inputs_name_the_culprit():
    base, src = _photo_pair(30, 30, seed=0)
    with pytest.raises(MixmediaError, match="method"):
        fuse(base, src, np.ones((30, 30), bool), method="magic")
    with pytest.raises(MixmediaError, match="mask"):
        fuse(base, src, np.ones((30, 30), np.uint8))


def test_work_arrays_serve_smaller_stages_and_are_let_go_when_the_photo_shrinks():
    def solve(h, w):
        base, src = _photo_pair(h, w, seed=1)
        fuse(base, src, _blob_mask(h, w, 4, 0.4, 1), method="fast")

    finest = lambda: scratch.SCRATCH._free.get(0)  # noqa: E731
    poisson.release_scratch()
    solve(120, 160)
    kept = finest()
    solve(100, 150)
    assert finest() is kept  # a smaller stage: the arrays are cut down, no new memory
    for _ in range(scratch.Scratch.MAX_IDLE):
        solve(30, 40)
    assert finest() is kept  # a few small solves keep them
    deeper = set(scratch.SCRATCH._free) - {0}
    assert deeper  # the big solve's coarse levels, which the small (one-level) solves never reach
    solve(30, 40)
    assert finest() is None and not deeper & set(scratch.SCRATCH._free)  # mostly idle for long: let go, every depth
    solve(30, 40)
    assert finest().capacity < kept.capacity / 4
    poisson.release_scratch()


def _hatching_over_a_plain_ground(h: int = 120, w: int = 240) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A flat dark base, a light source of 45° hatching (period 8 px), the source's region the right half."""
    y, x = np.mgrid[0:h, 0:w]
    lines = np.where(np.sin(2 * np.pi * (x + y) / 8) > 0, 0.95, 0.65).astype(np.float32)
    src = np.repeat(lines[..., None], 3, axis=2) * np.array([1.0, 0.9, 0.8], np.float32)
    base = np.full((h, w, 3), (0.25, 0.3, 0.2), np.float32)
    mask = np.zeros((h, w), bool)
    mask[:, w // 2 :] = True
    return base, src, mask


def _texture_energy_by_column(image: np.ndarray) -> np.ndarray:
    """Mean |vertical difference| of each column: the hatching's gradient energy (the base has none)."""
    return np.abs(np.diff(image[..., 0], axis=0)).mean(axis=0)


@pytest.mark.parametrize("method", ["exact", "fast"])
def test_texture_fade_ramps_the_marks_in_across_the_seam_instead_of_a_step(method):
    base, src, mask = _hatching_over_a_plain_ground()
    seam, fade = mask.shape[1] // 2, 24.0
    full = _texture_energy_by_column(src)[seam:].mean()
    hard = _texture_energy_by_column(fuse(base, src, mask, method, texture_fade=0.0))[seam:]
    faded = _texture_energy_by_column(fuse(base, src, mask, method, texture_fade=fade))[seam:]
    assert hard[1] > 0.9 * full  # without the fade the hatching is at full strength one pixel in: a step
    ramp = [faded[round(fade * f)] / full for f in (0.1, 0.3, 0.5, 0.7)]
    assert ramp[0] < 0.15 and all(a < b for a, b in zip(ramp, ramp[1:])) and 0.3 < ramp[2] < 0.7
    assert faded[int(fade) + 2 :].min() > 0.95 * full  # beyond the band, the source's marks unchanged


def test_texture_fade_leaves_the_colour_fused_and_the_outside_untouched():
    base, src, mask = _hatching_over_a_plain_ground()
    seam = mask.shape[1] // 2
    out = fuse(base, src, mask, texture_fade=24.0)
    assert np.array_equal(out[~mask], base[~mask])
    step = out[:, seam].mean(axis=0) - base[:, seam - 1].mean(axis=0)
    assert np.abs(step).max() < 0.02  # no colour seam: the membrane still joins the source's colour to the base
    plain = fuse(base, src, mask, texture_fade=0.0)
    far = slice(seam + 40, None)  # past the band, the fade changes nothing the eye would see
    assert np.abs(out[:, far] - plain[:, far]).max() < 2 * LEVEL


def test_the_default_texture_fade_is_the_declared_one_scaled_to_the_image():
    from mixmedia.engine.fusion.fuse import TEXTURE_FADE
    from mixmedia.engine.params import length_scale

    base, src, mask = _hatching_over_a_plain_ground()
    declared = TEXTURE_FADE.default * length_scale(base.shape)
    np.testing.assert_array_equal(fuse(base, src, mask), fuse(base, src, mask, texture_fade=declared))
    assert not np.array_equal(fuse(base, src, mask), fuse(base, src, mask, texture_fade=0.0))
