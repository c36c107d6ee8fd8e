"""Bounded memory: one-shot renders in depth-first order, per-pixel stages in bands under a memory budget (engine.tiles)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia import engine, nodes
from mixmedia.engine import poisson
from mixmedia.engine.runtime import tiles
from mixmedia.engine.color import color_mix
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.poisson.scratch import SCRATCH
from mixmedia.nodes import overlap
from mixmedia.nodes.executor import depth_first_order


@pytest.fixture(scope="module")
def photo():
    """The astronaut at 384×384: the default render takes a few seconds."""
    rgb = (data.astronaut() / 255.0).astype(np.float32)
    return cv2.resize(rgb, (384, 384), interpolation=cv2.INTER_AREA)


def test_sizes_are_read_like_2GB():
    assert tiles.parse_memory("2GB") == 2 * 2**30
    assert tiles.parse_memory("512 mb") == 512 * 2**20
    assert tiles.parse_memory("1.5G") == int(1.5 * 2**30)
    for bad in ("lots", "-1GB", "0", "2 PB"):
        with pytest.raises(MixmediaError, match="max memory"):
            tiles.parse_memory(bad)


def test_the_default_budget_is_a_share_of_the_machine_and_a_block_can_set_its_own():
    import os

    physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    assert tiles.current_budget() == int(tiles.DEFAULT_SHARE * physical) < physical
    with tiles.memory_budget(2**30):
        assert tiles.current_budget() == 2**30
        with tiles.memory_budget(None):
            assert tiles.current_budget() == tiles.default_budget()
    assert tiles.current_budget() == tiles.default_budget()


def test_the_band_height_follows_the_budget():
    shape = (10_000, 4_000, 3)
    with tiles.memory_budget(2**40):
        assert tiles.band_height(shape, 72, 0) == 10_000  # fits: the image runs whole
    with tiles.memory_budget(2**30):
        rows = tiles.band_height(shape, 72, 16)
        assert rows < 10_000 and (rows + 32) * 4_000 * 72 <= tiles.BAND_SHARE * 2**30
    with tiles.memory_budget(1):
        assert tiles.band_height(shape, 72, 100) == 100  # never less than the halo, nor than MIN_BAND
        assert tiles.band_height(shape, 72, 0) == tiles.MIN_BAND


def test_bands_cover_every_row_once_with_their_halos():
    rows = []
    for read, own in tiles.bands(1000, 300, 40):
        assert read.start == max(own.start + read.start - 40, 0) and read.stop <= 1000
        rows.extend(range(read.start + own.start, read.start + own.stop))
    assert rows == list(range(1000))


def test_a_local_function_banded_is_the_whole_image_run(photo):
    """A 9×9 blur (4 px reach) in bands of 37 rows with a 4-row halo: equal to the whole-image blur everywhere."""
    blur = lambda image: cv2.GaussianBlur(image, (9, 9), 0, borderType=cv2.BORDER_REFLECT)
    whole = blur(photo)
    banded = tiles.banded(blur, photo, halo=4, bytes_per_pixel=24, band=37)
    np.testing.assert_allclose(banded, whole, atol=1e-6)
    short_halo = tiles.banded(blur, photo, halo=1, bytes_per_pixel=24, band=37)
    assert np.abs(short_halo - whole).max() > 1 / 255  # the halo matters: the test can fail
    with pytest.raises(MixmediaError, match="differ in size"):
        tiles.banded(lambda a, b: a, photo, photo[:10], halo=0, bytes_per_pixel=1)


def test_the_colour_mix_in_bands_is_the_whole_image_mix(photo):
    filtered = engine.filters.apply("pencil", photo)
    whole = color_mix(filtered, photo, 0.5)
    banded = tiles.banded(lambda f, o: color_mix(f, o, 0.5), filtered, photo, halo=0, bytes_per_pixel=72, band=tiles.MIN_BAND)
    assert np.abs(banded - whole).max() <= 1e-6


def test_a_one_shot_render_runs_depth_first_and_matches_the_kept_render(photo):
    graph = nodes.load_preset("default")
    order = depth_first_order(graph, [graph.output_node().id])
    assert sorted(order) == sorted(graph.nodes)
    for position, node_id in enumerate(order):  # every node after what it reads
        assert all(order.index(src) < position for src, _ in graph.nodes[node_id].inputs.values())
    # the first fusion lets its two layers go before the third painting is made
    assert order.index("fuse1") < order.index("paint2")
    assert order.index("close") < order.index("paint0")  # the long chain to a small level map first
    kept = nodes.Executor().run(graph, photo)
    with tiles.memory_budget(2**16):  # a budget so small the colour mix runs in bands of MIN_BAND rows
        assert tiles.band_height(photo.shape, 72, 0) == tiles.MIN_BAND < photo.shape[0]
        lean = nodes.Executor().run(graph, photo, retain=False)
    assert list(lean.seconds) == order
    assert np.abs(lean.output - kept.output).max() <= 1e-6
    assert not SCRATCH._free  # the solver's work arrays were let go


def test_a_kept_run_keeps_the_solvers_work_arrays_for_the_next_slider_move(photo):
    poisson.release_scratch()
    nodes.Executor().run(nodes.load_preset("default"), photo)
    assert SCRATCH._free


def test_max_memory_on_the_command_line_sets_the_budget_and_a_bad_size_is_one_line(tmp_path, capsys):
    from mixmedia.nodes.apps import cli

    photo, out, lean = tmp_path / "photo.png", tmp_path / "out.png", tmp_path / "lean.png"
    cv2.imwrite(str(photo), data.coffee()[::4, ::4, ::-1])
    assert cli.main(["render", str(photo), "-o", str(out)]) == 0
    try:
        assert cli.main(["render", str(photo), "-o", str(lean), "--max-memory", "1MB"]) == 0
        assert tiles.current_budget() == 2**20
        assert tiles.band_height((100, 150, 3), 72, 0) == tiles.MIN_BAND  # the colour mix ran in bands
    finally:
        tiles.limit_memory(None)
    assert np.array_equal(cv2.imread(str(out)), cv2.imread(str(lean)))
    with pytest.raises(SystemExit) as exit_:
        cli.main(["render", str(photo), "-o", str(tmp_path / "bad.png"), "--max-memory", "lots"])
    assert exit_.value.code == 2 and not (tmp_path / "bad.png").exists()
    assert capsys.readouterr().err.strip().splitlines()[-1] == \
        "mixmedia render: error: argument --max-memory: max memory: 'lots' is not a size like 2GB or 512MB"


def test_the_closing_cascade_in_bands_is_the_whole_image_cascade(photo):
    from mixmedia.nodes.catalog import close_in_bands, close_reach

    big = cv2.resize(photo, (768, 768), interpolation=cv2.INTER_CUBIC).clip(0, 1)
    labels = engine.cluster(engine.detail_map(big, 4), 3)
    for radius in (5, 20):
        whole = engine.close_levels(labels, 3, radius)
        assert np.array_equal(close_in_bands(labels, 3, radius, band=tiles.MIN_BAND), whole)
        short = tiles.banded(lambda rows: engine.close_levels(rows, 3, radius), labels, halo=close_reach(radius) // 4,
                             bytes_per_pixel=16, band=tiles.MIN_BAND)
        assert (short != whole).any()  # a halo short of the reach shows at the band borders: the test can fail


def test_stroke_centres_scattered_in_strips_are_those_of_one_draw_over_the_photo(photo):
    """The pencil draws its random numbers SCATTER_ROWS rows at a time: the same stream, so the same strokes."""
    from mixmedia.engine.marks.hatching import SCATTER_ROWS, scattered_centres

    tall = cv2.resize(photo, (300, 2 * SCATTER_ROWS + 77), interpolation=cv2.INTER_AREA)  # strips that do not divide it
    share = 1.0 - engine.marks.common.luma(tall)
    area = 20.0
    ys, xs = scattered_centres(share, area, np.random.default_rng(7))
    whole_ys, whole_xs = np.nonzero(np.random.default_rng(7).random(share.shape, dtype=np.float32) < share / area)
    assert ys.size > 1000 and (ys >= 2 * SCATTER_ROWS).any()
    assert np.array_equal(ys, whole_ys) and np.array_equal(xs, whole_xs)
    other_ys, _ = scattered_centres(share, area, np.random.default_rng(8))
    assert not np.array_equal(other_ys, ys)  # the seed matters: the test can fail


def test_the_watercolour_washes_moved_in_place_are_opencvs_weighted_sum(photo):
    from mixmedia.engine.filters.watercolor import towards

    washes = engine.marks.common.gaussian(photo, 4.0)
    weight = np.clip(engine.marks.common.luma(photo) * 2.0 - 0.5, 0.0, 1.0)
    expected = cv2.add(washes, cv2.multiply(cv2.merge([weight] * 3), cv2.subtract(photo, washes)))
    to_white = cv2.add(washes, cv2.multiply(cv2.merge([weight] * 3), 1.0 - washes))
    moved = washes.copy()
    assert towards(moved, weight, photo) is moved and np.array_equal(moved, expected)
    assert np.array_equal(towards(washes.copy(), weight, np.ones((1, 1, 3), np.float32)), to_white)
    assert not np.array_equal(expected, washes)


def test_a_fusion_given_its_base_writes_over_it_and_leaves_what_it_was_not_given(photo):
    """The fused image is relaxed in place over a copy of the base, or over the base itself when its owner gives it
    up (tiles.spare): the same pixels either way, and what was not given up is left as it was."""
    base, source = engine.filters.apply("watercolor", photo), engine.filters.apply("pencil", photo)
    mask = engine.close_levels(engine.cluster(engine.detail_map(photo, 4), 3), 3, 5) >= 1
    kept_base, kept_source = base.copy(), source.copy()
    fused = engine.fuse(base, source, mask, texture_fade=12.0)
    assert fused is not base and np.array_equal(base, kept_base) and np.array_equal(source, kept_source)
    given = base.copy()
    with tiles.spare([given]):
        assert tiles.is_spare(given) and not tiles.is_spare(given[:]) and not tiles.is_spare(base)
        over = engine.fuse(given, source, mask, texture_fade=12.0)
    assert over is given and np.array_equal(over, fused) and np.array_equal(source, kept_source)
    assert not tiles.is_spare(given)
    assert np.array_equal(fused[~mask], base[~mask]) and 0.3 < mask.mean() < 0.9
    assert np.abs(fused[mask] - source[mask]).max() > 1 / 255  # the solve moved the source: the comparison can fail


def test_a_one_shot_render_writes_over_the_layers_it_is_done_with_and_never_over_the_photo(photo, monkeypatch):
    """Each fusion of a one-shot render gets its base (a painting or the last stage, read by nothing else) to
    write over: the render is pixel for pixel the kept render, and the photo is untouched."""
    graph = nodes.load_preset("default")
    given_up = []
    spare = tiles.spare
    monkeypatch.setattr(tiles, "spare", lambda arrays: given_up.append(list(arrays)) or spare(arrays))
    kept = photo.copy()
    one_shot = nodes.Executor().run(graph, photo, retain=False).output
    assert np.array_equal(photo, kept)
    given = [array for arrays in given_up for array in arrays]
    assert sum(array.shape == photo.shape for array in given) >= 2  # both fusions' bases at least (and level maps)
    assert not any(np.may_share_memory(array, photo) for array in given)
    monkeypatch.setattr(tiles, "spare", spare)
    assert np.array_equal(one_shot, nodes.Executor().run(graph, photo).output)


def test_an_input_another_node_still_reads_or_a_kept_run_holds_is_never_given_up(photo, monkeypatch):
    """The photo feeds the paintings, the detail map and the colour mix: never spare; a kept run gives nothing up."""
    graph = nodes.load_preset("default")
    given_up = []
    spare = tiles.spare
    monkeypatch.setattr(tiles, "spare", lambda arrays: given_up.append(list(arrays)) or spare(arrays))
    executor = nodes.Executor()
    kept = executor.run(graph, photo)
    assert not any(given_up)
    cached = [value for outputs in executor._cache.values() for value in outputs.values() if isinstance(value, np.ndarray)]
    first_stage = kept.value("fuse1", "image").copy()
    graph.nodes["fuse2"].params["texture_fade"] = 20.0  # the last fusion runs again; what it reads comes from the cache
    executor.run(graph, photo, retain=False)
    assert executor.evaluations["fuse2"] == 2 and executor.evaluations["fuse1"] == 1
    assert given_up and not any(np.may_share_memory(array, value) for arrays in given_up for array in arrays for value in cached)
    assert np.array_equal(kept.value("fuse1", "image"), first_stage)  # the cached stage the fusion read was not written over


def test_the_finest_level_reads_only_the_mask_and_its_ring_and_writes_only_the_mask():
    """The fused image is relaxed in the output: pixels neither in Ω nor next to it are never read (NaN there
    changes nothing) nor written, and the result is the solve into a plain copy of the base."""
    rng = np.random.default_rng(3)
    base, src = rng.random((90, 120, 3), np.float32), rng.random((90, 120, 3), np.float32)
    mask = cv2.GaussianBlur(rng.random((90, 120)), (0, 0), 4) > 0.5
    mask[:, :2] = True  # a piece on the frame
    ring = cv2.dilate(mask.view(np.uint8), np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)).astype(bool)
    plain = base.copy()
    poisson.fuse_in_place(plain, src, mask, (0, 0), preview=False)
    poisoned = np.where(ring[..., None], base, np.nan).astype(np.float32)
    guidance = np.where(ring[..., None], src, np.nan).astype(np.float32)
    poisson.fuse_in_place(poisoned, guidance, mask, (0, 0), preview=False)
    assert np.array_equal(poisoned[ring], plain[ring]) and np.isnan(poisoned[~ring]).all()
    assert np.array_equal(plain[~mask], base[~mask]) and np.abs(plain[mask] - src[mask]).max() > 1 / 255


def test_the_faded_guidance_made_in_one_pass_is_the_whole_image_formula(photo):
    """The texture fade's colour offset, blurred small and read bilinearly pixel by pixel, is cv2's whole-image
    enlargement of it; the guidance is src + (1 − smoothstep) · (base − src − offset), at both resolutions, and the
    same in the compiled pass and in numpy's (any other channel count)."""
    from mixmedia.engine.fusion.blend import seam_distance
    from mixmedia.engine.fusion.fade import faded_source, smooth_difference

    base, source = engine.filters.apply("watercolor", photo), engine.filters.apply("pencil", photo)
    mask = engine.close_levels(engine.cluster(engine.detail_map(photo, 4), 3), 3, 5) >= 1
    for fade in (6.0, 40.0):  # blurred at full size, and shrunk five times
        offset = smooth_difference(base, source, 0.5 * fade)
        assert (offset.shape == base.shape) == (fade == 6.0)
        whole = cv2.resize(offset, photo.shape[1::-1], interpolation=cv2.INTER_LINEAR)
        t = np.minimum(seam_distance(mask) / fade, 1.0)[..., None]
        expected = source + (1.0 - t * t * (3.0 - 2.0 * t)) * (base - source - whole)
        assert np.abs(faded_source(base, source, mask, fade) - expected).max() <= 1e-5
        four = [np.dstack([image, image[..., :1]]) for image in (base, source)]
        assert np.abs(faded_source(*four, mask, fade)[..., :3] - expected).max() <= 1e-5
        assert np.abs(whole).max() > 1 / 255  # the offset is there: the comparison can fail
        in_place = source.copy()
        assert faded_source(base, in_place, mask, fade, out=in_place) is in_place
        assert np.array_equal(in_place, faded_source(base, source, mask, fade))  # over its own source: the same pixels


def test_the_oils_reference_read_from_its_small_field_is_cv2s_enlargement(photo):
    """A brush layer keeps its reference at the resolution it is blurred at and reads it bilinearly where a pixel of
    it is needed: cv2.resize's INTER_LINEAR enlargement at every pixel (to float rounding), the field itself at scale 1."""
    from mixmedia.engine.marks.brush import Reference, _reference_colours
    from mixmedia.engine.marks.common import gaussian, smooth_at_scale, smooth_field_at_scale

    shape = photo.shape[:2]
    ys, xs = (axis.ravel() for axis in np.indices(shape))
    for sigma in (2.0, 13.0):  # kept whole, and shrunk three times
        reference = Reference(smooth_field_at_scale(gaussian, photo, sigma), shape)
        read = np.empty((ys.size, 3), np.float32)
        _reference_colours(reference.field, *reference.scales, ys, xs, read)
        assert np.abs(read.reshape(photo.shape) - smooth_at_scale(gaussian, photo, sigma)).max() <= 1e-5
    assert reference.field.shape[0] < shape[0] / 2  # the comparison covers an enlargement


def test_a_large_photos_waiting_images_wait_on_disk_and_come_back_the_same(photo, monkeypatch):
    """Where two paintings do not fit the budget, an image waiting for a later node is kept on disk while others run:
    the watercolour while the oil paints, the first fusion while the pencil does; the render is pixel for pixel the
    same, and nothing is left on disk in the run's results."""
    from mixmedia.nodes import spill

    graph = nodes.load_preset("default")
    written = []
    of = spill.Spilled.of
    monkeypatch.setattr(spill.Spilled, "of", lambda array: written.append(array) or of(array))
    monkeypatch.setattr(spill, "LEAST_BYTES", photo.nbytes)  # the photo-size images only, at this small size
    assert not spill.worth_it(photo)
    with tiles.memory_budget(8 * overlap.PAINTING_BYTES_PER_PIXEL * photo.shape[0] * photo.shape[1] - 1):
        assert spill.worth_it(photo) and not overlap.allowed(photo, graph)
        waited = nodes.Executor().run(graph, photo, retain=False)
        worth_it = spill.worth_it
        monkeypatch.setattr(spill, "worth_it", lambda image: False)
        in_memory = nodes.Executor().run(graph, photo, retain=False).output
        monkeypatch.setattr(spill, "worth_it", worth_it)
    assert np.array_equal(waited.output, in_memory)
    assert len(written) >= 2 and all(array.shape == photo.shape for array in written)
    assert not any(np.may_share_memory(array, photo) for array in written)  # the caller's photo is never written out
    assert all(isinstance(value, np.ndarray) for outputs in waited.results.values() for value in outputs.values())


def test_the_first_fusion_is_not_in_memory_while_the_pencil_paints(photo, monkeypatch):
    """The memory allocated when the pencil starts (numpy's arrays, as tracemalloc counts them), beside what was before
    the run: the level map and the masks, not the first fusion's image too (it waits on disk) — though it is when
    images are not written out."""
    import tracemalloc

    from mixmedia.nodes import spill

    graph = nodes.load_preset("default")
    monkeypatch.setattr(spill, "LEAST_BYTES", photo.nbytes)
    monkeypatch.setattr(overlap, "allowed", lambda image, graph: False)
    nodes.Executor().run(graph, photo, retain=False)  # the kernels loaded first
    added = {}
    for written in (True, False):
        monkeypatch.setattr(spill, "worth_it", lambda image: written)
        live = {}
        tracemalloc.start()
        try:
            before = tracemalloc.get_traced_memory()[0]
            nodes.Executor().run(graph, photo, retain=False, progress=lambda done, total, node_id: live.setdefault(
                node_id, tracemalloc.get_traced_memory()[0]))
        finally:
            tracemalloc.stop()
        added[written] = (live["paint2"] - before) / photo.nbytes
    assert added[True] < 0.5 <= 1.0 < added[False], added


def test_an_image_that_cannot_be_written_out_stays_in_memory(photo, monkeypatch):
    """No room on disk (or no temporary folder): the images wait in memory, and the render is the same."""
    import tempfile

    from mixmedia.nodes import spill

    graph = nodes.load_preset("default")
    monkeypatch.setattr(spill, "LEAST_BYTES", photo.nbytes)
    monkeypatch.setattr(overlap, "allowed", lambda image, graph: False)
    expected = nodes.Executor().run(graph, photo, retain=False).output
    monkeypatch.setattr(spill, "worth_it", lambda image: True)
    tries = []

    def full_disk(*args, **kwargs):
        tries.append(args)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(tempfile, "TemporaryFile", full_disk)
    assert spill.Spilled.of(photo.copy()) is None
    assert np.array_equal(nodes.Executor().run(graph, photo, retain=False).output, expected)
    assert len(tries) >= 3  # the run did try to write its waiting images out


def test_the_pencil_draws_within_eleven_planes_of_the_image(photo):
    """tracemalloc's peak while the pencil draws a 4-MP photo, in planes of H×W float32 (its output is three of them):
    the tone planes go before the last hatch layer, the per-pixel planes read once are made a strip at a time, the
    strokes' second canvas is the scratch plane of the passes after them."""
    import tracemalloc

    side = 2048
    big = cv2.resize(photo, (side, side), interpolation=cv2.INTER_CUBIC).clip(0, 1)
    engine.filters.apply("pencil", big[:64, :64])  # kernels compiled outside the measure
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        drawing = engine.filters.apply("pencil", big)
        peak = tracemalloc.get_traced_memory()[1] - start
    finally:
        tracemalloc.stop()
    assert drawing.shape == big.shape and drawing.std() > 0.05
    assert peak / (side * side * 4) <= 11.0
