"""Portraits in the graph: the face as its own level, never split, and the `face` command."""

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia import engine, nodes
from mixmedia.nodes.apps import cli


@pytest.fixture(scope="module")
def astronaut():
    return (data.astronaut() / 255.0).astype(np.float32)


@pytest.fixture(scope="module")
def portrait_run(astronaut):
    graph = nodes.load_preset("portrait")
    return graph, nodes.run(graph, astronaut)


def test_the_portrait_preset_paints_the_face_as_one_whole_level(astronaut, portrait_run):
    graph, result = portrait_run
    face = result.results["face"]["mask"]
    assert 0.02 < face.mean() < 0.15
    for stage in ("cluster", "close"):
        levels = result.results[stage]["levels"]
        assert levels.face_level == 2 and levels.count == 3
        np.testing.assert_array_equal(levels.labels == 2, face)  # the face is one level, exactly the mask
    detail = result.results["detail"]["detail"]
    expected = engine.cluster(detail, 2, mask=~face)
    np.testing.assert_array_equal(result.results["cluster"]["levels"].labels[~face], expected[~face])
    painted = graph.nodes["paint2"].type
    assert painted == "filter.watercolor"
    np.testing.assert_array_equal(result.output.shape, astronaut.shape)


def luma(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(rgb.astype(np.float32), cv2.COLOR_RGB2GRAY)


def fine_texture(rgb: np.ndarray) -> np.ndarray:
    """Luma less its 1-px Gaussian blur: what a pixel-scale speckle adds."""
    return luma(rgb) - cv2.GaussianBlur(luma(rgb), (0, 0), 1.0)


def test_the_face_is_painted_in_smooth_washes_that_keep_the_likeness(astronaut, portrait_run):
    """On the face's flat skin (where the photo's own fine texture is in its lower half) the painting adds no speckle:
    its fine texture stays under the photo's (the granulated watercolour had 1.15 times it); the face's forms, at 2 px,
    stay those of the photo."""
    _, result = portrait_run
    face = cv2.erode(result.results["face"]["mask"].astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    own = cv2.GaussianBlur(np.abs(fine_texture(astronaut)), (0, 0), 3)
    flat = face & (own <= np.median(own[face]))
    assert fine_texture(result.output)[flat].std() < fine_texture(astronaut)[flat].std()
    forms = [cv2.GaussianBlur(luma(image), (0, 0), 2)[face] for image in (result.output, astronaut)]
    assert np.corrcoef(*forms)[0, 1] > 0.95


def test_detail_levels_are_fitted_on_the_remainder_only(portrait_run):
    graph, result = portrait_run
    face = result.results["face"]["mask"]
    detail = result.results["detail"]["detail"].copy()
    detail[face] = 1e6  # whatever the face holds cannot move the thresholds
    labels = engine.cluster(detail, 2, mask=~face)
    np.testing.assert_array_equal(labels[~face], result.results["cluster"]["levels"].labels[~face])


def test_a_photo_without_a_face_passes_with_no_face_level():
    coffee = (data.coffee()[::2, ::2] / 255.0).astype(np.float32)
    result = nodes.run(nodes.load_preset("portrait"), coffee)
    levels = result.results["close"]["levels"]
    assert not result.results["face"]["mask"].any() and levels.face_level is None and levels.count == 2
    np.testing.assert_array_equal(result.results["fuse2"]["image"], result.results["fuse1"]["image"])


def test_each_face_can_be_its_own_level(astronaut):
    pair = np.ascontiguousarray(np.hstack([astronaut, astronaut[:, ::-1]]))
    graph = nodes.load_preset("portrait")
    graph.nodes["face"].params["separate"] = True
    result = nodes.run(graph, pair)
    faces = result.results["face"]["faces"]
    assert faces.count == 3 and set(np.unique(faces.labels)) == {0, 1, 2}
    in_left = {k: (faces.labels[:, :512] == k).any() for k in (1, 2)}
    in_right = {k: (faces.labels[:, 512:] == k).any() for k in (1, 2)}
    assert all(in_left[k] != in_right[k] for k in (1, 2)) and in_left[1] != in_left[2]  # one face per half
    assert result.results["close"]["levels"].count == 4


def test_the_face_command_writes_mask_and_overlay(tmp_path, capsys):
    photo = tmp_path / "astronaut.png"
    cv2.imwrite(str(photo), data.astronaut()[..., ::-1])
    assert cli.main(["face", str(photo), "-o", str(tmp_path / "mask.png"), "--overlay", str(tmp_path / "over.png")]) == 0
    mask = cv2.imread(str(tmp_path / "mask.png"), cv2.IMREAD_GRAYSCALE)
    assert set(np.unique(mask)) == {0, 255} and 0.02 < (mask > 0).mean() < 0.15
    assert cv2.imread(str(tmp_path / "over.png")).shape == (512, 512, 3)
    cat = tmp_path / "chelsea.png"
    cv2.imwrite(str(cat), data.chelsea()[..., ::-1])
    assert cli.main(["face", str(cat), "-o", str(tmp_path / "none.png")]) == 1
    assert "no face found" in capsys.readouterr().err and not (tmp_path / "none.png").exists()


def test_the_face_repaints_the_photos_fine_modelling_rather_than_copying_it(astronaut, portrait_run):
    """The face's modelling between 1 and 4 px (wrinkles, pores, the photo's soft shading) is laid in washes: it
    follows the photo's by a correlation under 0.95 (0.977 it was: the small brush copied the photo, and at full view
    the face read as a photo pasted into a painting); the likeness at 2 px is held by the test above."""
    _, result = portrait_run
    face = cv2.erode(result.results["face"]["mask"].astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)

    def modelling(rgb):
        grey = luma(rgb)
        return (cv2.GaussianBlur(grey, (0, 0), 1.0) - cv2.GaussianBlur(grey, (0, 0), 4.0))[face]

    assert np.corrcoef(modelling(result.output), modelling(astronaut))[0, 1] < 0.95
