"""Contact sheets: every filter labelled, and a design gallery of real renders."""

import numpy as np
from skimage import data

from mixmedia.engine import filters
from mixmedia.nodes import Executor, standard_graph
from mixmedia.nodes.apps import gallery


def photo():
    return (data.astronaut()[::8, ::8] / 255.0).astype(np.float32)


def test_the_filter_sheet_has_one_cell_per_filter_plus_the_photo():
    rgb = photo()
    size = 48
    sheet = gallery.filter_sheet(rgb, long_side=size, columns=4)
    cells = len(filters.FILTERS) + 1
    rows = -(-cells // 4)
    assert sheet.shape == (rows * (size + gallery.LABEL_HEIGHT + 6) + 6, 4 * (size + 6) + 6, 3)
    first = sheet[6:6 + size, 6:6 + size]
    np.testing.assert_allclose(first, gallery.preview_size(rgb, size), atol=1e-6)
    strip = sheet[6 + size:6 + size + gallery.LABEL_HEIGHT, 6:6 + size]
    assert strip.min() < 0.5  # the label is written


def test_each_gallery_cell_is_a_real_render_of_its_combination():
    rgb = photo()
    combos = [("oil", "watercolor", "pencil"), ("none", "none", "ink_outlines")]
    sheet = gallery.combo_sheet(rgb, combos, long_side=48, columns=2)
    second = sheet[6:6 + 48, 6 + 54:6 + 54 + 48]
    small, graph = gallery.preview_size(rgb, 48), standard_graph(combos[1])
    # the photo's own marks shrunk with the thumbnail (their size floor would make them huge on 48 px)
    graph.nodes["paint2"].params.update(gallery.thumbnail_lengths("ink_outlines", small, rgb), pixel_lengths=True)
    expected = Executor().run(graph, small, preview=True).output
    np.testing.assert_allclose(second, expected, atol=1e-5)
    assert np.abs(sheet[6:54, 6:54] - second).mean() > 0.01
