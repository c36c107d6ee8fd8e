"""The facial-area mask: detection rates, no false faces, IoU against a drawn and a pasted truth, bad input."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest
from skimage import data
from sklearn.datasets import load_sample_image

from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.face import FACE_PARAMS, detect_faces, face_mask, face_masks, skin_mask
from mixmedia.engine.face.detect import EYE_BAND, cluster_points, eye_windows, face_points, vote_faces

POLYGON = np.array(json.loads((Path(__file__).parent / "data" / "astronaut_face.json").read_text())["polygon"], float)


def as_float(image: np.ndarray) -> np.ndarray:
    return image.astype(np.float32) / 255.0


def polygon_mask(shape, points: np.ndarray) -> np.ndarray:
    out = np.zeros(shape[:2], np.uint8)
    cv2.fillPoly(out, [np.round(points).astype(np.int32)], 1)
    return out.astype(bool)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


ASTRONAUT = as_float(data.astronaut())
ASTRONAUT_TRUTH = polygon_mask(ASTRONAUT.shape, POLYGON)


def head_alpha() -> np.ndarray:
    """Opacity of the astronaut's head with hair and neck, feathered out; 1 on and around the face."""
    alpha = np.zeros(ASTRONAUT.shape[:2], np.float32)
    cv2.ellipse(alpha, (225, 115), (80, 100), 0, 0, 360, 1.0, thickness=-1)
    alpha = cv2.GaussianBlur(alpha, (0, 0), 6)
    face = cv2.dilate(ASTRONAUT_TRUTH.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(np.float32)
    return np.maximum(alpha, face)


def composite(background: np.ndarray, scale: float, centre: tuple[float, float], gain: float, head: bool):
    """The astronaut's face (cut along the polygon, or the whole feathered head) pasted onto
    ``background``, scaled, centred at ``centre``, brightness × ``gain``. Returns (image, true face mask)."""
    (x0, y0), (x1, y1) = POLYGON.min(0), POLYGON.max(0)
    cx, cy = centre
    warp = np.array([[scale, 0, cx - scale * (x0 + x1) / 2], [0, scale, cy - scale * (y0 + y1) / 2]])
    h, w = background.shape[:2]
    truth = polygon_mask(background.shape, POLYGON @ warp[:, :2].T + warp[:, 2])
    face = cv2.warpAffine(ASTRONAUT, warp, (w, h), flags=cv2.INTER_LINEAR) * gain
    if head:
        alpha = cv2.warpAffine(head_alpha(), warp, (w, h))[..., None]
        image = background * (1 - alpha) + alpha * face
    else:
        image = background.copy()
        image[truth] = face[truth]
    return np.clip(image, 0, 1).astype(np.float32), truth


BACKGROUNDS = {
    "coffee": lambda: as_float(data.coffee()),
    "china": lambda: as_float(load_sample_image("china.jpg")),
    "rocket": lambda: as_float(data.rocket()),
}
COMPOSITES = [  # background, scale, centre, brightness gain, whole head?
    ("coffee", 1.0, (150, 150), 1.0, False),
    ("china", 0.8, (500, 300), 1.15, False),
    ("rocket", 1.2, (250, 300), 1.0, False),
    ("coffee", 1.6, (420, 230), 0.8, True),
    ("china", 1.3, (200, 220), 0.9, True),
    ("rocket", 0.7, (100, 100), 1.2, True),
]


def test_parameters_are_the_keywords_of_face_mask():
    names = [p.name for p in FACE_PARAMS]
    assert len(set(names)) == len(names)
    assert {"fallback", "min_votes"} <= set(names)
    assert {p.name for p in FACE_PARAMS if p.length} == {"median_size", "dilation"}
    defaults = {p.name: p.default for p in FACE_PARAMS}
    assert np.array_equal(face_mask(ASTRONAUT, **defaults), face_mask(ASTRONAUT))
    with pytest.raises(MixmediaError, match="unknown parameter 'votes'"):
        face_mask(ASTRONAUT, votes=2)
    with pytest.raises(MixmediaError, match="min_votes"):
        face_mask(ASTRONAUT, min_votes=4)


def test_astronaut_facial_area_matches_the_drawn_face():
    mask = face_mask(ASTRONAUT)
    assert mask.dtype == bool and mask.shape == ASTRONAUT.shape[:2]
    assert iou(mask, ASTRONAUT_TRUTH) >= 0.8
    assert mask[:70].sum() == 0, "the mask reaches into the hair above the forehead"
    assert mask[190:].sum() == 0, "the mask runs down the neck"


@pytest.mark.parametrize("name, scale, centre, gain, head", COMPOSITES)
def test_pasted_face_is_found_with_its_exact_outline(name, scale, centre, gain, head):
    image, truth = composite(BACKGROUNDS[name](), scale, centre, gain, head)
    mask = face_mask(image)
    assert mask is not None
    assert iou(mask, truth) >= 0.8


@pytest.mark.parametrize("side", [slice(0, 228), slice(228, None)], ids=["her right", "her left"])
def test_a_cheek_in_the_hairs_shadow_stays_in_the_facial_area(side):
    """The hair's shadow on one cheek and temple (the skin within 18 px of the face's edge, eyes to mouth, at 40 %):
    colour model and GrabCut both lose it, and the marks of the other levels then reach the eye corner."""
    inside = cv2.distanceTransform(ASTRONAUT_TRUTH.astype(np.uint8), cv2.DIST_L2, 5)
    shadowed = np.zeros_like(ASTRONAUT_TRUTH)
    shadowed[85:175, side] = ((inside > 0) & (inside < 18))[85:175, side]
    shade = 1.0 - 0.6 * cv2.GaussianBlur(shadowed.astype(np.float32), (0, 0), 4)
    mask = face_mask(np.ascontiguousarray(ASTRONAUT * shade[..., None]))
    assert mask[shadowed].mean() >= 0.9 and iou(mask, ASTRONAUT_TRUTH) >= 0.8
    assert mask[:70].sum() == 0 and mask[190:].sum() == 0  # still not the hair above nor the neck


@pytest.mark.parametrize("name", ["coffee", "china", "rocket"])
@pytest.mark.parametrize("tall", [40, 50, 60])
def test_a_small_face_in_a_small_frame_is_found(name, tall):
    """The astronaut's head shrunk until her face is ``tall`` px high, in a 780×520 frame (0.4 MP)."""
    background = cv2.resize(BACKGROUNDS[name](), (780, 520), interpolation=cv2.INTER_AREA)
    (_, top), (_, bottom) = POLYGON.min(0), POLYGON.max(0)
    image, truth = composite(background, tall / (bottom - top), (560, 330), 1.0, True)
    mask = face_mask(image)
    assert mask is not None and iou(mask, truth) >= 0.75


def test_each_face_gets_its_own_mask():
    first, truth_a = composite(BACKGROUNDS["china"](), 0.9, (160, 200), 1.0, True)
    both, truth_b = composite(first, 0.9, (470, 220), 1.0, True)
    masks = face_masks(both)
    assert len(masks) == 2
    best = sorted(max(iou(m, t) for m in masks) for t in (truth_a, truth_b))
    assert best[0] >= 0.8
    assert np.array_equal(face_mask(both), masks[0] | masks[1])


@pytest.mark.parametrize("image", [
    data.coffee, data.chelsea, data.rocket, lambda: load_sample_image("china.jpg"),
    lambda: load_sample_image("flower.jpg"),
], ids=["coffee", "chelsea", "rocket", "china", "flower"])
def test_no_face_is_declared_on_photos_without_one(image):
    assert face_mask(as_float(image())) is None


def test_a_weak_face_needs_eyes():
    """A face only just over the bar (the 8 windows of each cascade nearest the face's centre, from the astronaut's own
    scan) is declared where the eye cascade finds eyes in its top, and not once they are blurred away; a strong face
    needs no eye check."""
    grey = cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2GRAY)
    windows, voters = face_points(grey, None, 48, 1.1)
    (face,) = vote_faces(windows, voters, 7, 2)
    centres = windows[:, :2] + windows[:, 2:] / 2
    on_face = np.array([face.contains(tuple(centre)) for centre in centres])
    off_centre = np.hypot(*(centres - (face.x + face.w / 2, face.y + face.h / 2)).T)
    weak = np.concatenate([sorted(np.flatnonzero((voters == k) & on_face), key=lambda i: off_centre[i])[:8] for k in range(3)])
    eyeless = grey.copy()
    top = (slice(face.y, face.y + round(EYE_BAND * face.h)), slice(face.x, face.x + face.w))
    eyeless[top] = cv2.GaussianBlur(grey, (0, 0), 6)[top]
    assert vote_faces(windows[weak], voters[weak], 7, 2, lambda f: eye_windows(grey, f), 4)
    assert not vote_faces(windows[weak], voters[weak], 7, 2, lambda f: eye_windows(eyeless, f), 4)
    assert vote_faces(windows[weak], voters[weak], 7, 2, lambda f: eye_windows(eyeless, f), 0)  # no eye check
    assert detect_faces(as_float(data.astronaut()), min_eyes=100)  # strong: no eye check at all


def test_scattered_windows_are_no_face():
    """The grey coins' embossed heads and a page of text give the cascades windows all over the picture: clusters
    too loose to be a face, even with no eye check (the coins gave one before the votes were counted on the window)."""
    with pytest.warns(UserWarning):  # a grey image: no skin colour to search at
        coins, page = (np.repeat(as_float(picture)[..., None], 3, axis=2) for picture in (data.coins(), data.page()))
        large_page = cv2.resize(page, None, fx=2.0, fy=2.0, interpolation=cv2.INTER_CUBIC)
        assert not detect_faces(coins, min_eyes=0) and not detect_faces(page, min_eyes=0)
        assert not detect_faces(large_page, min_eyes=0)


def lfw_image(crop: np.ndarray) -> np.ndarray:
    """A 25×25 lfw crop upscaled to 75 px and padded to 99 px, so a face has the margin cascades expect."""
    big = cv2.resize(crop.astype(np.float32), (75, 75), interpolation=cv2.INTER_CUBIC)
    return np.clip(cv2.copyMakeBorder(big, 12, 12, 12, 12, cv2.BORDER_REPLICATE), 0, 1)


def test_detection_rates_on_lfw():
    crops = data.lfw_subset()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        found = np.array([len(detect_faces(lfw_image(c))) > 0 for c in crops])
    false_negatives, false_positives = 1 - found[:100].mean(), found[100:].mean()
    assert false_negatives <= 0.03 and false_positives <= 0.03


def test_grey_image_skips_colour_but_still_finds_the_face():
    grey = cv2.cvtColor(ASTRONAUT, cv2.COLOR_RGB2GRAY)
    with pytest.warns(UserWarning, match="colour skin model was skipped"):
        mask = face_mask(grey)
    assert iou(mask, ASTRONAUT_TRUTH) >= 0.7
    with pytest.warns(UserWarning):
        assert not face_mask(np.repeat(grey[..., None], 3, axis=2)[:200, :200], fallback=True).any()


def test_tiny_image_has_no_face():
    assert face_mask(np.random.default_rng(0).random((8, 8, 3), dtype=np.float32)) is None


def test_an_image_of_skin_alone_is_not_a_face():
    rng = np.random.default_rng(1)
    skin = np.array([0.85, 0.65, 0.55], np.float32) + rng.normal(0, 0.02, (300, 300, 3)).astype(np.float32)
    shaded = np.clip(skin * np.linspace(0.6, 1.0, 300, dtype=np.float32)[None, :, None], 0, 1)
    assert skin_mask(shaded).mean() > 0.9
    assert face_mask(shaded) is None
    assert face_mask(shaded, fallback=True).mean() > 0.9


def test_face_cut_by_the_image_edge_is_clipped():
    for rows, cols in [(slice(0, 170), slice(None)), (slice(None), slice(0, 265))]:
        crop = ASTRONAUT[rows, cols]
        mask = face_mask(crop)
        assert mask.shape == crop.shape[:2]
        assert iou(mask, ASTRONAUT_TRUTH[rows, cols]) >= 0.8
        assert mask[-1].any() or mask[:, -1].any(), "the mask should run up to the cut edge"
    assert face_mask(ASTRONAUT[60:400, 225:]) is None  # half a face: no face, no crash


def test_skin_prior_covers_the_face():
    assert skin_mask(ASTRONAUT)[ASTRONAUT_TRUTH].mean() > 0.85


def test_mdl_counts_separate_clusters():
    rng = np.random.default_rng(0)
    points = np.concatenate([rng.normal((50, 50), 3, (60, 2)), rng.normal((200, 80), 3, (60, 2))])
    labels = cluster_points(points, 6)
    assert len(np.unique(labels)) == 2
    assert len(np.unique(labels[:60])) == 1 and len(np.unique(labels[60:])) == 1


@pytest.mark.parametrize("bad, message", [
    (np.zeros((10, 10, 4), np.float32), "shape"),
    (np.zeros((10, 10, 3), np.uint8), "float"),
    (np.zeros((0, 10, 3), np.float32), "empty"),
])
def test_bad_input_is_a_user_error(bad, message):
    with pytest.raises(MixmediaError, match=message):
        face_mask(bad)
