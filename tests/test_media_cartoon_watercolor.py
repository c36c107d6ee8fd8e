"""Cartoon and watercolour read as their media: flat tones and clean strokes; deep darks and kept detail."""

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.filters import apply
from mixmedia.engine.filters import cartoon as cartoon_module
from mixmedia.engine.marks.common import luma

BANDS = 4


def photo(name: str, width: int = 320) -> np.ndarray:
    image = getattr(data, name)()
    height = round(image.shape[0] * width / image.shape[1])
    return (cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA) / 255.0).astype(np.float32)


def crop_of_1mp(name: str, rgb: np.ndarray, values: dict | None = None) -> np.ndarray:
    """The filter with lengths in plain pixels: what a crop of a 1-MP photo gets."""
    return apply(name, rgb, values, pixel_lengths=True)


def small_islands(grey: np.ndarray, bands: int, area: int = 20) -> int:
    """Pieces of a tone band (``grey`` cut into ``bands`` equal ranges) smaller than ``area`` px."""
    band = np.clip(np.floor(grey * bands), 0, bands - 1).astype(np.uint8)
    count = 0
    for k in range(bands):
        _, _, stats, _ = cv2.connectedComponentsWithStats((band == k).astype(np.uint8), connectivity=8)
        count += int((stats[1:, cv2.CC_STAT_AREA] < area).sum())
    return count


def flat(grey: np.ndarray, slope: float = 0.002) -> float:
    """The fraction of pixels where ``grey`` changes by less than ``slope`` per px: flat paint, no shading."""
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3) / 8
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3) / 8
    return float((np.hypot(gx, gy) < slope).mean())


# --- cartoon --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["astronaut", "coffee", "chelsea"])
def test_cartoon_paints_flat_areas_not_photographic_shading(name):
    rgb = photo(name)
    painted = flat(luma(crop_of_1mp("cartoon", rgb)))
    assert painted > 0.35 and painted > 2.5 * flat(luma(rgb))  # the cartoon before this one: 0.25 on coffee, 0.28 on chelsea


@pytest.mark.parametrize("name", ["astronaut", "coffee", "chelsea"])
def test_cartoon_has_no_tiny_jagged_bands(name):
    rgb = photo(name)
    grey = luma(crop_of_1mp("cartoon", rgb, {"bands": BANDS}))
    assert small_islands(grey, BANDS) < 0.1 * small_islands(luma(rgb), BANDS)


def marks(ink: np.ndarray) -> np.ndarray:
    """The spans (bounding-box diagonals) of the 8-connected marks that visibly darken: ink over a quarter."""
    _, _, stats, _ = cv2.connectedComponentsWithStats((ink > 0.25).astype(np.uint8), connectivity=8)
    return np.hypot(stats[1:, cv2.CC_STAT_WIDTH], stats[1:, cv2.CC_STAT_HEIGHT])


@pytest.mark.parametrize("name", ["chelsea", "coffee", "astronaut"])
def test_cartoon_outlines_are_strokes_not_dots(name):
    grey = luma(cartoon_module.abstraction(photo(name), 6.0, 0.15))  # the cat's fur: the speckle test
    min_line = 14.0
    spans = marks(cartoon_module.outlines(grey, 2.4, 0.006, min_line))
    assert len(spans) >= 10 and spans.min() >= min_line
    assert (marks(cartoon_module.outlines(grey, 2.4, 0.006, 0.0)) < min_line).sum() >= 5  # there were dots to drop


def test_cartoon_outlines_are_bold():
    rgb = photo("coffee")
    ink = cartoon_module.outlines(luma(cartoon_module.abstraction(rgb, 6.0, 0.15)), 2.4, 0.006, 14.0) > 0.5
    half_width = cv2.distanceTransform(ink.astype(np.uint8), cv2.DIST_L2, 5)
    skeleton_ridge = half_width[(half_width >= cv2.dilate(half_width, np.ones((3, 3), np.uint8))) & ink]
    assert np.median(skeleton_ridge) >= 1.4  # lines about 3 px wide or more at 1 MP, not hairlines


# --- watercolour ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["astronaut", "coffee", "chelsea"])
def test_watercolor_darks_stay_deep_while_the_lights_show_the_paper(name):
    rgb = photo(name)
    grey, out = luma(rgb), luma(crop_of_1mp("watercolor", rgb))
    dark, light = grey <= np.quantile(grey, 0.05), grey > 0.6
    assert out[dark].mean() < grey[dark].mean() + 0.05  # the old uniform lift made every dark ≥ 0.2: muddy grey
    assert out[light].mean() > grey[light].mean()  # transparency: the paper still lightens the light washes


def whisker(colour) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 1-px anti-aliased line on a mid-tone, slightly mottled ground; the line's pixels, and the ground beside it."""
    rng = np.random.default_rng(0)
    rgb = np.full((200, 200, 3), (0.6, 0.5, 0.4), np.float32)
    rgb += cv2.GaussianBlur(rng.normal(0, 0.05, (200, 200)).astype(np.float32), (0, 0), 1.5)[..., None]
    cv2.line(rgb, (20, 40), (180, 160), colour, 1, cv2.LINE_AA)
    line = np.zeros((200, 200), np.uint8)
    cv2.line(line, (20, 40), (180, 160), 1, 1)
    beside = cv2.dilate(line, np.ones((15, 15), np.uint8)) & ~cv2.dilate(line, np.ones((7, 7), np.uint8))
    return np.clip(rgb, 0, 1), line > 0, beside > 0


@pytest.mark.parametrize("colour", [(0.95, 0.92, 0.88), (0.35, 0.3, 0.25)])
def test_watercolor_keeps_fine_detail_when_the_detail_level_asks_for_it(colour):
    rgb, line, beside = whisker(colour)

    def contrast(image):
        grey = luma(image)
        return float(np.median(grey[line]) - np.median(grey[beside]))

    kept = {detail: contrast(crop_of_1mp("watercolor", rgb, {"detail": detail})) / contrast(rgb) for detail in (0.0, 0.7)}
    assert kept[0.7] > 0.6 and kept[0.7] > kept[0.0] + 0.25  # broad washes alone lose it, or (light lines) even invert it


def test_cartoon_outlines_look_the_same_at_any_size():
    """Lengths scale with the image, and so must the lines: as much ink at 16× the pixels, not less."""
    from mixmedia.engine.params import length_scale

    def ink_share(width):
        rgb = photo("astronaut", width)
        scale = length_scale(rgb.shape)
        grey = luma(cartoon_module.abstraction(rgb, 2.5 * 2.4 * scale, 0.15))
        return float((cartoon_module.outlines(grey, 2.4 * scale, 0.006, 14.0 * scale) > 0.5).mean())

    small, large = ink_share(256), ink_share(1024)
    assert small > 0.02 and abs(large - small) < 0.15 * small  # a slope that shrank with the scale lost a third


def test_watercolor_grain_does_not_speckle_the_darks():
    """A dark wash fills the paper's tooth: its grain, relative to its value, stays within twice a light
    wash's (it was 2.8 times, light speckle on a dark backdrop)."""

    def relative_grain(value):
        grey = luma(crop_of_1mp("watercolor", np.full((256, 256, 3), value, np.float32)))
        return float(grey.std() / grey.mean())

    assert relative_grain(0.08) < 2.0 * relative_grain(0.6)


def plain(grey: np.ndarray) -> np.ndarray:
    """Where a photo is plain: its value varies by less than 0.02 within about 6 px."""
    mean = cv2.GaussianBlur(grey, (0, 0), 6.0)
    return np.sqrt(np.maximum(cv2.GaussianBlur(grey * grey, (0, 0), 6.0) - mean * mean, 0.0)) < 0.02


def fine_texture(grey: np.ndarray) -> np.ndarray:
    """Energy finer than about 3 px: pixel speckle, not the paper's grain or the washes."""
    return (grey - cv2.GaussianBlur(grey, (0, 0), 1.5)) ** 2


def test_watercolor_granulation_on_a_plain_background_is_not_pixel_speckle():
    """Chelsea's blurred backdrop: the paper's grain adds texture there, but not many times the photo's own
    fine texture (29 times it was, a photo plus noise)."""
    rgb = photo("chelsea", 451)
    grey = luma(rgb)
    backdrop = plain(grey)
    assert backdrop.mean() > 0.03
    ratio = fine_texture(luma(crop_of_1mp("watercolor", rgb)))[backdrop].mean() / fine_texture(grey)[backdrop].mean()
    assert ratio < 8.0


def test_watercolor_lays_smooth_shading_as_a_few_flat_washes():
    """A ball's smooth shading: the washes gather its values into a few flat glazes (the photo's own modelling does
    not survive), so a few values hold much more of it than in the photo."""
    yy, xx = np.mgrid[:200, :200]
    radius = np.hypot(yy - 100, xx - 100) / 90
    shade = (np.clip(1 - radius, 0, 1) * 0.6 + 0.2).astype(np.float32)
    ball = np.stack([shade, 0.8 * shade, 0.6 * shade], axis=-1)
    inside = radius < 0.8

    def held_by_six_values(grey):
        counts = np.histogram(grey[inside], bins=50, range=(0.0, 1.0))[0]
        return np.sort(counts)[-6:].sum() / inside.sum()

    painted = luma(crop_of_1mp("watercolor", ball, {"granulation": 0.0, "turbulence": 0.0}))
    assert held_by_six_values(painted) > held_by_six_values(luma(ball)) + 0.12  # 0.49 in the photo, 0.49 before


def test_watercolor_leaves_the_highlights_as_bare_paper():
    """A light wall is left unpainted: near paper white, not a grey wash speckled with grain."""
    light = np.full((160, 160, 3), (0.93, 0.92, 0.9), np.float32)
    out = luma(crop_of_1mp("watercolor", light))
    assert (out > 0.95).mean() > 0.9


def test_watercolor_lays_a_graded_sky_as_one_wash_without_rings():
    """A sky's slow gradient is one graded wash: no glaze steps (rings across the sky) in it."""
    ramp = np.linspace(0.2, 0.45, 320, dtype=np.float32)
    sky = np.stack([0.6 * ramp, 0.8 * ramp, 1.3 * ramp], axis=-1)[:, None, :].repeat(160, axis=1)
    profile = luma(crop_of_1mp("watercolor", sky, {"granulation": 0.0, "turbulence": 0.0}))[20:-20].mean(axis=1)
    steps = np.abs(np.diff(cv2.GaussianBlur(profile[:, None], (1, 0), 2.0)[:, 0]))
    assert steps.max() < 4 * (ramp[1] - ramp[0])
    assert profile[-1] - profile[0] > 0.15  # and the sky still grades from dark to light
