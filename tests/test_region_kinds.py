"""The Region Kinds node and the ``auto`` preset: each region's kind read from the photo, on real photos.

Every check on a photo compares two places (a kind present where it is, absent where it is not), so a
classifier that gives one kind everywhere, or the kinds at random, fails it.
"""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from skimage import data
from sklearn.datasets import load_sample_image

from mixmedia import engine, nodes
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.segment.regions import KINDS, region_kinds

FACE_POLYGON = np.array(json.loads((Path(__file__).parent / "data" / "astronaut_face.json").read_text())["polygon"], np.int32)


def photo(array) -> np.ndarray:
    return (np.asarray(array)[..., :3] / 255.0).astype(np.float32)


@pytest.fixture(scope="module")
def china():
    return photo(load_sample_image("china.jpg"))


@pytest.fixture(scope="module")
def china_kinds(china):
    return region_kinds(china)


@pytest.fixture(scope="module")
def astronaut():
    return photo(data.astronaut())


def share(labels: np.ndarray, kind: str, rows=(0.0, 1.0), columns=(0.0, 1.0)) -> float:
    """The share of a box (fractions of the height and width) that is of ``kind``."""
    h, w = labels.shape
    box = labels[round(rows[0] * h):round(rows[1] * h), round(columns[0] * w):round(columns[1] * w)]
    return float((box == KINDS.index(kind)).mean())


def test_the_sky_is_where_the_sky_is(china_kinds):
    rocket = region_kinds(photo(data.rocket()))
    assert share(china_kinds, "sky", rows=(0, 0.15)) > 0.85
    assert share(rocket, "sky", rows=(0, 0.2), columns=(0.2, 0.8)) > 0.85
    assert share(china_kinds, "sky", rows=(0.85, 1)) < 0.05  # the trees along the bottom
    assert share(rocket, "sky", rows=(0.9, 1)) < 0.3  # the launch pad and its lights


def test_foliage_is_broken_strokes_and_the_pagoda_is_built(china_kinds):
    trees = {"rows": (0.75, 1.0), "columns": (0.6, 1.0)}
    pagoda = {"rows": (0.25, 0.65), "columns": (0.2, 0.5)}
    assert share(china_kinds, "texture", **trees) > 0.7
    assert share(china_kinds, "texture", rows=(0, 0.15), columns=(0.5, 0.85)) == 0  # not in the open sky
    assert share(china_kinds, "structure", **pagoda) > 0.25
    assert share(china_kinds, "structure", **trees) < 0.05


def test_straight_lines_at_right_angles_are_built_and_the_folds_of_cloth_are_not(astronaut):
    labels = region_kinds(astronaut)
    suit = {"rows": (0.65, 0.95), "columns": (0.05, 0.35)}  # long straight folds and seams, in every direction
    shuttle = {"rows": (0.05, 0.5), "columns": (0.72, 0.85)}
    assert share(labels, "structure", **shuttle) > 0.4
    assert share(labels, "structure", **suit) < 0.3
    assert share(labels, "form", **suit) > 0.5


def test_fur_is_broken_strokes_and_a_spoons_highlights_and_a_suits_folds_are_not(astronaut):
    """Fur and a spoon both have strong fine texture: fur's is many small marks, the spoon's a few strong edges and
    its highlights."""
    cat = region_kinds(photo(data.chelsea()))
    coffee = region_kinds(photo(data.coffee()))
    assert share(cat, "texture", rows=(0.0, 0.25), columns=(0.3, 0.65)) > 0.7  # the forehead's fur (measured 0.95, 0.45 before the density cue)
    assert share(coffee, "texture", rows=(0.6, 0.82), columns=(0.53, 0.67)) < 0.1  # the spoon (0, 0.82 before)
    assert share(region_kinds(astronaut), "texture", rows=(0.65, 0.95), columns=(0.05, 0.35)) < 0.1  # the suit's folds (0.02, 0.21 before)
    assert share(cat, "texture", rows=(0, 0.6), columns=(0, 0.08)) == 0  # the plain backdrop beside the fur


def test_skin_is_the_face_linked_and_nowhere_without_one(astronaut):
    faces = np.any(engine.face.face_masks(astronaut), axis=0)
    labels = region_kinds(astronaut, faces)
    on_face = np.zeros(astronaut.shape[:2], np.uint8)
    cv2.fillPoly(on_face, [FACE_POLYGON], 1)
    assert (labels[on_face > 0] == KINDS.index("skin")).mean() > 0.9
    assert share(labels, "skin") < 0.1  # the face and what touches it, not the orange suit
    cat = region_kinds(photo(data.chelsea()))  # a warm, fur-coloured picture, no face linked
    assert share(cat, "skin") == 0
    assert share(region_kinds(astronaut), "skin") == 0


def test_a_blurred_backdrop_is_flat_and_the_subject_is_not():
    cat = region_kinds(photo(data.chelsea()))
    assert share(cat, "flat", rows=(0, 0.6), columns=(0, 0.08)) > 0.9
    assert share(cat, "flat", rows=(0.1, 0.5), columns=(0.3, 0.7)) < 0.2


def test_a_photo_has_the_same_kinds_at_every_size_the_cues_shrink_it_to(china_kinds, china):
    """From the working size up (china is 0.27 MP) the cues are measured on the same picture."""
    h, w = china.shape[:2]
    large = region_kinds(np.clip(cv2.resize(china, (2 * w, 2 * h), interpolation=cv2.INTER_CUBIC), 0, 1))
    assert (cv2.resize(large, (w, h), interpolation=cv2.INTER_NEAREST) == china_kinds).mean() > 0.9


def test_small_pieces_join_their_surroundings(china):
    kept = region_kinds(china, min_area=0.0, smoothing=0.0)
    merged = region_kinds(china, min_area=0.004)
    smallest = 0.004 * merged.size
    for labels, expect_small in ((kept, True), (merged, False)):
        sizes = [stats[cv2.CC_STAT_AREA] for kind in np.unique(labels)
                 for stats in cv2.connectedComponentsWithStats((labels == kind).astype(np.uint8), connectivity=8)[2][1:]]
        assert (min(sizes) < smallest) == expect_small


def test_bad_input_is_refused_by_name(china):
    with pytest.raises(MixmediaError, match="faces"):
        region_kinds(china, np.zeros((10, 10), bool))
    with pytest.raises(MixmediaError, match="flat_texture"):
        region_kinds(china, flat_texture=0.1, rough_texture=0.05)
    with pytest.raises(MixmediaError, match="region cues"):
        region_kinds(china[:4, :4])


def kinds_over_frames(frames, coherence):
    """The Region Kinds node's kinds on each frame of a sequence rendered with ``coherence``."""
    from mixmedia.nodes.apps.coherent import SequenceRenderer

    graph = nodes.Graph()
    graph.add("photo", "image_input")
    graph.add("kinds", "region_kinds", image="photo.image")
    graph.add("fuse", "poisson_fuse", base="photo.image", source="photo.image", mask="kinds.texture")
    graph.add("output", "output", image="fuse.image")
    renderer = SequenceRenderer(graph, coherence, stages=True)
    kinds = []
    for frame in frames:
        renderer.render(frame)
        kinds.append(renderer.stages["kinds"]["levels"].labels)
    return kinds


def changed_kinds(frames, kinds) -> float:
    """The median share of pixels whose kind is not the one they had on the last frame (followed along the flow, where
    it is trusted)."""
    from mixmedia.engine import temporal
    from mixmedia.engine.temporal.motion import pixel_grid

    changes = []
    for before, after, last, now in zip(frames, frames[1:], kinds, kinds[1:]):
        back, keep = temporal.motion(temporal.flow_copy(before), temporal.flow_copy(after), after.shape[:2])
        followed = cv2.remap(last, pixel_grid(*now.shape) + back, None, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
        changes.append((followed != now)[keep].mean())
    return float(np.median(changes))


def test_kinds_hold_still_over_a_sequence_and_follow_its_motion():
    """On a camera move over a real photo, each frame's own kinds flicker (cues at a rule's threshold flip whole
    regions); carried along the flow they change on few pixels, and still are what the frame shows."""
    from mixmedia.nodes.apps.coherent import COHERENT, NO_COHERENCE

    from mixmedia.engine.temporal import camera_move

    frames = camera_move(photo(data.coffee()), 8, (320, 240), pan=(3.0, 1.2), zoom=0.004)
    own, carried = kinds_over_frames(frames, NO_COHERENCE), kinds_over_frames(frames, COHERENT)
    assert changed_kinds(frames, carried) < 0.2 * changed_kinds(frames, own)  # measured 0.73 % against 7.4 %
    assert min((a == b).mean() for a, b in zip(own, carried)) > 0.85  # measured 0.89 at least
    np.testing.assert_array_equal(own[0], carried[0])  # nothing carried into the first frame


def test_the_kinds_of_a_still_scene_stay_put_through_its_noise():
    """A still camera: every frame the same photo with its own sensor noise. Read on each frame alone, 4 % of the pixels
    change kind from frame to frame; carried, almost none do."""
    from mixmedia.nodes.apps.coherent import COHERENT, NO_COHERENCE

    rng = np.random.default_rng(1)
    still = cv2.resize(photo(data.astronaut()), (320, 240), interpolation=cv2.INTER_AREA)
    frames = [np.clip(still + rng.normal(0, 0.015, still.shape).astype(np.float32), 0, 1) for _ in range(6)]
    own, carried = kinds_over_frames(frames, NO_COHERENCE), kinds_over_frames(frames, COHERENT)
    assert changed_kinds(frames, own) > 0.02  # measured 5.5 %: the noise alone flips kinds
    assert changed_kinds(frames, carried) < 0.005  # measured 0.07 %
    assert min((a == b).mean() for a, b in zip(own, carried)) > 0.9  # measured 0.93 at least


def high_pass(image: np.ndarray) -> np.ndarray:
    grey = image.mean(axis=2)
    return grey - cv2.GaussianBlur(grey, (0, 0), 2.0)


def likeness(a: np.ndarray, b: np.ndarray, where: np.ndarray) -> float:
    """Correlation of two images' fine detail over ``where``."""
    return float(np.corrcoef(high_pass(a)[where], high_pass(b)[where])[0, 1])


@pytest.fixture(scope="module")
def auto_run(china):
    small = cv2.resize(china, (400, 267), interpolation=cv2.INTER_AREA)
    graph = nodes.load_preset("auto")
    graph.validate()
    return small, nodes.Executor().run(graph, small)


def test_the_node_gives_one_mask_per_kind_that_tile_the_picture(auto_run):
    _, run = auto_run
    levels = run.value("kinds", "levels")
    assert levels.count == len(KINDS)
    stacked = np.stack([run.value("kinds", name) for name in KINDS])
    assert (stacked.sum(axis=0) == 1).all()
    np.testing.assert_array_equal(stacked.argmax(axis=0), levels.labels)


def test_the_auto_preset_paints_each_kind_in_its_medium(auto_run):
    """In the trees the painting's marks are the broken strokes', in the sky the washes'."""
    small, run = auto_run
    assert run.output.shape == small.shape and np.isfinite(run.output).all()
    fused = run.value("fuse4", "image")  # the last stage, before the colour mix
    washes, strokes = run.value("washes", "image"), run.value("strokes", "image")
    trees, sky = run.value("kinds", "texture"), run.value("kinds", "sky")
    assert trees.mean() > 0.2 and sky.mean() > 0.2
    assert likeness(fused, strokes, trees) > likeness(fused, washes, trees) + 0.2
    assert likeness(fused, washes, sky) > likeness(fused, strokes, sky) + 0.2
