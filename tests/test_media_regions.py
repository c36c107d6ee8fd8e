"""The regions the media are painted in: the finest detail is a few areas (a face, a flag), not strips along edges."""

import cv2
import numpy as np
from skimage import data

from mixmedia import engine
from mixmedia.engine.segment.morphology import close_disk, open_disk
from mixmedia.engine.params import length_scale


def test_the_cascade_drops_slivers_narrower_than_the_disk():
    labels = np.zeros((100, 80), np.uint8)
    labels[10:50, 10:50] = 1  # a region 40 px across
    labels[80:83, 5:75] = 1  # a sliver 3 px wide along an edge, further off than the closing bridges
    closed = engine.close_levels(labels, 2, radius=4)
    assert (closed[15:45, 15:45] == 1).all()
    assert not closed[70:].any()


def test_the_top_level_bridges_gaps_the_lower_levels_do_not():
    blocks = np.zeros((60, 100), np.uint8)
    blocks[10:50, 10:44] = 1
    blocks[10:50, 56:90] = 1  # a 12 px gap: wider than a 4 px disk bridges, narrower than an 8 px one
    gap = (slice(20, 40), slice(46, 54))
    as_middle = engine.close_levels(blocks, 3, radius=4)  # level 1 of three: closed over the radius
    as_top = engine.close_levels(blocks * 2, 3, radius=4)  # level 2 of three, the top: over twice the radius
    assert (as_middle[gap] == 0).all()
    assert (as_top[gap] == 2).all()


def test_opening_keeps_what_is_wider_than_the_disk_and_regions_on_the_frame():
    mask = np.zeros((40, 40), bool)
    mask[:, :12] = True  # on the frame, 12 px wide
    mask[20, 20:38] = True  # a 1-px line
    opened = open_disk(mask, 3)
    np.testing.assert_array_equal(opened[:, :12], mask[:, :12])
    assert not opened[:, 14:].any()
    np.testing.assert_array_equal(open_disk(mask, 0), mask)


def test_the_finest_detail_of_a_portrait_is_a_few_regions_that_cover_the_face():
    """On the astronaut the paper's closing alone left the top level as 91 pieces, mostly strips along
    edges (painted in pencil they read as scratches), and 22 % of the face's centre."""
    rgb = (data.astronaut() / 255.0).astype(np.float32)
    radius = 12 * length_scale(rgb.shape)  # the Close node's default
    labels = engine.cluster(engine.detail_map(rgb), 3)
    top = engine.close_levels(labels, 3, radius) == 2
    paper_only = close_disk(labels >= 2, radius)  # the top level as the paper's cascade closes it
    pieces = cv2.connectedComponents(top.astype(np.uint8), connectivity=8)[0] - 1
    paper_pieces = cv2.connectedComponents(paper_only.astype(np.uint8), connectivity=8)[0] - 1
    face = (slice(102, 205), slice(205, 287))
    assert pieces <= 25 and pieces < paper_pieces / 3
    assert top[face].mean() > 1.4 * paper_only[face].mean() and top[face].mean() > 0.3
    assert (open_disk(top, radius) == top).mean() > 0.99  # no sliver left
