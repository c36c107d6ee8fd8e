"""A portrait's face carried through a sequence (engine.face.track.FaceTrack): followed along the flow, it changes
less from frame to frame than the face detected on every frame, stays on the face, and is detected again when due.

The clip is a synthetic camera pan and zoom over skimage's astronaut (a real photo, the one colour portrait shipped).
"""

import cv2
import numpy as np
from skimage import data

from mixmedia.engine import face
from mixmedia.engine.face.track import FaceTrack, overlap
from mixmedia.engine.temporal import camera_move, optical_flow, trusted, warping_error
from mixmedia.nodes import presets
from mixmedia.nodes.apps.sequence import COHERENT, NO_COHERENCE, SequenceRenderer


def portrait_clip(frames=8, size=(360, 360)):
    return camera_move(data.astronaut().astype(np.float32) / 255.0, frames, size, pan=(2.5, 1.5), zoom=0.006)


def detected(rgb):
    mask = face.face_mask(rgb)
    return np.zeros(rgb.shape[:2], bool) if mask is None else mask


def test_a_carried_face_changes_less_along_the_flow_than_one_detected_on_every_frame():
    frames = portrait_clip()
    per_frame = [detected(rgb) for rgb in frames]
    assert all(mask.mean() > 0.03 for mask in per_frame)  # the astronaut's face is found on every frame
    track, carried = FaceTrack(every=12), []
    for number, rgb in enumerate(frames):
        back = keep = None
        if number:
            back = optical_flow(rgb, frames[number - 1])
            keep = trusted(back, optical_flow(frames[number - 1], rgb))
        track.advance(rgb.shape[:2], back, keep)
        if track.due:
            track.detected(detected(rgb).astype(np.uint8), 2)
        carried.append(track.levels > 0)
    assert track.detections < len(frames) / 2  # followed, not found again on every frame
    as_float = lambda masks: [mask.astype(np.float32) for mask in masks]
    # measured 0.00047 carried against 0.00100 detected on every frame, one detection
    assert warping_error(as_float(carried), frames) < 0.7 * warping_error(as_float(per_frame), frames)
    assert min(overlap(a, b) for a, b in zip(carried, per_frame)) > 0.9  # and it is still the face (measured ≥ 0.97)


def test_detection_is_due_every_few_frames_and_where_the_flow_under_the_face_is_not_trusted():
    levels = np.zeros((40, 50), np.uint8)
    levels[10:30, 15:35] = 1
    still, everywhere = np.zeros((40, 50, 2), np.float32), np.ones((40, 50), bool)
    track = FaceTrack(every=3)
    track.advance(levels.shape, None, None)
    assert track.due
    track.detected(levels, 2)
    for _ in range(2):
        track.advance(levels.shape, still, everywhere)
        assert not track.due and np.array_equal(track.levels, levels)
    track.advance(levels.shape, still, everywhere)
    assert track.due  # the third frame after the detection
    track.detected(levels, 2)
    occluded = everywhere.copy()
    occluded[10:20, 15:35] = False  # half the face
    track.advance(levels.shape, still, occluded)
    assert track.due


def test_a_detection_that_agrees_only_corrects_the_untrusted_pixels_one_that_does_not_replaces_the_face():
    levels = np.zeros((40, 50), np.uint8)
    levels[10:30, 15:35] = 1
    still, keep = np.zeros((40, 50, 2), np.float32), np.ones((40, 50), bool)
    keep[:, 30:] = False
    track = FaceTrack(every=1)
    track.advance(levels.shape, None, None)
    track.detected(levels, 2)
    track.advance(levels.shape, still, keep)
    nearby = np.zeros_like(levels)
    nearby[11:31, 16:36] = 1  # one pixel off: only its untrusted columns are taken
    merged = track.detected(nearby, 2)
    assert np.array_equal(merged[:, :30], levels[:, :30]) and np.array_equal(merged[:, 30:], nearby[:, 30:])
    track.advance(levels.shape, still, keep)
    elsewhere = np.zeros_like(levels)
    elsewhere[0:12, 0:12] = 1
    assert np.array_equal(track.detected(elsewhere, 2), elsewhere)


def test_a_portrait_sequence_detects_its_face_once_and_the_independent_render_on_every_frame(monkeypatch):
    calls = []
    original = face.face_masks
    monkeypatch.setattr(face, "face_masks", lambda rgb, **params: calls.append(1) or original(rgb, **params))
    frames = portrait_clip(4)
    graph = presets.load_preset("portrait")
    renderers = {}
    for coherence, detections in ((COHERENT, 1), (NO_COHERENCE, len(frames))):
        calls.clear()
        renderers[coherence] = renderer = SequenceRenderer(graph, coherence)
        outputs = [renderer.render(rgb) for rgb in frames]
        assert len(calls) == detections
        assert all(out.shape == frames[0].shape and np.isfinite(out).all() for out in outputs)
    (track,) = renderers[COHERENT].faces.values()
    assert track.levels.mean() > 0.03 and track.detections == 1  # the face, carried to the last frame
    assert renderers[NO_COHERENCE].faces == {}


def test_a_portraits_detail_levels_are_carried_with_its_face_laid_on_top():
    from mixmedia.engine.temporal import warp
    from mixmedia.nodes.apps.sequence import Coherence, carried_clusters

    graph = presets.load_preset("portrait")
    assert carried_clusters(graph) == ["cluster"]
    frames = portrait_clip(6)
    changed = {}
    for carried in (True, False):
        renderer = SequenceRenderer(graph, Coherence(levels=carried, carry=False, anchor=False))
        levels, around = [], renderer._around

        def seen(node_id, inputs, run):  # the Cluster node's levels as the graph downstream gets them
            outputs = around(node_id, inputs, run)
            if node_id == "cluster":
                levels.append(outputs["levels"])
            return outputs

        renderer._around = seen
        for frame in frames:
            renderer.render(frame)
        assert len(levels) == len(frames) and all(
            level.face_level and (level.labels >= level.face_level).any() for level in levels)
        fractions = []
        for t in range(1, len(frames)):
            forward = optical_flow(frames[t - 1], frames[t])
            keep = trusted(forward, optical_flow(frames[t], frames[t - 1]))
            followed = warp(levels[t].labels, forward, "nearest")
            last = levels[t - 1].labels
            inside = cv2.erode(last, np.ones((5, 5), np.uint8)) == cv2.dilate(last, np.ones((5, 5), np.uint8))
            detail = keep & inside & (last < levels[t - 1].face_level)  # away from the edges of levels and the face
            fractions.append(np.mean(followed[detail] != last[detail]))
        changed[carried] = np.mean(fractions)
    print(f"levels changed along the flow: carried {changed[True]:.4f}, fitted each frame {changed[False]:.4f}")
    assert changed[True] < 0.3 * changed[False]  # measured 0.0012 against 0.0092
