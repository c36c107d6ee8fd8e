"""Pointillize as divisionism: dots that cover (the darks stay dark) and divide a colour into neighbouring hues."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.filters import apply
from mixmedia.engine.marks.common import gaussian


def as_float(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    return cv2.resize((image / 255.0).astype(np.float32), size, interpolation=cv2.INTER_AREA)


def lightness(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab)[..., 0]


def hue_spread(rgb: np.ndarray) -> float:
    """Circular standard deviation (degrees) of the CIELAB hue of the pixels."""
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab).reshape(-1, 3)
    angle = np.arctan2(lab[:, 2], lab[:, 1])
    resultant = np.hypot(np.cos(angle).mean(), np.sin(angle).mean())
    return float(np.degrees(np.sqrt(-2.0 * np.log(resultant))))


@pytest.mark.parametrize("name", ["coffee", "chelsea", "rocket"])
def test_the_darks_stay_dark_the_dots_leave_no_white_gaps(name):
    photo = as_float(getattr(data, name)(), (480, 320))
    out = apply("pointillize", photo)
    seen = lambda im: gaussian(lightness(im), 6.0)  # noqa: E731  (the dots mixed as at a distance)
    dark = seen(photo) < 35.0
    assert dark.mean() > 0.02
    assert abs(seen(out)[dark].mean() - seen(photo)[dark].mean()) < 3.0, "the darks are lightened"
    assert abs(seen(out).mean() - seen(photo).mean()) < 2.0


def test_the_dots_cover_the_canvas():
    grey = np.full((240, 240, 3), 0.2, np.float32)
    out = apply("pointillize", grey, {"ground": 1.0, "cell": 10.0}, pixel_lengths=True)
    assert (out.min(axis=2) > 0.6).mean() < 0.08, "white ground shows between the dots"


@pytest.mark.parametrize("colour", [(0.8, 0.45, 0.15), (0.2, 0.35, 0.7), (0.3, 0.55, 0.25)])
def test_a_flat_colour_is_divided_into_neighbouring_hues_that_mix_back_to_it(colour):
    flat = np.empty((240, 240, 3), np.float32)
    flat[:] = colour
    out = apply("pointillize", flat, {"cell": 10.0}, pixel_lengths=True)
    one_hue = apply("pointillize", flat, {"cell": 10.0, "division": 0.0}, pixel_lengths=True)
    assert hue_spread(out) > 12.0 and hue_spread(out) > 3 * hue_spread(one_hue), "one hue per dot"
    mixed = cv2.cvtColor(gaussian(out, 8.0), cv2.COLOR_RGB2Lab)[40:-40, 40:-40].reshape(-1, 3).mean(axis=0)
    target = cv2.cvtColor(flat[:1, :1], cv2.COLOR_RGB2Lab)[0, 0]
    assert np.linalg.norm(mixed - target) < 4.0, "the dots' optical mixture is not the colour"


def test_a_grey_region_gets_warm_and_cool_dots_and_black_gets_none():
    for level, least, most in ((0.6, 3.0, 20.0), (0.03, 0.0, 1.5)):
        grey = np.full((200, 200, 3), level, np.float32)
        lab = cv2.cvtColor(apply("pointillize", grey, {"cell": 10.0}, pixel_lengths=True), cv2.COLOR_RGB2Lab)
        chroma = np.hypot(lab[..., 1], lab[..., 2]).mean()
        assert least <= chroma <= most, f"grey {level}: mean chroma {chroma:.1f}"


def test_the_dots_are_round():
    photo = as_float(data.astronaut(), (256, 256))
    out = apply("pointillize", photo, {"cell": 16.0, "dot_size": 0.25, "ground": 1.0}, pixel_lengths=True)
    ground = (out > 0.999).all(axis=2)
    count, _, stats, _ = cv2.connectedComponentsWithStats((~ground).astype(np.uint8), connectivity=4)
    boxes = stats[1:]
    inside = (boxes[:, 0] > 0) & (boxes[:, 1] > 0) & (boxes[:, 0] + boxes[:, 2] < 256) & (boxes[:, 1] + boxes[:, 3] < 256)
    fill = boxes[inside, cv2.CC_STAT_AREA] / (boxes[inside, cv2.CC_STAT_WIDTH] * boxes[inside, cv2.CC_STAT_HEIGHT])
    assert count > 100, "many separate dots"
    # A digital disk this small fills a little less than π/4 of its box; a square 1, a diamond 1/2.
    assert 0.6 < np.median(fill) < 0.85, "the dots are round"
