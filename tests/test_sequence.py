"""Sequences and video: one output per frame in order, a video kept a video, coherence that measurably lowers the
warping error, and bad input refused in one line with nothing written.

The clip is a synthetic camera pan and zoom over skimage's astronaut (a real photo), small so the tests stay light.
"""

import shutil
import sys
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.engine.filters import FILTERS as FILTERS_REGISTERED
from mixmedia.engine.temporal import camera_move, optical_flow, trusted, warp, warping_error
from mixmedia.nodes.apps import cli
from mixmedia.nodes import standard_graph
from mixmedia.nodes.apps.sequence import COHERENT, NO_COHERENCE, SequenceRenderer

sys.path.insert(0, str(Path(__file__).parent))  # the tests' own video helpers (pytest imports with importlib)
from video_clips import probe, write_clip  # noqa: E402

FILTERS = "watercolor,oil,cartoon"


def run(*args):
    return cli.main([str(a) for a in args])


def clip(frames=6, size=(160, 120)):
    return camera_move(data.astronaut().astype(np.float32) / 255.0, frames, size, pan=(2.5, 1.0))


def to_bgr8(rgb):
    return np.clip(rgb[..., ::-1] * 255 + 0.5, 0, 255).astype(np.uint8)


@pytest.fixture()
def frames_folder(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for number, frame in enumerate(clip()):  # written out of order: the sequence is read in name order
        cv2.imwrite(str(folder / f"shot_{number:03d}.png"), to_bgr8(frame))
    return folder


@pytest.fixture()
def video(tmp_path):
    path = tmp_path / "clip.mp4"
    write_clip(path, clip(5), rate=Fraction(25, 2))
    return path


def test_a_sequence_renders_one_output_per_frame_in_name_order(tmp_path, frames_folder):
    paths = sorted(frames_folder.glob("*.png"))
    out = tmp_path / "out"
    assert run("render", *reversed(paths), "-o", out, "--sequence", "--filters", FILTERS) == 0
    assert sorted(p.name for p in out.iterdir()) == [p.name for p in paths]
    inputs = [cv2.imread(str(p)).astype(np.float32) for p in paths]
    for number, path in enumerate(paths):
        rendered = cv2.imread(str(out / path.name)).astype(np.float32)
        assert rendered.shape == inputs[number].shape
        distances = [np.abs(rendered - frame).mean() for frame in inputs]
        assert int(np.argmin(distances)) == number  # each output is the painting of its own frame
        assert distances[number] > 2  # and painted, not a copy


def test_a_video_in_gives_a_video_out_with_its_frame_count_size_and_rate(tmp_path, video):
    out = tmp_path / "out.mp4"
    assert run("render", video, "-o", out, "--filters", FILTERS) == 0
    written = probe(out)
    assert (written["codec"], written["pix_fmt"]) == ("h264", "yuv420p")  # what browsers and QuickTime play
    assert written["rate"] == Fraction(25, 2) and written["size"] == (160, 120) and len(written["frames"]) == 5
    source = probe(video)["frames"]
    for number, frame in enumerate(written["frames"]):  # each frame the painting of its own
        distances = [np.abs(frame.astype(float) - s).mean() for s in source]
        assert int(np.argmin(distances)) == number and distances[number] > 2
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary left


def test_stages_of_a_sequence_are_written_a_folder_per_frame(tmp_path, frames_folder):
    stages = tmp_path / "stages"
    assert run("render", frames_folder, "-o", tmp_path / "out", "--sequence", "--filters", FILTERS, "--stages", stages) == 0
    frames = sorted(frames_folder.glob("*.png"))
    assert sorted(p.name for p in stages.iterdir()) == [p.stem for p in frames]
    names = sorted(p.name for p in (stages / frames[0].stem).iterdir())
    assert len(names) > 8 and all(sorted(p.name for p in (stages / f.stem).iterdir()) == names for f in frames)
    for frame in frames:  # each frame's stages are its own: its photo stage is the frame
        photo = cv2.imread(str(stages / frame.stem / names[0])).astype(int)
        assert names[0].endswith("photo-image.png") and np.abs(photo - cv2.imread(str(frame)).astype(int)).max() <= 1


def test_a_sequences_stages_hold_its_muted_nodes_and_a_held_frame_after_a_resume(tmp_path, frames_folder):
    from mixmedia.nodes.apps.rendering import stage_names

    frames = sorted(frames_folder.glob("*.png"))
    cv2.imwrite(str(frames[3]), cv2.imread(str(frames[2])))  # frame 3 holds frame 2
    out, stages = tmp_path / "out", tmp_path / "stages"
    args = ("render", frames_folder, "-o", out, "--sequence", "--filters", FILTERS, "--mute", "paint0", "--resume")
    assert run(*args, "--stages", stages) == 0
    muted = next(name for name, node_id, _ in stage_names(standard_graph(FILTERS.split(","))) if node_id == "paint0")
    assert all((stages / f.stem / muted).is_file() for f in frames)  # the muted node's stage: what it passes on
    for frame in frames[3:]:
        (out / frame.name).unlink()
    shutil.rmtree(stages / frames[3].stem)
    assert run(*args, "--stages", stages) == 0  # resumed on the held frame
    assert sorted(p.name for p in (stages / frames[3].stem).iterdir()) == sorted(p.name for p in (stages / frames[2].stem).iterdir())


def bgr(path):
    return cv2.imread(str(path))[..., ::-1].astype(np.float32) / 255


def test_a_resumed_sequence_renders_only_the_frames_not_yet_done_and_goes_on_from_the_last(tmp_path, frames_folder, capsys):
    out, whole = tmp_path / "out", tmp_path / "whole"
    frames = sorted(frames_folder.glob("*.png"))
    assert run("render", frames_folder, "-o", out, "--sequence", "--filters", FILTERS, "--resume") == 0
    assert run("render", frames_folder, "-o", whole, "--sequence", "--filters", FILTERS) == 0
    assert all(np.array_equal(bgr(out / f.name), bgr(whole / f.name)) for f in frames)  # written as it goes, the same frames
    assert not [p for p in whole.iterdir() if p.name.startswith(".")]  # without --resume: the frames and nothing else
    kept = {f.name: (out / f.name).stat().st_mtime_ns for f in frames[:3]}
    for frame in frames[3:]:  # the render was stopped after 3 frames
        (out / frame.name).unlink()
    capsys.readouterr()
    assert run("render", frames_folder, "-o", out, "--sequence", "--filters", FILTERS, "--resume") == 0
    assert "the opening 3 frame(s) were already rendered" in capsys.readouterr().err
    assert {name: (out / name).stat().st_mtime_ns for name in kept} == kept  # not rendered again
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [f.name for f in frames]
    inputs = [bgr(f) for f in frames]
    resumed = warping_error([bgr(out / f.name) for f in frames[2:4]], inputs[2:4])  # the pair across the stop
    per_frame = tmp_path / "per_frame"
    assert run("render", frames_folder, "-o", per_frame, "--sequence", "--filters", FILTERS, "--no-coherence") == 0
    independent = warping_error([bgr(per_frame / f.name) for f in frames[2:4]], inputs[2:4])
    with capsys.disabled():
        print(f"E_warp across the stop: resumed {resumed:.5f}, frames rendered each on its own {independent:.5f}")
    assert resumed < 0.5 * independent
    first_resumed = bgr(out / frames[3].name)  # its own marks blended with the carried ones, keeping their contrast
    assert fine_contrast([first_resumed]) > 0.95 * fine_contrast([bgr(whole / frames[3].name)])

    cv2.imwrite(str(frames[1]), cv2.imread(str(frames[1]))[::-1])  # a frame changed: it and every frame after it again
    assert run("render", frames_folder, "-o", out, "--sequence", "--filters", FILTERS, "--resume") == 0
    assert "the opening 1 frame(s) were already rendered" in capsys.readouterr().err
    assert (out / frames[0].name).stat().st_mtime_ns == kept[frames[0].name]
    assert (out / frames[1].name).stat().st_mtime_ns != kept[frames[1].name]


def test_a_video_is_not_resumed(tmp_path, video, capsys):
    assert run("render", video, "-o", tmp_path / "out.mp4", "--resume") == 2
    assert "a video is written whole" in capsys.readouterr().err and not list(tmp_path.glob("out*"))


def test_no_coherence_differs_from_the_coherent_run(tmp_path, frames_folder):
    coherent, independent = tmp_path / "coherent", tmp_path / "independent"
    assert run("render", frames_folder, "-o", coherent, "--sequence", "--filters", FILTERS) == 0
    assert run("render", frames_folder, "-o", independent, "--sequence", "--no-coherence", "--filters", FILTERS) == 0
    last = sorted(p.name for p in coherent.iterdir())[-1]
    a, b = (cv2.imread(str(folder / last)).astype(int) for folder in (coherent, independent))
    assert np.abs(a - b).mean() > 1


def fine_contrast(images):
    return np.mean([np.std(image - cv2.GaussianBlur(image, (0, 0), 1.5)) for image in images])


def test_coherence_brings_the_warping_error_near_the_inputs_own_without_blurring_the_painting_away():
    from skimage.metrics import structural_similarity

    frames = clip(8, (200, 150))
    graph = standard_graph(FILTERS.split(","))
    renders = {}
    for name, mode in (("independent", NO_COHERENCE), ("coherent", COHERENT)):
        renderer = SequenceRenderer(graph, mode)
        renders[name] = [renderer.render(frame) for frame in frames]
    renders["other seeds"] = [SequenceRenderer(reseeded(graph), NO_COHERENCE).render(frame) for frame in frames]
    floor = warping_error(frames, frames)
    independent, coherent = (warping_error(renders[name], frames) for name in ("independent", "coherent"))
    assert floor < coherent < 2 * floor and coherent < 0.4 * independent  # measured 1.44× the input's, 0.05× per-frame
    assert fine_contrast(renders["coherent"]) > 0.9 * fine_contrast(renders["independent"])  # the marks are as sharp (measured 0.99×)
    similarity = {name: np.mean([structural_similarity(a, b, channel_axis=2, data_range=1.0)
                                 for a, b in zip(renders[name], renders["independent"])]) for name in ("coherent", "other seeds")}
    # marks that move with the scene are not where the per-frame render's stay on the screen: the coherent render is as
    # like the per-frame one as a painting of the same frames with other marks, not more (measured 0.67 and 0.62)
    assert similarity["coherent"] > similarity["other seeds"]


def reseeded(graph, seed=7):
    import copy

    from mixmedia.nodes.node_types import NODE_TYPES

    graph = copy.deepcopy(graph)
    for node in graph.nodes.values():
        if any(p.name == "seed" for p in NODE_TYPES[node.type].params):
            node.params["seed"] = seed
    return graph


def test_an_anchored_layer_moves_with_the_scene_keeps_its_contrast_and_its_anchors_bounded():
    from mixmedia.engine import filters
    from mixmedia.engine.params import scale_lengths
    from mixmedia.engine.temporal import AnchoredLayers

    frames = clip(12, (200, 150))
    oil = filters.get("oil")
    values = scale_lengths(oil.params, oil.defaults(), frames[0].shape)  # the frame's lengths, kept on its crops
    paint = lambda image: oil.paint(image, values)
    layers = AnchoredLayers(max_anchors=4)
    fresh, carried, previous = [], [], None
    for frame in frames:
        back = None if previous is None else optical_flow(frame, previous)
        keep = None if previous is None else trusted(back, optical_flow(previous, frame))
        layers.advance(frame.shape[:2], back, keep)
        fresh.append(paint(frame))
        carried.append(layers.carry("oil", frame, paint))
        assert layers.anchor_count <= 5  # past 4 anchors the layer becomes one
        previous = frame
    floor = warping_error(frames, frames)
    assert warping_error(carried, frames) < 2.5 * floor < 0.1 * warping_error(fresh, frames)  # measured 2.0× and 32×
    assert fine_contrast(carried) > 0.95 * fine_contrast(fresh)


def test_a_layer_is_painted_on_crops_around_its_new_pixels_alone():
    from mixmedia.engine.temporal import painted_around, repaint_boxes

    new = np.zeros((300, 400), bool)
    new[:, 392:] = True  # the strip a pan uncovers
    new[120:126, 58:64] = True  # an occlusion, at the edge of its square
    covered = np.zeros_like(new)
    boxes = repaint_boxes(new)
    for y0, y1, x0, x1 in boxes:
        covered[y0:y1, x0:x1] = True
    assert len(boxes) == 2 and covered[new].all() and covered.mean() < 0.25  # only the squares that hold a new pixel

    source = cv2.resize(data.astronaut().astype(np.float32) / 255.0, (400, 300))
    crops = []

    def blur(image):  # reaches 6 px, less than the halo beyond the ring kept: a crop's painting is the whole one's there
        crops.append(image.shape[0] * image.shape[1])
        return cv2.GaussianBlur(image, (0, 0), 1.5)

    fresh = painted_around(source, new, blur)
    near = cv2.dilate(new.view(np.uint8), np.ones((9, 9), np.uint8)).view(bool)  # what bicubic sampling there reads
    assert np.abs(fresh - cv2.GaussianBlur(source, (0, 0), 1.5))[near].max() < 1e-6
    assert len(crops) == 2 and sum(crops) < 0.5 * new.size
    assert not fresh[~cv2.dilate(covered.view(np.uint8), np.ones((9, 9), np.uint8)).view(bool)].any()
    crops.clear()
    assert np.array_equal(painted_around(source, np.ones_like(new), blur), cv2.GaussianBlur(source, (0, 0), 1.5))
    assert crops == [new.size]  # a frame new everywhere is painted at once


@pytest.fixture(scope="module")
def still_and_elsewhere():
    still = cv2.resize(data.astronaut().astype(np.float32) / 255.0, (480, 360))
    elsewhere = still.copy()
    elsewhere[150:200, 200:260] = [0.2, 0.5, 0.9]  # something new in the frame, away from the pixels judged
    new = np.zeros(still.shape[:2], bool)
    new[60:90, 100:140] = new[250:280, 330:370] = True
    return still, elsewhere, new


@pytest.mark.parametrize("name", sorted(FILTERS_REGISTERED))
def test_a_filter_is_painted_on_crops_only_where_that_keeps_the_marks_a_whole_painting_keeps(still_and_elsewhere, name):
    """A crop must paint the new pixels as the whole frame paints them (within 1/255), or the whole painting must itself
    change there with the rest of the frame (strokes in one random sequence): then a still camera keeps no marks that a
    crop would break. ``FilterSpec.crops`` says which, and this holds it to it."""
    from mixmedia.engine import filters
    from mixmedia.engine.params import scale_lengths
    from mixmedia.engine.temporal import painted_around

    still, elsewhere, new = still_and_elsewhere
    spec = filters.get(name)
    values = scale_lengths(spec.params, spec.defaults(), still.shape)
    paint = lambda image: spec.paint(image, values)
    whole = paint(still)
    cropped = np.abs(painted_around(still, new, paint) - whole)[new].mean()
    disturbed = np.abs(paint(elsewhere) - whole)[new].mean()
    assert spec.crops == (cropped <= 1 / 255 or cropped <= 5 * disturbed), (cropped, disturbed)


def test_an_anchored_layer_takes_the_light_of_each_frame_and_keeps_its_marks():
    from mixmedia.engine import filters
    from mixmedia.engine.params import scale_lengths
    from mixmedia.engine.temporal import AnchoredLayers

    still = clip(1, (200, 150))[0]
    frames = [still * (1 - 0.04 * t) for t in range(8)]  # the light dims, nothing moves
    oil = filters.get("oil")
    values = scale_lengths(oil.params, oil.defaults(), still.shape)
    paint = lambda image: oil.paint(image, values)
    layers, no_tone = AnchoredLayers(), AnchoredLayers(tone_scale=0)
    still_flow, trusted_everywhere = np.zeros((150, 200, 2), np.float32), np.ones((150, 200), bool)
    for t, frame in enumerate(frames):
        for anchored in (layers, no_tone):
            anchored.advance(frame.shape[:2], still_flow if t else None, trusted_everywhere if t else None)
        toned, untoned = layers.carry("oil", frame, paint), no_tone.carry("oil", frame, paint)
    fresh = paint(frames[-1])
    assert abs(toned.mean() - fresh.mean()) < 0.1 * abs(untoned.mean() - fresh.mean())  # dimmed with the frame
    detail = lambda image: image - cv2.GaussianBlur(image, (0, 0), 3)
    first = paint(frames[0])
    assert np.corrcoef(detail(toned).ravel(), detail(first).ravel())[0, 1] > 0.9  # the first frame's marks, not new ones


def test_the_flow_and_its_trust_on_a_known_shift():
    frames = camera_move(data.astronaut().astype(np.float32) / 255.0, 2, (200, 150), pan=(3.0, 2.0), zoom=0.0)
    flow = optical_flow(frames[0], frames[1])
    keep = trusted(flow, optical_flow(frames[1], frames[0]))
    assert 0.8 < keep.mean() < 1.0  # the strip that leaves the frame is not trusted
    assert np.median(flow[keep], axis=0) == pytest.approx([-3.0, -2.0], abs=0.25)
    assert np.abs(warp(frames[1], flow) - frames[0])[keep].mean() < 0.02


def test_bad_sequences_and_videos_give_one_line_and_exit_2(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    broken = tmp_path / "broken.mp4"
    broken.write_bytes(b"not a video at all")
    cases = [(empty, tmp_path / "out", "the sequence is empty"), (broken, tmp_path / "out.mp4", "cannot read this video"),
             (tmp_path / "missing.mp4", tmp_path / "out.avi", "no such video")]
    for source, target, message in cases:
        assert run("render", source, "-o", target, "--sequence") == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and message in lines[0] and str(source) in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.mp4", "empty"]


def test_frames_of_different_sizes_are_refused_with_nothing_written(tmp_path, frames_folder, capsys):
    odd = frames_folder / "shot_999.png"
    cv2.imwrite(str(odd), to_bgr8(clip(1, (120, 90))[0]))
    for target in (tmp_path / "out", tmp_path / "out.avi"):
        assert run("render", frames_folder, "-o", target, "--sequence", "--no-coherence", "--filters", "none,oil") == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and "shot_999.png" in lines[0] and "one size" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames"]


def test_a_frame_range_of_a_shot_renders_from_a_blend_file_as_mixmedia_renders_it(bpy, tmp_path, frames_folder):
    import os
    import subprocess
    import sys

    from mixmedia.addon.convert import new_tree, tree_to_graph
    from mixmedia.nodes.apps.sequence import render_sequence

    bpy.ops.wm.read_factory_settings(use_empty=True)
    tree = new_tree(standard_graph(["watercolor", "oil"]), "painting")
    blend = tmp_path / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(tmp_path / "user")}

    def addon_render(*args):
        return subprocess.run([sys.executable, "-m", "mixmedia.addon.render", str(blend), "-i", str(frames_folder), *map(str, args)],
                              env=env, capture_output=True, text=True, timeout=300)

    script = addon_render("-o", tmp_path / "blend", "--sequence", "--frame-range", 2, 4)
    assert script.returncode == 0, script.stderr
    paths = sorted(frames_folder.glob("*.png"))
    render_sequence(tree_to_graph(tree)[0], [str(p) for p in paths[1:4]], tmp_path / "library")
    assert sorted(p.name for p in (tmp_path / "blend").iterdir()) == [p.name for p in paths[1:4]]
    for path in paths[1:4]:
        assert np.array_equal(cv2.imread(str(tmp_path / "blend" / path.name)), cv2.imread(str(tmp_path / "library" / path.name)))
    resumed = tmp_path / "resumed"
    assert addon_render("-o", resumed, "--sequence", "--frame-range", 2, 4, "--resume").returncode == 0
    (resumed / paths[3].name).unlink()  # the farm's task was stopped before its last frame
    again = addon_render("-o", resumed, "--sequence", "--frame-range", 2, 4, "--resume")
    assert again.returncode == 0 and "the opening 2 frame(s) were already rendered" in again.stderr
    assert np.array_equal(cv2.imread(str(resumed / paths[1].name)), cv2.imread(str(tmp_path / "library" / paths[1].name)))
    bad = addon_render("-o", tmp_path / "none", "--sequence", "--frame-range", 9, 12)
    assert bad.returncode == 2 and "frame range 9–12 holds none of its 6 frames" in bad.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "none").exists()


def test_a_held_frame_repeats_the_last_render_without_running_the_graph(monkeypatch):
    from mixmedia.nodes import executor

    runs = []
    original = executor.Executor.run
    monkeypatch.setattr(executor.Executor, "run", lambda self, *args, **kwargs: runs.append(1) or original(self, *args, **kwargs))
    first, second = clip(2)
    renderer = SequenceRenderer(standard_graph(FILTERS.split(",")), COHERENT)
    outputs = [renderer.render(frame) for frame in (first, first.copy(), second)]
    assert len(runs) == 2 and np.array_equal(outputs[0], outputs[1]) and outputs[1] is not outputs[0]
    assert np.abs(outputs[2] - outputs[1]).mean() > 0.01  # the next frame is painted as usual
