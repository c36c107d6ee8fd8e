"""The engine's stages against their definitions (DESIGN.md, stages 1, 2, 3, 7)."""

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia import engine
from mixmedia.engine.segment.cluster import thresholds
from mixmedia.engine.color import lab_to_rgb, mix_lab, rgb_to_lab
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.marks.common import luma
from mixmedia.engine.segment.mixture import fit_mixture


@pytest.fixture(scope="module")
def coffee():
    return (data.coffee()[::2, ::2] / 255.0).astype(np.float32)


def test_detail_map_one_level_is_the_absolute_high_pass(coffee):
    grey = luma(coffee)
    expected = np.abs(grey - cv2.GaussianBlur(grey, (5, 5), 0, borderType=cv2.BORDER_REFLECT))
    np.testing.assert_allclose(engine.detail_map(coffee, levels=1), expected, atol=1e-6)


def test_detail_map_is_zero_on_a_flat_image_and_high_on_texture():
    flat = np.full((64, 64, 3), 0.4, np.float32)
    assert engine.detail_map(flat).max() < 1e-6
    rng = np.random.default_rng(1)
    half = flat.copy()
    half[:, 32:] = rng.random((64, 32, 1), dtype=np.float32)
    detail = engine.detail_map(half)
    assert detail.dtype == np.float32 and detail.shape == (64, 64)
    assert detail[:, 44:].mean() > 10 * detail[:, :20].mean()


def test_more_levels_add_coarser_detail(coffee):
    assert engine.detail_map(coffee, 4).sum() > engine.detail_map(coffee, 1).sum()


def test_thresholds_are_the_exact_argmax_of_the_mixture():
    rng = np.random.default_rng(7)
    for _ in range(20):
        n = rng.integers(2, 6)
        means, variances = rng.normal(0, 1, n), rng.uniform(0.01, 2, n)
        weights = rng.dirichlet(np.ones(n))
        breaks, owners = thresholds(means, variances, weights)
        x = rng.uniform(-6, 6, 20000)
        log_density = np.log(weights) - 0.5 * np.log(2 * np.pi * variances) - 0.5 * (x[:, None] - means) ** 2 / variances
        np.testing.assert_array_equal(owners[np.searchsorted(breaks, x, side="right")], np.argmax(log_density, axis=1))


def test_cluster_orders_levels_from_low_to_high_detail(coffee):
    detail = engine.detail_map(coffee)
    labels = engine.cluster(detail, 3)
    assert labels.dtype == np.uint8 and labels.shape == detail.shape
    means = [detail[labels == k].mean() for k in range(3)]
    assert means == sorted(means) and len(np.unique(labels)) == 3


def _cluster_sample(detail: np.ndarray, seed: int) -> np.ndarray:
    """The subsample cluster() fits its mixture on, drawn as it draws it."""
    rng = np.random.default_rng(seed)
    values = detail.ravel()
    size = engine.cluster.__globals__["SAMPLE_SIZE"]
    sample = values[rng.integers(0, values.size, size)] if values.size > size else values
    return sample.reshape(-1, 1).astype(np.float64)


def test_cluster_assigns_like_the_mixture_posterior(coffee):
    detail = engine.detail_map(coffee)
    labels = engine.cluster(detail, 3, seed=3)
    # Refit as cluster() does and check its assignment is the posterior argmax, ranked by mean.
    mixture = fit_mixture(_cluster_sample(detail, 3), 3, reg_covar=1e-9, seed=3)
    rank = np.argsort(np.argsort(mixture.means.ravel()))
    expected = rank[mixture.predict(detail.reshape(-1, 1))].reshape(detail.shape)
    assert (labels == expected).mean() > 0.9999


def _photos():
    from sklearn.datasets import load_sample_image

    return {"astronaut": data.astronaut(), "coffee": data.coffee(), "chelsea": data.chelsea(),
            "china": load_sample_image("china.jpg")}


@pytest.mark.parametrize("name", ["astronaut", "coffee", "chelsea", "china"])
def test_cluster_mixture_matches_scikit_learn(name):
    """Our EM and scikit-learn's, fitted on the same subsample, stop within one convergence tolerance
    of each other's likelihood and split the photo alike."""
    from sklearn.mixture import GaussianMixture

    detail = engine.detail_map((_photos()[name] / 255.0).astype(np.float32))
    for seed in (0, 3):
        sample = _cluster_sample(detail, seed)
        ours = fit_mixture(sample, 3, reg_covar=1e-9, seed=seed)
        theirs = GaussianMixture(3, covariance_type="full", random_state=seed, reg_covar=1e-9).fit(sample)
        assert abs(ours.score(sample) - theirs.score(sample)) < theirs.tol
        rank = np.empty(3, np.uint8)
        rank[np.argsort(theirs.means_.ravel())] = np.arange(3)
        breaks, owners = thresholds(theirs.means_.ravel(), theirs.covariances_.ravel(), theirs.weights_)
        expected = rank[owners][np.searchsorted(breaks, detail, side="right")]
        assert (engine.cluster(detail, 3, seed=seed) == expected).mean() > 0.99


def test_mixture_is_deterministic_and_recovers_separated_components():
    rng = np.random.default_rng(1)
    truth = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    points = np.concatenate([rng.normal(centre, 1.0, (300, 2)) for centre in truth])
    first, again = fit_mixture(points, 3, reg_covar=1e-6, seed=5), fit_mixture(points, 3, reg_covar=1e-6, seed=5)
    assert np.array_equal(first.means, again.means) and np.array_equal(first.covariances, again.covariances)
    order = np.argsort(first.means[:, 0] + 2 * first.means[:, 1])
    np.testing.assert_allclose(first.means[order], truth, atol=0.2)
    np.testing.assert_allclose(first.covariances[order], np.broadcast_to(np.eye(2), (3, 2, 2)), atol=0.2)
    np.testing.assert_allclose(first.weights, 1 / 3, atol=0.01)
    labels = first.predict(points)
    assert all(len(np.unique(labels[i * 300:(i + 1) * 300])) == 1 for i in range(3))


def test_mixture_stays_finite_on_repeated_points():
    """More components than distinct values: the regularised covariances keep every density finite."""
    points = np.repeat([[1.0, 2.0], [5.0, 5.0]], 20, axis=0)
    mixture = fit_mixture(points, 4, reg_covar=1.0, seed=0)
    assert np.isfinite(mixture.score(points)) and np.isfinite(mixture.means).all()
    assert len(np.unique(mixture.predict(points)[:20])) == 1


def test_cluster_splits_exactly_as_many_distinct_values_as_levels():
    detail = np.repeat(np.array([0.0, 0.5, 1.0], np.float32), 400).reshape(30, 40)
    labels = engine.cluster(detail, 3)
    assert [np.unique(labels[detail == v]).tolist() for v in (0.0, 0.5, 1.0)] == [[0], [1], [2]]


def test_cluster_refuses_a_constant_image_and_too_many_levels():
    with pytest.raises(MixmediaError, match="uniform detail"):
        engine.cluster(np.zeros((32, 32), np.float32), 3)
    two_values = np.zeros((32, 32), np.float32)
    two_values[:, 16:] = 1.0
    with pytest.raises(MixmediaError, match="2 distinct detail values"):
        engine.cluster(two_values, 4)


def test_close_cascade_fills_small_holes_and_composites_in_order():
    labels = np.zeros((40, 40), np.uint8)
    labels[5:35, 5:35] = 1
    labels[20, 20] = 0  # a pinhole in level 1
    labels[10:30, 10:30] = 2
    labels[15, 15] = 1  # a pinhole in level 2
    closed = engine.close_levels(labels, 3, radius=2)
    assert closed[20, 20] == 2 and closed[15, 15] == 2
    assert (closed[:4] == 0).all()
    np.testing.assert_array_equal(engine.close_levels(labels, 3, radius=0), labels)


def test_lab_round_trip_and_color_mix_endpoints(coffee):
    assert np.abs(lab_to_rgb(rgb_to_lab(coffee)) - coffee).max() < 2 / 255
    grey = np.repeat(luma(coffee)[..., None], 3, axis=2)
    np.testing.assert_allclose(engine.color_mix(coffee, grey, 1.0), coffee, atol=2 / 255)
    mixed = engine.color_mix(grey, coffee, 0.0)
    lab_mixed, lab_grey, lab_photo = rgb_to_lab(mixed), rgb_to_lab(grey), rgb_to_lab(coffee)
    # Compare where the mix stays inside the sRGB gamut and away from the log floor (clipping is expected elsewhere).
    visible = (coffee.min(axis=2) > 0.05) & (mixed.min(axis=2) > 1 / 255) & (mixed.max(axis=2) < 254 / 255)
    np.testing.assert_allclose(lab_mixed[visible][:, 0], lab_grey[visible][:, 0], atol=0.02)
    np.testing.assert_allclose(lab_mixed[visible][:, 1:], lab_photo[visible][:, 1:], atol=0.02)
    with pytest.raises(MixmediaError, match="alpha"):
        engine.color_mix(coffee, coffee, 1.5)


def _lab_reference(rgb):
    """Ruderman lαβ of sRGB by the formulas, in float64 (the test's own copy of the definition)."""
    rgb = np.clip(rgb.astype(np.float64), 0, 1)
    linear = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    lms = linear @ np.array([[0.3811, 0.5783, 0.0402], [0.1967, 0.7244, 0.0782], [0.0241, 0.1288, 0.8444]]).T + 0.004
    to_lab = np.diag([1 / np.sqrt(3), 1 / np.sqrt(6), 1 / np.sqrt(2)]) @ np.array([[1, 1, 1], [1, 1, -2], [1, -1, 0]])
    return np.log10(lms) @ to_lab.T


def test_lab_conversions_follow_the_formulas_and_are_continuous(coffee):
    np.testing.assert_allclose(rgb_to_lab(coffee), _lab_reference(coffee), atol=1e-4)
    ramp = np.linspace(-0.1, 1.1, 3 * 4001, dtype=np.float32).reshape(1, -1, 3)
    np.testing.assert_allclose(rgb_to_lab(ramp), _lab_reference(ramp), atol=2e-4)  # clipped outside [0, 1]
    # A sweep of greys 2⁻²⁰ apart comes back as a sweep: no jumps where a table lookup would step.
    sweep = np.linspace(0, 1, 2**20 + 1, dtype=np.float32).repeat(3).reshape(1, -1, 3)
    back = lab_to_rgb(rgb_to_lab(sweep))[0]
    assert np.abs(np.diff(back, axis=0)).max() < 2e-5  # a lookup at the nearest entry: 3e-3
    with pytest.raises(MixmediaError, match="H×W×3"):
        rgb_to_lab(coffee[..., :2])
    lab = rgb_to_lab(coffee)
    with pytest.raises(MixmediaError, match="differ in size"):
        mix_lab(lab, lab[:3], 0.5)


def chroma_rises_in_the_darks(painting: np.ndarray, photo: np.ndarray, alpha: float, by: float = 4.0) -> float:
    """Fraction of the mix's dark pixels (CIELAB L* < 15) whose chroma C* exceeds both the painting's and the photo's
    by more than ``by``: colour the mix made up."""
    from skimage.color import rgb2lab

    mixed, painted, original = (rgb2lab(image) for image in (engine.color_mix(painting, photo, alpha), painting, photo))
    chroma = [np.hypot(lab[..., 1], lab[..., 2]) for lab in (mixed, painted, original)]
    dark = mixed[..., 0] < 15
    assert dark.mean() > 0.001, "the photo has no darks to judge"
    return float(np.mean((chroma[0] - np.maximum(chroma[1], chroma[2]))[dark] > by))


@pytest.mark.parametrize("name", ["coffee", "astronaut", "hubble_deep_field", "retina"])
def test_the_colour_mix_does_not_amplify_chroma_near_black(name):
    """A painting lighter than the photo in its shadows (paper, washes) takes the photo's colour there: as bare cone
    ratios of near-black noise, that came out as red and green specks in 0.6–12 % of the darks of these photos at
    alpha 0.3–0.5."""
    photo = (getattr(data, name)()[:800, :800] / 255.0).astype(np.float32)
    lifted = np.ascontiguousarray(cv2.GaussianBlur(photo, (0, 0), 2) ** 0.7)
    for alpha in (0.3, 0.5, 0.7):
        assert chroma_rises_in_the_darks(lifted, photo, alpha) < 0.002
    assert np.abs(engine.color_mix(photo, photo, 0.5) - photo).max() < 1e-3  # a painting that is the photo comes back


def test_fuse_keeps_the_outside_and_follows_the_source_gradients():
    rng = np.random.default_rng(0)
    base = rng.random((30, 40, 3), dtype=np.float32)
    src = rng.random((30, 40, 3), dtype=np.float32)
    mask = np.zeros((30, 40), bool)
    mask[5:20, 10:40] = True  # touches the right border
    fused = engine.fuse(base, src, mask)
    np.testing.assert_array_equal(fused[~mask], base[~mask])
    whole = engine.fuse(base, src, np.ones((30, 40), bool))
    np.testing.assert_allclose(whole - src, np.broadcast_to((base - src).mean(axis=(0, 1)), src.shape), atol=1e-5)


def test_colour_conversions_leave_their_input_alone_and_take_views(coffee):
    from mixmedia.engine.color import linear_to_srgb, srgb_to_linear

    flipped = coffee[::-1]  # a view, as Blender's bottom-up rows give
    before = flipped.copy()
    back = linear_to_srgb(srgb_to_linear(flipped))
    np.testing.assert_array_equal(flipped, before)
    np.testing.assert_allclose(back, before, atol=1e-5)
