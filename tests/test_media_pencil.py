"""Coloured pencil and pencil sketch read as their medium: value kept, hue kept, strokes along the form, with ends.

Images are synthetic where a property needs a known answer (a ramp's isophotes, a navy patch) and
filters run with their lengths in plain pixels, as on a crop of a 1-MP photo.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np
import pytest
from skimage import data
from sklearn.datasets import load_sample_image

from mixmedia.engine.filters import apply
from mixmedia.engine.marks.common import luma
from mixmedia.engine.marks.flow import edge_tangent_flow, hann_weights, line_integral_convolution

PENCILS = ["pencil", "pencil_sketch"]
#: Strokes only: no contours, no rubbed tone, one hatch layer.
STROKES_ONLY = {"outline": 0.0, "smudge": 0.0, "layers": 1}


def draw(name: str, rgb: np.ndarray, values: dict | None = None) -> np.ndarray:
    return apply(name, rgb, values, pixel_lengths=True)


def flat(colour, shape=(160, 160)) -> np.ndarray:
    return np.broadcast_to(np.asarray(colour, dtype=np.float32), (*shape, 3)).copy()


def halves(left, right, shape=(160, 240)) -> np.ndarray:
    image = flat(left, shape)
    image[:, shape[1] // 2 :] = right
    return image


def gradient_orientation(grey: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Angle in [0, π) of the dominant gradient (x right, y down) from the structure tensor, and its coherence."""
    gx, gy = cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1)
    jxx, jyy, jxy = (cv2.GaussianBlur(g, (0, 0), sigma) for g in (gx * gx, gy * gy, gx * gy))
    angle = 0.5 * np.arctan2(2 * jxy, jxx - jyy) % np.pi
    coherence = np.sqrt((jxx - jyy) ** 2 + 4 * jxy**2) / (jxx + jyy + 1e-9)
    return angle, coherence


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Difference of two orientations (mod π), in degrees in [0, 90]."""
    d = np.abs(a - b) % np.pi
    return np.rad2deg(np.minimum(d, np.pi - d))


@pytest.mark.parametrize("name", PENCILS)
def test_same_seed_same_drawing_another_seed_another(name):
    photo = (cv2.resize(data.chelsea(), (240, 160), interpolation=cv2.INTER_AREA) / 255.0).astype(np.float32)
    first = draw(name, photo)
    np.testing.assert_array_equal(first, draw(name, photo))
    assert np.abs(first - draw(name, photo, {"seed": 7})).mean() > 0.01
    assert first.shape == photo.shape and first.dtype == np.float32
    assert first.min() >= 0.0 and first.max() <= 1.0


@pytest.mark.parametrize("name", PENCILS)
def test_bit_identical_run_after_run_and_with_two_drawings_racing(name):
    # cv2.magnitude once made the contours differ by an ulp from run to run (its result depended on
    # where the arrays lay in memory); the 128-px astronaut is where that was seen
    photo = (data.astronaut()[::4, ::4] / 255.0).astype(np.float32)
    first = draw(name, photo)
    for _ in range(4):
        np.testing.assert_array_equal(draw(name, photo), first)
    with ThreadPoolExecutor(2) as pool:
        for raced in pool.map(lambda _: draw(name, photo), range(6)):
            np.testing.assert_array_equal(raced, first)


@pytest.mark.parametrize("name", PENCILS)
def test_dark_stays_dark_and_light_stays_paper(name):
    navy, light = (0.08, 0.1, 0.28), (0.93, 0.93, 0.92)
    out = luma(draw(name, halves(navy, light)))
    dark_side, light_side = out[:, 20:100], out[:, 140:220]
    assert dark_side.mean() < 0.3  # a navy jacket or a night sky is drawn dark, not white
    assert light_side.mean() > 0.88
    assert (light_side > 0.85).mean() > 0.8  # mostly bare paper


def test_a_photos_darkest_fifth_stays_darker_than_its_lightest():
    photo = (cv2.resize(data.rocket(), (320, 213), interpolation=cv2.INTER_AREA) / 255.0).astype(np.float32)
    grey = luma(photo)
    dark, light = grey < np.quantile(grey, 0.2), grey > np.quantile(grey, 0.8)
    for name in PENCILS:
        out = luma(draw(name, photo))
        assert out[dark].mean() < grey[dark].mean() + 0.15  # the night sky is drawn as dark as it is
        assert out[light].mean() - out[dark].mean() > 0.7 * (grey[light].mean() - grey[dark].mean())


def hue(rgb) -> float:
    r, g, b = rgb
    return float(np.rad2deg(np.arctan2(np.sqrt(3) * (g - b), 2 * r - g - b)) % 360)


@pytest.mark.parametrize("colour", [(0.85, 0.4, 0.15), (0.2, 0.55, 0.25), (0.15, 0.25, 0.6), (0.6, 0.2, 0.5)])
def test_coloured_pencil_keeps_the_hue(colour):
    out = draw("pencil", flat(colour)).reshape(-1, 3).mean(axis=0)
    difference = abs(hue(out) - hue(colour))
    assert min(difference, 360 - difference) < 15
    assert out.max() - out.min() > 0.4 * (max(colour) - min(colour))  # the colour is not washed out


def test_pencil_sketch_is_graphite_unless_asked_for_colour():
    orange = flat((0.85, 0.45, 0.2))
    grey = draw("pencil_sketch", orange)
    assert np.abs(grey - grey.mean(axis=2, keepdims=True)).max() < 0.04
    tinted = draw("pencil_sketch", orange, {"colour": 1.0}).reshape(-1, 3).mean(axis=0)
    assert tinted[0] - tinted[2] > 0.2


def radial_ramp(size: int = 256) -> np.ndarray:
    """Grey rising with the distance from the centre: its isophotes are circles."""
    y, x = np.mgrid[:size, :size].astype(np.float32) - size / 2
    grey = 0.45 + 0.35 * np.hypot(x, y) / (size / np.sqrt(2))
    return np.repeat(grey[..., None], 3, axis=2).astype(np.float32)  # numpy 2 keeps np.sqrt's float64


@pytest.mark.parametrize("name", PENCILS)
def test_hatching_runs_along_the_isophotes_of_a_radial_ramp(name):
    size = 256
    out = luma(draw(name, radial_ramp(size), {**STROKES_ONLY, "jitter": 0.0}))
    across, coherence = gradient_orientation(out, 6.0)  # the drawing's gradient runs across its strokes
    y, x = np.mgrid[:size, :size].astype(np.float32) - size / 2
    radial = np.arctan2(y, x) % np.pi  # across the circles
    ring = (np.hypot(x, y) > 30) & (np.hypot(x, y) < 100) & (coherence > 0.3)
    assert ring.mean() > 0.3  # the hatching has a clear direction over most of the ring
    assert np.median(angle_between(across, radial)[ring]) < 15


def test_hatching_direction_follows_a_vertical_edge_and_not_a_fixed_screen():
    ramp = np.tile(np.linspace(0.45, 0.75, 200, dtype=np.float32), (200, 1))  # isophotes are vertical
    turned = np.ascontiguousarray(ramp.T)  # isophotes are horizontal
    for image, expected in ((ramp, 0.0), (turned, np.pi / 2)):
        out = luma(draw("pencil", np.repeat(image[..., None], 3, axis=2), {**STROKES_ONLY, "jitter": 0.0}))
        across, coherence = gradient_orientation(out, 8.0)
        inner = (slice(30, -30), slice(30, -30))
        assert np.median(angle_between(across[inner], np.float32(expected))) < 15


def test_light_tones_are_hatched_one_way_and_only_dark_tones_cross_hatched():
    # a light cheek takes one light layer along the form; cross-hatching is for shadows
    def coherence_of(value):
        out = luma(draw("pencil", flat((value, value, value), (200, 200)), {"outline": 0.0, "smudge": 0.0, "jitter": 0.0}))
        return np.median(gradient_orientation(out, 6.0)[1][30:-30, 30:-30])

    assert coherence_of(0.7) > 0.4  # one direction of strokes
    assert coherence_of(0.6) > 0.4
    assert coherence_of(0.3) < 0.3  # several directions cross


def test_no_dark_strokes_across_a_light_cheek():
    # the default preset's pencil once drew brown cross-hatching over the astronaut's cheeks
    photo = (cv2.resize(data.astronaut(), (1000, 1000), interpolation=cv2.INTER_AREA)[150:390, 330:570] / 255.0).astype(np.float32)
    grey = luma(photo)
    smooth = cv2.GaussianBlur(grey, (0, 0), 4.0)
    spread = np.sqrt(np.maximum(cv2.GaussianBlur(grey * grey, (0, 0), 4.0) - smooth**2, 0.0))
    skin = (smooth > 0.5) & (spread < 0.06) & (photo[..., 0] > photo[..., 2] + 0.05)
    assert skin.mean() > 0.15
    out = luma(draw("pencil", photo))
    assert (out < smooth - 0.15)[skin].mean() < 0.008  # was 1.2-2.2 %, strokes far darker than the skin
    assert abs(out[skin].mean() - grey[skin].mean()) < 0.06  # the skin's value is kept


@pytest.mark.parametrize(("name", "least"), [("pencil", 0.77), ("pencil_sketch", 0.83)])
def test_the_photos_detail_shows_through_dark_hatching(name, least):
    # china.jpg's pagoda: windows and brackets in dark wood, once buried under dense cross-hatching
    photo = (load_sample_image("china.jpg")[40:260, 100:340] / 255.0).astype(np.float32)
    grey = luma(photo)

    def detail(image):  # structure a few px across, finer than the tone, coarser than a stroke's grain
        return cv2.GaussianBlur(image, (0, 0), 1.5) - cv2.GaussianBlur(image, (0, 0), 6.0)

    dark = cv2.GaussianBlur(grey, (0, 0), 4.0) < 0.35
    assert dark.mean() > 0.3
    out = luma(draw(name, photo))
    assert np.corrcoef(detail(out)[dark], detail(grey)[dark])[0, 1] > least  # was 0.74 and 0.79
    assert out[dark].mean() < grey[dark].mean() + 0.1  # and the wood stays dark


def test_strokes_have_ends_and_a_length_near_the_declared_one():
    length = 30.0
    out = luma(draw("pencil_sketch", flat((0.7, 0.7, 0.7), (240, 240)), {**STROKES_ONLY, "stroke_length": length, "grain": 0.0}))
    marked = (out < 0.85).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(marked, connectivity=8)
    sizes = np.hypot(stats[1:, cv2.CC_STAT_WIDTH], stats[1:, cv2.CC_STAT_HEIGHT])
    inside = (stats[1:, cv2.CC_STAT_LEFT] > 0) & (stats[1:, cv2.CC_STAT_TOP] > 0)
    inside &= stats[1:, cv2.CC_STAT_LEFT] + stats[1:, cv2.CC_STAT_WIDTH] < 240
    inside &= stats[1:, cv2.CC_STAT_TOP] + stats[1:, cv2.CC_STAT_HEIGHT] < 240
    strokes = sizes[inside & (stats[1:, cv2.CC_STAT_AREA] > 10)]
    assert len(strokes) > 20  # separate strokes, not one screen over the whole patch
    assert 0.4 * length < np.median(strokes) < 2.5 * length
    assert marked.mean() < 0.6  # a light tone leaves paper between them


def test_the_pencil_catches_the_papers_tooth():
    grey = flat((0.5, 0.5, 0.5))
    smooth, toothed = (luma(draw("pencil_sketch", grey, {"grain": g, "smudge": 0.0})) for g in (0.0, 0.8))
    core = smooth < np.quantile(smooth, 0.15)  # the middles of strokes (the same strokes: same seed)
    assert toothed[core].std() > 1.5 * smooth[core].std()  # broken up by the paper's grain
    assert toothed[core].mean() > smooth[core].mean() + 0.05  # a pencil skips the tooth's valleys


def test_line_integral_convolution_smooths_along_the_flow_only():
    rng = np.random.default_rng(0)
    noise = rng.random((120, 120), dtype=np.float32)
    ramp = np.tile(np.linspace(0.0, 1.0, 120, dtype=np.float32), (120, 1))  # edges are vertical: the flow runs down
    flow = edge_tangent_flow(ramp, 4.0)
    assert np.median(np.abs(flow.ty)) > 0.99
    smeared = line_integral_convolution(noise, flow, hann_weights(21))
    inner = smeared[20:-20, 20:-20]
    down = np.corrcoef(inner[:-4].ravel(), inner[4:].ravel())[0, 1]
    across = np.corrcoef(inner[:, :-4].ravel(), inner[:, 4:].ravel())[0, 1]
    assert down > 0.6 and across < 0.1


@pytest.mark.parametrize("name", PENCILS)
@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (5, 1)])
def test_draws_images_a_pixel_wide(name, shape):
    photo = np.random.default_rng(0).random((*shape, 3), dtype=np.float32)
    out = draw(name, photo, {"stroke_width": 20.0, "outline_width": 20.0})
    assert out.shape == photo.shape and np.isfinite(out).all()


def orientation_coherence(grey: np.ndarray, sigma: float = 6.0) -> np.ndarray:
    return gradient_orientation(grey, sigma)[1]


def test_a_blurred_backdrop_is_hatched_in_even_parallel_strokes_not_tangles():
    """Chelsea's out-of-focus backdrop has no form: the hatching there runs one way (it followed the blur's noise in
    tangled, crossing swirls: a coherence of 0.57)."""
    photo = (data.chelsea() / 255.0).astype(np.float32)
    grey = luma(photo)
    mean = cv2.GaussianBlur(grey, (0, 0), 6.0)
    backdrop = np.sqrt(np.maximum(cv2.GaussianBlur(grey * grey, (0, 0), 6.0) - mean * mean, 0.0)) < 0.02  # plain
    assert backdrop.mean() > 0.03
    out = luma(draw("pencil", photo))
    assert np.median(orientation_coherence(out)[backdrop]) > 0.66


def test_hatching_on_a_noisy_plain_wall_runs_one_way():
    rng = np.random.default_rng(0)
    wall = flat((0.62, 0.55, 0.5), (200, 200)) + cv2.GaussianBlur(rng.normal(0, 0.02, (200, 200)).astype(np.float32), (0, 0), 1.5)[..., None]
    out = luma(draw("pencil", wall, {"outline": 0.0}))
    assert np.median(orientation_coherence(out)[30:-30, 30:-30]) > 0.7  # 0.64 when the noise steered it


@pytest.mark.parametrize("colour", [(0.55, 0.18, 0.12), (0.35, 0.08, 0.06), (0.1, 0.12, 0.3)])
def test_coloured_pencil_darks_are_coloured_not_near_black(colour):
    """The darkest marks on a brick red, a dark red, a navy keep its chroma and are as dark as the pencil, no darker
    (crossed strokes multiplied to a near-black ballpoint: a dark red's darkest marks at 0.54 of its value)."""
    photo = flat(colour)
    out = draw("pencil", photo, {"outline": 0.0})
    grey = luma(out)
    darkest = grey < np.quantile(grey, 0.1)
    chroma = out.max(axis=-1) - out.min(axis=-1)
    assert chroma[darkest].mean() > 0.9 * (max(colour) - min(colour))  # a brick red's was 0.78 of it
    assert grey[darkest].mean() > 0.65 * luma(photo).mean()


def test_no_dark_halo_past_a_dark_figures_edge_on_a_light_backdrop():
    """The strokes of a dark figure stop at its edge: the paper just past it is as light as the backdrop farther off
    (the figure's crossing strokes ran on past it by half their length, a dark rim)."""
    rng = np.random.default_rng(0)
    noise = cv2.GaussianBlur(rng.normal(0, 0.03, (240, 300)).astype(np.float32), (0, 0), 4.0)
    photo = flat((0.7, 0.7, 0.7), (240, 300)) + noise[..., None]
    photo[40:200, 40:140] = (0.15, 0.12, 0.1)
    out = luma(draw("pencil", photo, {"outline": 0.0}))
    rim, backdrop = out[50:190, 140:146].mean(), out[50:190, 220:290].mean()
    assert rim > backdrop - 0.015
