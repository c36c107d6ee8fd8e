"""The presets read as paint, not as a processed photo: where a medium paints, the photo's fine modelling is repainted."""

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia import nodes


def luma(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(rgb.astype(np.float32), cv2.COLOR_RGB2GRAY)


def modelling(rgb: np.ndarray) -> np.ndarray:
    """The value's detail between 1 and 4 px: pores, fur, the photo's soft shading, where a brush's dabs show."""
    grey = luma(rgb)
    return cv2.GaussianBlur(grey, (0, 0), 1.0) - cv2.GaussianBlur(grey, (0, 0), 4.0)


@pytest.mark.parametrize("name", ["astronaut", "coffee"])
def test_the_default_presets_oil_paints_brushwork_not_the_photo(name):
    """The middle level (oil paint) lays the form in brush dabs: its 1-4 px modelling follows the photo's by a
    correlation under 0.8 (0.906 on the astronaut and 0.861 on the coffee it was: the finest brush retraced the photo,
    and at full view the picture's centre read as a photo)."""
    rgb = (getattr(data, name)() / 255.0).astype(np.float32)
    result = nodes.run(nodes.load_preset("default"), rgb)
    levels = result.results["close"]["levels"].labels
    oil = cv2.erode((levels == 1).astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    assert oil.mean() > 0.1
    assert np.corrcoef(modelling(result.output)[oil], modelling(rgb)[oil])[0, 1] < 0.8


def test_the_portraits_ground_is_loosely_painted_around_the_sitter():
    """The portrait's lowest level (the backdrop and the clothes, in oil) is painted in broad dabs, as a painter keeps
    the ground loose around a likeness: its 1-4 px modelling follows the photo's by a correlation under 0.7 on the
    astronaut (0.818 it was: the backdrop retraced the photo, and at full view the picture read as one)."""
    rgb = (data.astronaut() / 255.0).astype(np.float32)
    result = nodes.run(nodes.load_preset("portrait"), rgb)
    ground = cv2.erode((result.results["close"]["levels"].labels == 0).astype(np.uint8), np.ones((9, 9), np.uint8))
    ground = ground.astype(bool)
    assert ground.mean() > 0.1
    assert np.corrcoef(modelling(result.output)[ground], modelling(rgb)[ground])[0, 1] < 0.7



def plain(grey: np.ndarray) -> np.ndarray:
    """Where a photo is plain (a clear sky, a blurred backdrop): its value varies by less than 0.02 within about 6 px."""
    mean = cv2.GaussianBlur(grey, (0, 0), 6.0)
    return np.sqrt(np.maximum(cv2.GaussianBlur(grey * grey, (0, 0), 6.0) - mean * mean, 0.0)) < 0.02


def fine_texture(grey: np.ndarray) -> np.ndarray:
    """The value's texture finer than about 3 px: the paper's grain, or grit."""
    return grey - cv2.GaussianBlur(grey, (0, 0), 3.0)


@pytest.mark.parametrize("name", ["rocket", "chelsea"])
def test_the_default_presets_ground_on_a_plain_sky_is_a_wash_not_grit(name):
    """The rocket's clear sky and the cat's blurred backdrop, in the watercolour ground: the paper's grain shows
    (more fine texture than the photo's), but under 3.5 times the photo's (7.2 and 5.0 times it was: seen whole, the
    sky and the backdrop read as grit)."""
    rgb = (getattr(data, name)() / 255.0).astype(np.float32)
    result = nodes.run(nodes.load_preset("default"), rgb)
    ground = cv2.erode((result.results["close"]["levels"].labels == 0).astype(np.uint8), np.ones((15, 15), np.uint8))
    grey = luma(rgb)
    where = plain(grey) & ground.astype(bool)
    assert where.mean() > 0.03
    ratio = fine_texture(luma(result.output))[where].std() / fine_texture(grey)[where].std()
    assert 1.2 < ratio < 3.5


@pytest.mark.parametrize("name, most", [("astronaut", 0.9), ("coffee", 0.83)])
def test_the_default_presets_pencil_draws_its_own_strokes_not_the_photos_detail(name, most):
    """The top level (coloured pencil: features, edges, fur) is drawn in strokes broad and long enough to read as drawn
    seen whole: its 1-4 px modelling follows the photo's by a correlation under 0.9 on the astronaut and 0.83 on the
    coffee (0.930 and 0.871 it was with strokes 3 px wide: finer than a full view shows, the hatching read as the
    photo's own fine detail)."""
    rgb = (getattr(data, name)() / 255.0).astype(np.float32)
    result = nodes.run(nodes.load_preset("default"), rgb)
    pencil = cv2.erode((result.results["close"]["levels"].labels == 2).astype(np.uint8), np.ones((9, 9), np.uint8))
    pencil = pencil.astype(bool)
    assert pencil.mean() > 0.1
    assert np.corrcoef(modelling(result.output)[pencil], modelling(rgb)[pencil])[0, 1] < most
