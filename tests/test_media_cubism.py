"""Cubism as planes built from the form: facet sides along the photo's edges, each facet shaded by its tonal slope."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.filters import apply
from mixmedia.engine.marks.common import gaussian, luma


def as_float(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    return cv2.resize((image / 255.0).astype(np.float32), size, interpolation=cv2.INTER_AREA)


def sides(flat_facets: np.ndarray) -> np.ndarray:
    """Bool map of the pixels whose right or lower neighbour has another colour."""
    change = np.zeros(flat_facets.shape[:2], bool)
    change[:, :-1] |= (flat_facets[:, :-1] != flat_facets[:, 1:]).any(axis=2)
    change[:-1, :] |= (flat_facets[:-1, :] != flat_facets[1:, :]).any(axis=2)
    return change


def edges_on_a_side(photo: np.ndarray, flat_facets: np.ndarray) -> float:
    """Share of the photo's strongest edge pixels that lie within 2 px of a facet side."""
    grey = gaussian(luma(photo), 2.0)
    strength = np.hypot(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))
    strong = strength > np.percentile(strength, 95)
    distance = cv2.distanceTransform((~sides(flat_facets)).astype(np.uint8), cv2.DIST_L2, 3)
    return float((distance[strong] <= 2.0).mean())


@pytest.mark.parametrize("name", ["coffee", "astronaut", "rocket"])
def test_facet_sides_run_along_the_photo_s_edges_more_than_random_cells_do(name):
    photo = as_float(getattr(data, name)(), (360, 270))
    facets = apply("cubism", photo, {"tile": 24.0, "shading": 0.0, "seams": 0.0}, pixel_lengths=True)
    count = len(np.unique(facets.reshape(-1, 3), axis=0))
    cell = float(np.sqrt(photo.shape[0] * photo.shape[1] / count))  # random cells as many as the facets
    random_cells = apply("crystallize", photo, {"cell": cell}, pixel_lengths=True)
    ours, random = edges_on_a_side(photo, facets), edges_on_a_side(photo, random_cells)
    assert ours > 1.5 * random and ours > 0.7, f"{ours:.2f} of the strong edges on a facet side (random cells {random:.2f})"


def test_each_facet_is_a_plane_shaded_by_the_photo_s_tonal_slope():
    photo = as_float(data.chelsea(), (320, 240))
    flat = apply("cubism", photo, {"tile": 30.0, "shading": 0.0, "seams": 0.0}, pixel_lengths=True)
    shaded = apply("cubism", photo, {"tile": 30.0, "shading": 1.0, "seams": 0.0}, pixel_lengths=True)
    tone = gaussian(luma(photo), 3.0)
    error = lambda out: float(np.abs(luma(out) - tone).mean())  # noqa: E731
    assert error(shaded) < 0.8 * error(flat), "the shading does not follow the photo's tone"
    # Within a facet the tone changes linearly: its second differences vanish away from the sides (and the clipped).
    grey = luma(shaded).astype(np.float64)
    inside = ~cv2.dilate(sides(flat).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    inside &= cv2.erode(((shaded > 0.01) & (shaded < 0.99)).all(axis=2).astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    second = np.abs(grey[1:-1, 2:] - 2 * grey[1:-1, 1:-1] + grey[1:-1, :-2]) + np.abs(grey[2:, 1:-1] - 2 * grey[1:-1, 1:-1] + grey[:-2, 1:-1])
    assert second[inside[1:-1, 1:-1]].max() < 1e-4
