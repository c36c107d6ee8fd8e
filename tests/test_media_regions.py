"""The regions the media are painted in: the finest detail is a few areas (a face, a flag), not strips along edges."""

import cv2
import numpy as np
import pytest
from skimage import data

import mixmedia.engine.segment.morphology  # noqa: F401  (engine.segment.morphology.merge_islands)
from mixmedia import engine, nodes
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


def closed_levels(preset: str, rgb: np.ndarray, **close):
    """The Close node's level map of ``preset`` on ``rgb`` (``close``: its parameters), running only what it needs."""
    graph = nodes.load_preset(preset)
    graph.nodes["close"].params.update(close)
    graph.nodes["output"].inputs["image"] = ("photo", "image")  # the Output reads the photo: nothing else is painted
    return nodes.Executor().run(graph, rgb, targets=["close"]).results["close"]["levels"]


def small_pieces(labels: np.ndarray, fraction: float, outside: np.ndarray | None = None) -> int:
    """How many 8-connected pieces of one level (outside ``outside``) cover less than ``fraction`` of the map."""
    count = 0
    for level in np.unique(labels):
        region = (labels == level) & (True if outside is None else ~outside)
        areas = cv2.connectedComponentsWithStats(region.astype(np.uint8), connectivity=8)[2][1:, cv2.CC_STAT_AREA]
        count += int((areas < fraction * labels.size).sum())
    return count


def test_islands_take_the_level_around_them_and_the_face_keeps_its_own():
    labels = np.zeros((120, 120), np.uint8)
    labels[20:100, 20:100] = 1
    labels[50:56, 50:56] = 2  # a spot of the top level inside level 1
    labels[30:34, 30:34] = 0  # a hole of the ground inside it
    labels[0:3, 60:66] = 1  # a crumb on the frame, inside level 0
    keep = np.zeros_like(labels, bool)
    keep[70:90, 70:90] = True
    labels[keep] = 3  # a face inside level 1, smaller than the limit
    labels[78:82, 91:94] = 0  # a crumb between the face and level 1
    merged = engine.segment.morphology.merge_islands(labels, 200, keep=keep)
    expected = np.zeros_like(labels)
    expected[20:100, 20:100] = 1
    expected[keep] = 3
    np.testing.assert_array_equal(merged, expected)
    np.testing.assert_array_equal(engine.segment.morphology.merge_islands(labels, 0), labels)
    islands_and_ring = labels.copy()
    islands_and_ring[45:61, 45:61], islands_and_ring[50:56, 50:56] = 2, 0  # a ring of 2 around a spot of 0, both small
    assert (engine.segment.morphology.merge_islands(islands_and_ring, 300)[44:62, 44:62] == 1).all()


@pytest.mark.parametrize("name", ["coffee", "chelsea", "immunohistochemistry", "astronaut"])
def test_the_default_preset_leaves_no_piece_too_small_to_paint(name):
    """The paper's cascade leaves 14–29 pieces under 0.2 % of these photos: spots of one medium inside another."""
    rgb = (getattr(data, name)() / 255.0).astype(np.float32)
    levels = closed_levels("default", rgb)
    unmerged = closed_levels("default", rgb, min_area=0.0).labels
    assert small_pieces(unmerged, 0.002) >= 5  # the photo does make islands
    assert small_pieces(levels.labels, 0.002) == 0
    min_area = {p.name: p.default for p in nodes.NODE_TYPES["close"].params}["min_area"]
    changed = levels.labels != unmerged
    assert changed.any() and not (changed & ~in_small_pieces(unmerged, min_area)).any()  # only the small pieces moved


def in_small_pieces(labels: np.ndarray, fraction: float) -> np.ndarray:
    """The pixels of 4-connected pieces of one level that cover less than ``fraction`` of the map."""
    out = np.zeros(labels.shape, bool)
    for level in np.unique(labels):
        _, pieces, stats, _ = cv2.connectedComponentsWithStats((labels == level).astype(np.uint8), connectivity=4)
        out |= np.isin(pieces, np.flatnonzero(stats[:, cv2.CC_STAT_AREA] < fraction * labels.size)) & (labels == level)
    return out


def test_the_portrait_merges_islands_outside_the_face_only():
    rgb = (data.astronaut() / 255.0).astype(np.float32)
    levels = closed_levels("portrait", rgb)
    face = levels.labels >= levels.face_level
    assert face.mean() > 0.02 and small_pieces(levels.labels, 0.002, outside=face) == 0
    graph = nodes.load_preset("portrait")
    assert {p.name: p.default for p in nodes.NODE_TYPES["close"].params}["min_area"] >= 0.002
    assert "min_area" not in graph.nodes["close"].params  # the preset takes the declared default
