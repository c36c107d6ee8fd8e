"""Accented edges as an artist draws them: continuous lines on the contours, nothing on the grain of a plain area."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage import data
from skimage.morphology import skeletonize

from mixmedia.engine.filters import apply
from mixmedia.engine.marks.common import luma


def as_float(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    return cv2.resize((image / 255.0).astype(np.float32), size, interpolation=cv2.INTER_AREA)


@pytest.mark.parametrize("name", ["chelsea", "coffee", "rocket"])
def test_the_accents_are_continuous_lines_not_sparkles(name):
    photo = as_float(getattr(data, name)(), (400, 300))
    out = apply("accented_edges", photo, {"width": 2.0, "smoothness": 1.0}, pixel_lengths=True)
    accent = (luma(out) - luma(photo)) > 0.15  # chalk: markedly lighter than the photo
    count, _, stats, _ = cv2.connectedComponentsWithStats(accent.astype(np.uint8), connectivity=8)
    sizes = stats[1:, cv2.CC_STAT_AREA]
    assert count > 10
    specks, lines = sizes[sizes < 10].sum() / sizes.sum(), sizes[sizes >= 40].sum() / sizes.sum()
    assert specks < 0.1 and lines > 0.7, f"{specks:.0%} of the chalk in sparkles under 10 px, {lines:.0%} in lines of 40 px or more"
    # A line about the width asked for (2 px), not a glow on both sides of the edge: area over skeleton length.
    faint = (luma(out) - luma(photo)) > 0.08
    thickness = faint.sum() / skeletonize(faint).sum()
    assert thickness < 3.6, f"the accents are {thickness:.1f} px thick"


def test_a_plain_grainy_area_gets_no_accents():
    rng = np.random.default_rng(2)
    wall = (0.5 + 0.03 * rng.standard_normal((200, 200, 1))).repeat(3, axis=2).astype(np.float32)
    wall[:, 100:] += 0.3  # one real edge down the middle
    out = apply("accented_edges", np.clip(wall, 0, 1), {"width": 2.0, "smoothness": 1.0}, pixel_lengths=True)
    change = np.abs(luma(out) - luma(np.clip(wall, 0, 1)))
    assert change[:, 96:104].mean() > 0.1, "the edge is not accented"
    assert np.percentile(change[:, 10:80], 99) < 0.02, "the grain of the plain area is accented"
