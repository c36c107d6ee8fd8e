"""Value propagate in round, irregular blotches, not the square blocks that repeated 3×3 steps give."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.filters import apply
from mixmedia.engine.marks.common import luma


def as_float(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    return cv2.resize((image / 255.0).astype(np.float32), size, interpolation=cv2.INTER_AREA)


def axis_share_of_new_edges(photo: np.ndarray, out: np.ndarray) -> float:
    """Of the edges the filter made (strong in ``out``, weak in the photo), the share running within 11.25° of the
    image axes: a quarter for outlines of any direction, nearly all for square blocks."""
    def gradient(image):
        grey = luma(image)
        return cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1)

    gx, gy = gradient(out)
    px, py = gradient(photo)
    strength, before = np.hypot(gx, gy), np.hypot(px, py)
    new = (strength > 0.15) & (strength > 3.0 * before)
    angle = np.degrees(np.arctan2(gy[new], gx[new])) % 90.0
    return float((np.minimum(angle, 90.0 - angle) < 11.25).mean())


def repeated_gegl_steps(photo: np.ndarray, steps: int, mode: str) -> np.ndarray:
    """GEGL's 3×3 value propagation (radius 1) repeated: the square blocks of the plain method."""
    for _ in range(steps):
        photo = apply("value_propagate", photo, {"radius": 1, "mode": mode}, pixel_lengths=True)
    return photo


@pytest.mark.parametrize("name, mode", [("coffee", "white"), ("chelsea", "white"), ("astronaut", "white"),
                                        ("immunohistochemistry", "black"), ("rocket", "black"), ("rocket", "white")])
def test_the_blotches_have_no_square_blocks(name, mode):
    photo = as_float(getattr(data, name)(), (360, 240))
    out = apply("value_propagate", photo, {"radius": 6, "mode": mode}, pixel_lengths=True)
    assert np.abs(out - photo).mean() > 0.01, "nothing spread"
    share, blocks = axis_share_of_new_edges(photo, out), axis_share_of_new_edges(photo, repeated_gegl_steps(photo, 6, mode))
    assert share < 0.8 * blocks, f"{share:.0%} of the new edges run along the axes (repeated 3×3 steps: {blocks:.0%})"
    if name != "rocket":  # the rocket's towers are upright: the edges they spread run along the axes anyway
        assert share < 0.4, f"{share:.0%} of the new edges run along the axes: blocks"


def test_white_spreads_the_brightest_values_over_irregular_reaches():
    photo = as_float(data.coffee(), (360, 240))
    out = apply("value_propagate", photo, {"radius": 6}, pixel_lengths=True)
    energy = lambda im: (im * im).sum(axis=2)  # noqa: E731
    assert (energy(out) >= energy(photo) - 1e-4).all(), "a pixel took a darker value than its own"
    # One bright pixel on black spreads into a blotch no bigger than the radius allows and no smaller than half.
    dot = np.zeros((61, 61, 3), np.float32)
    dot[30, 30] = 1.0
    blotch = apply("value_propagate", dot, {"radius": 8}, pixel_lengths=True)[..., 0] > 0.5
    ys, xs = np.nonzero(blotch)
    reach = np.hypot(ys - 30, xs - 30).max()
    assert 4.0 <= reach <= 8.0 * 1.09 + 0.5  # an octagon's corner lies 8 % beyond the radius
