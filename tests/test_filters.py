"""The artistic filters: the contract every registered filter keeps, then one property of each medium."""

from functools import lru_cache

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.filters import FILTERS, apply, get
from mixmedia.engine.marks.common import luma
from mixmedia.engine.params import scale_lengths

NAMES = sorted(FILTERS)


def photo(name: str, size: int) -> np.ndarray:
    """A real photo from skimage data, area-resized to ``size`` px wide, float32 in [0, 1]."""
    image = getattr(data, name)()
    height = round(image.shape[0] * size / image.shape[1])
    return (cv2.resize(image, (size, height), interpolation=cv2.INTER_AREA) / 255.0).astype(np.float32)


ASTRONAUT = photo("astronaut", 96)
COFFEE = photo("coffee", 128)


@lru_cache(maxsize=None)
def default_output(name: str) -> np.ndarray:
    return apply(name, ASTRONAUT)


def has_seed(name: str) -> bool:
    return any(p.name == "seed" for p in get(name).params)


def length_params(name: str) -> list[str]:
    return [p.name for p in get(name).params if p.length]


# --- the contract, for every registered filter ---------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_pixels_and_another_seed_changes_them(name):
    # to within float rounding: OpenCV's threaded reductions may differ in the last bit between runs
    np.testing.assert_allclose(apply(name, ASTRONAUT), default_output(name), atol=1e-6)
    if has_seed(name):
        larger = photo("astronaut", 256)  # big enough that every texture spans several pixels
        assert np.abs(apply(name, larger, {"seed": 1}) - apply(name, larger)).max() > 0.01


@pytest.mark.parametrize("name", NAMES)
def test_shape_dtype_and_range_are_kept_and_the_input_is_untouched(name):
    before = COFFEE.copy()
    out = apply(name, COFFEE)
    np.testing.assert_array_equal(COFFEE, before)
    assert out.shape == COFFEE.shape and out.dtype == np.float32
    assert np.isfinite(out).all() and out.min() >= 0.0 and out.max() <= 1.0


@pytest.mark.parametrize("name", NAMES)
def test_output_differs_from_the_photo_and_from_every_other_filter(name):
    out = default_output(name)
    assert np.abs(out - ASTRONAUT).mean() > 0.01
    for other in NAMES:
        if other != name:
            assert np.abs(out - default_output(other)).mean() > 0.005, f"{name} looks the same as {other}"


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("image", ["tiny", "grey"])
def test_works_on_8x8_and_on_a_grey_image(name, image):
    rgb = ASTRONAUT[40:48, 40:48].copy() if image == "tiny" else np.repeat(luma(ASTRONAUT)[..., None], 3, axis=2)
    out = apply(name, rgb)
    assert out.shape == rgb.shape and np.isfinite(out).all()
    assert 0.0 <= out.min() and out.max() <= 1.0


@pytest.mark.parametrize("name", [n for n in NAMES if length_params(n)])
def test_lengths_are_scaled_to_the_image_unless_pinned_in_pixels(name):
    spec = get(name)
    scaled = scale_lengths(spec.params, spec.defaults(), ASTRONAUT.shape)
    pinned = apply(name, ASTRONAUT, scaled, pixel_lengths=True)
    np.testing.assert_allclose(pinned, default_output(name), atol=1e-5)
    unscaled = apply(name, ASTRONAUT, pixel_lengths=True)  # the 1-MP defaults taken as plain pixels
    assert np.abs(unscaled - default_output(name)).mean() > 0.002



CHINA_SHAPE = (427, 640)  # sklearn's china.jpg, the README demo: 0.27 MP
SIZES_THAT_SCALE_FREELY = [(1000, 1000), (817, 1224), (3000, 4000)]  # 1 MP, china.jpg resized to 1 MP, 12 MP


def test_every_length_of_a_filter_is_a_mark():
    for name in NAMES:
        assert all(p.mark for p in get(name).params if p.length), name


def test_marks_stop_shrinking_at_the_floor_below_0_64_mp_and_region_lengths_do_not():
    from mixmedia.engine.params import MARK_SCALE_FLOOR, length_scale
    from mixmedia.nodes.catalog import CLOSE_PARAMS

    pencil = get("pencil")
    small = scale_lengths(pencil.params, pencil.defaults(), CHINA_SHAPE)
    assert length_scale(CHINA_SHAPE) < 0.55 < MARK_SCALE_FLOOR <= 1.0
    assert small["stroke_width"] == pytest.approx(2.4 * MARK_SCALE_FLOOR) and small["stroke_width"] > 1.9
    assert small["stroke_length"] == pytest.approx(34.0 * MARK_SCALE_FLOOR)
    assert small["jitter"] == pencil.defaults()["jitter"]  # not a length: never scaled
    close = scale_lengths(CLOSE_PARAMS, {p.name: p.default for p in CLOSE_PARAMS}, CHINA_SHAPE)
    assert close["radius"] == round(12 * length_scale(CHINA_SHAPE)) == 6  # where each medium goes: scaled freely
    tiny = scale_lengths(pencil.params, pencil.defaults(), (100, 100))
    assert tiny["stroke_width"] == small["stroke_width"]  # a floor, not a slope


@pytest.mark.parametrize("shape", SIZES_THAT_SCALE_FREELY)
def test_the_floor_changes_no_length_at_1_mp_and_above(shape):
    from mixmedia.engine.params import length_scale

    factor = length_scale(shape)
    for name in NAMES:
        spec = get(name)
        scaled = scale_lengths(spec.params, spec.defaults(), shape)
        for p in spec.params:
            if p.length:
                expected = max(1, round(p.default * factor)) if p.kind == "int" else p.default * factor
                assert scaled[p.name] == pytest.approx(expected), (name, p.name)


def test_a_thumbnail_gets_its_photo_s_marks_shrunk_not_floored_marks_of_its_own():
    from mixmedia.engine.params import MARK_SCALE_FLOOR, length_scale

    pencil, thumbnail = get("pencil"), (160, 240)
    own = scale_lengths(pencil.params, pencil.defaults(), thumbnail)
    of_china = scale_lengths(pencil.params, pencil.defaults(), thumbnail, preview_of=CHINA_SHAPE)
    of_12_mp = scale_lengths(pencil.params, pencil.defaults(), thumbnail, preview_of=(3000, 4000))
    shrink = length_scale(thumbnail) / length_scale(CHINA_SHAPE)
    assert own["stroke_width"] == pytest.approx(2.4 * MARK_SCALE_FLOOR)
    assert of_china["stroke_width"] == pytest.approx(2.4 * MARK_SCALE_FLOOR * shrink) and of_china["stroke_width"] < own["stroke_width"]
    assert of_12_mp["stroke_length"] == pytest.approx(34.0 * length_scale(thumbnail))  # above the floor: plain scaling


@lru_cache(maxsize=None)
def china() -> np.ndarray:
    from sklearn.datasets import load_sample_image

    return (load_sample_image("china.jpg")[150:310, 200:400] / 255.0).astype(np.float32)


@pytest.mark.parametrize("name", ["pencil", "oil"])
def test_a_small_photo_is_painted_with_floored_marks_and_the_same_pixels_for_a_seed(name):
    """china.jpg's own 0.27 MP: the marks are the floor's size, not half their 1-MP size, and reproducible."""
    from mixmedia.engine.params import MARK_SCALE_FLOOR, length_scale

    spec, crop = get(name), china()
    full_size = (*CHINA_SHAPE, 3)  # a crop of the photo at its own size, painted as the whole photo is
    floored = scale_lengths(spec.params, spec.defaults(), full_size)
    out = apply(name, crop, floored, pixel_lengths=True)
    np.testing.assert_array_equal(out, apply(name, crop, floored, pixel_lengths=True))
    assert all(floored[n] == pytest.approx(spec.defaults()[n] * MARK_SCALE_FLOOR) for n in length_params(name))
    halved = {**floored, **{n: spec.defaults()[n] * length_scale(full_size) for n in length_params(name)}}
    unfloored = apply(name, crop, halved, pixel_lengths=True)  # the marks scaled all the way down, as before the floor
    assert np.abs(out - unfloored).mean() > 0.01  # the floor bites at this size


# --- one property of each medium -----------------------------------------------------------------


def as_crop_of_1mp(name: str, rgb: np.ndarray, values: dict | None = None) -> np.ndarray:
    """The filter with its lengths in plain pixels: how a crop of a 1-MP photo looks (small test images
    would otherwise scale brushes down to a pixel or two)."""
    return apply(name, rgb, values, pixel_lengths=True)


def local_std(grey: np.ndarray, k: int = 5) -> np.ndarray:
    mean = cv2.blur(grey, (k, k))
    return np.sqrt(np.maximum(cv2.blur(grey * grey, (k, k)) - mean * mean, 0.0))


def edges(rgb: np.ndarray) -> np.ndarray:
    return cv2.Canny((luma(rgb) * 255).astype(np.uint8), 60, 140) > 0


def near_strong_edges(rgb: np.ndarray, reach: int) -> np.ndarray:
    """Pixels within ``reach`` px of the photo's strongest 10 % of (slightly smoothed) gradients."""
    grey = cv2.GaussianBlur(luma(rgb), (0, 0), 1.5)
    magnitude = np.hypot(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))
    strong = (magnitude > np.quantile(magnitude, 0.9)).astype(np.uint8)
    return cv2.dilate(strong, np.ones((2 * reach + 1,) * 2, np.uint8)) > 0


def colour_ids(rgb: np.ndarray) -> np.ndarray:
    """One integer per exact colour."""
    q = np.round(rgb * 65535).astype(np.int64)
    return (q[..., 0] * 65536 + q[..., 1]) * 65536 + q[..., 2]


def test_crystallize_is_flat_compact_cells():
    cell = 8
    out = apply("crystallize", COFFEE, {"cell": cell}, pixel_lengths=True)
    ids = colour_ids(out)
    expected_cells = np.ceil(COFFEE.shape[0] / cell) * np.ceil(COFFEE.shape[1] / cell)
    assert len(np.unique(ids)) <= expected_cells
    ys, xs = np.indices(ids.shape)
    for value in np.unique(ids)[::7]:
        inside = ids == value
        assert inside.sum() <= 4 * cell * cell
        assert np.ptp(ys[inside]) <= 3 * cell and np.ptp(xs[inside]) <= 3 * cell


def test_photocopy_is_near_binary_grey_toner():
    out = as_crop_of_1mp("photocopy", COFFEE)
    assert np.array_equal(out[..., 0], out[..., 1]) and np.array_equal(out[..., 1], out[..., 2])
    grey = out[..., 0]
    assert ((grey < 0.1) | (grey > 0.9)).mean() > 0.85
    assert (grey < 0.1).mean() > 0.03 and (grey > 0.9).mean() > 0.3


def test_cartoon_has_dark_outlines_on_edges_and_is_flat_elsewhere():
    out = as_crop_of_1mp("cartoon", COFFEE)
    on_edge, away = near_strong_edges(COFFEE, 2), ~near_strong_edges(COFFEE, 6)
    darkening = luma(COFFEE) - luma(out)
    assert darkening[on_edge].mean() > darkening[away].mean() + 0.05
    assert np.median(local_std(luma(out))[away]) < 0.5 * np.median(local_std(luma(COFFEE))[away])


def test_cartoon_draws_no_band_contour_across_a_smooth_sky():
    ramp = np.linspace(0.35, 0.95, 256, dtype=np.float32)  # a sky from haze to blue, brighter upwards
    sky = np.stack([ramp * 0.8, ramp * 0.9, ramp], axis=-1)[:, None, :].repeat(96, axis=1)
    out = as_crop_of_1mp("cartoon", sky)
    steps = np.abs(np.diff(luma(out)[8:-8, 48]))
    assert steps.max() < 4 * (ramp[1] - ramp[0])  # no jump: the bands are eased into each other
    assert np.ptp(luma(out)[8:-8, 48]) > 0.4  # and the sky still goes from dark to light


def test_oil_has_fewer_distinct_colours_locally_than_the_photo():
    def distinct_per_window(rgb, k=8):
        q = (rgb * 31).astype(np.int64)
        ids = (q[..., 0] * 32 + q[..., 1]) * 32 + q[..., 2]
        h, w = ids.shape
        windows = ids[: h // k * k, : w // k * k].reshape(h // k, k, w // k, k).swapaxes(1, 2).reshape(-1, k * k)
        return np.median([len(np.unique(row)) for row in windows])

    assert distinct_per_window(as_crop_of_1mp("oil", COFFEE, {"relief": 0.0})) < 0.6 * distinct_per_window(COFFEE)


def test_pencil_puts_more_layers_on_darker_tones_over_white_paper():
    out = as_crop_of_1mp("pencil", COFFEE, {"outline": 0.0})
    tone = luma(COFFEE)
    ink = 1.0 - luma(out)
    dark, light = tone < np.quantile(tone, 0.2), tone > np.quantile(tone, 0.8)
    assert ink[dark].mean() > ink[light].mean() + 0.25
    assert np.median(luma(out)[tone > 0.75]) > 0.9  # where the photo is light, bare white-ish paper shows


def test_watercolor_darkens_the_edges_of_washes():
    plain = as_crop_of_1mp("watercolor", COFFEE, {"edge_darkening": 0.0})
    darkening = luma(plain) - luma(as_crop_of_1mp("watercolor", COFFEE))
    on_edge = edges(COFFEE)
    flat = local_std(luma(COFFEE), 9) < np.quantile(local_std(luma(COFFEE), 9), 0.4)
    assert darkening[on_edge].mean() > 3 * max(darkening[flat].mean(), 1e-3)


def test_watercolor_granulation_adds_paper_grain_to_the_washes():
    smooth = as_crop_of_1mp("watercolor", COFFEE, {"granulation": 0.0, "turbulence": 0.0, "edge_darkening": 0.0})
    grainy = as_crop_of_1mp("watercolor", COFFEE, {"turbulence": 0.0, "edge_darkening": 0.0})
    assert np.median(local_std(luma(grainy), 3)) > 2 * np.median(local_std(luma(smooth), 3))


def test_paint_daubs_flattens_detail_but_keeps_edges_sharp():
    out = as_crop_of_1mp("paint_daubs", COFFEE)
    blurred = cv2.GaussianBlur(COFFEE, (0, 0), 2.0)
    assert np.median(local_std(luma(out))) < 0.6 * np.median(local_std(luma(COFFEE)))

    def strong_gradient(rgb):
        grey = luma(rgb)
        return np.quantile(np.hypot(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1)), 0.99)

    assert strong_gradient(out) > 1.5 * strong_gradient(blurred)


def test_impressionist_strokes_are_elongated_flat_dabs():
    out = apply("impressionist", COFFEE, {"brush": 2.5, "layers": 1, "stroke_length": 9, "relief": 0.0}, pixel_lengths=True)
    ids = colour_ids(out)
    ratios = []
    for value in np.unique(ids):
        count, labels = cv2.connectedComponents((ids == value).astype(np.uint8))
        for part in range(1, count):
            ys, xs = np.nonzero(labels == part)
            if ys.size >= 40:
                eigen = np.linalg.eigvalsh(np.cov(np.stack([xs, ys])))
                ratios.append(np.sqrt(eigen[1] / max(eigen[0], 1e-6)))
    assert len(ratios) > 30
    assert np.median(ratios) > 2.0


def test_ink_outlines_draws_black_lines_on_the_edges():
    out = luma(as_crop_of_1mp("ink_outlines", COFFEE))
    on_edge = cv2.dilate(edges(COFFEE).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    bright_flat = (luma(COFFEE) > 0.5) & (local_std(luma(COFFEE), 9) < 0.03)
    assert (out[on_edge] < 0.2).mean() > 3 * max((out[bright_flat] < 0.2).mean(), 0.01)
