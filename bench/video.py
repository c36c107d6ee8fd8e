"""Temporal coherence of sequence renders, by Lai et al.'s warping error (``python bench/video.py``).

Four clips, all synthetic motion of real photos, 24 frames of 400×300 unless told otherwise: ``pan``, a camera
pan and zoom (3.5 px, 1.5 px and 0.5 % per frame, sub-pixel, bilinear) over skimage's astronaut; ``zoom``, the
camera zooming in 1 % per frame on the middle of skimage's chelsea (every pixel moves, by its distance from the
middle); ``object``, skimage's coffee cup (an elliptical cut-out) sliding 6 px per frame over scikit-learn's
china.jpg, a still background, so part of the frame is occluded and uncovered on every frame; ``portrait``, the
pan's frames rendered with the portrait preset (a face level found by the Face Mask node), where a last line
compares the face mask's own E_warp carried along the flow (the default mode) and detected on every frame. E_warp
uses DIS flow on the *input* frames and Ruder et al.'s forward–backward mask (engine/temporal.py); the input's
own E_warp is the floor. Each mode is rendered once; printed: its E_warp, its ratio to the input's and to the
per-frame render's, its mean SSIM to the per-frame renders (coherence must not come from blurring the painting
away), its fine contrast (the standard deviation of the picture minus a 1.5 px Gaussian of it, mean over frames)
against the per-frame renders', and its median seconds per frame (and, for the default mode, timed frame by frame
in turn with a single-photo render, against which the target is set, in wall and in CPU seconds). The
per-frame modes: today's (the graph's fixed seeds on every frame) and one drawing new seeds on every frame; the
latter's SSIM is what a painting of the same frame with marks in other places gets, which is what marks that move
with the scene become to the per-frame render (whose marks stay put on the screen). On the camera clips, a last
row moves frame 0's per-frame render by the exact camera motion (bicubic): marks perfectly attached to the scene
and never repainted, what such marks score — their E_warp (the measure warps bilinearly, and a painting has more
fine detail than the photo) and their SSIM to the per-frame renders. Last, the targets for the default
mode, met or not.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time
from pathlib import Path

import numpy as np
from skimage import data
from skimage.metrics import structural_similarity

from mixmedia.engine.temporal import camera_matrix, camera_move, warping_error
from mixmedia.nodes import presets
from mixmedia.nodes.node_types import NODE_TYPES
from mixmedia.nodes.apps.sequence import COHERENT, NO_COHERENCE, Coherence, SequenceRenderer

PER_FRAME = "per-frame (today)"
DEFAULT = "(a)+(b)+(c)+(d) (default)"
MODES = {
    PER_FRAME: NO_COHERENCE,
    "(a) thresholds carried, (b) level hysteresis": Coherence(carry=False, anchor=False),
    "(a)+(b)+(c) render carried": Coherence(anchor=False),
    "(a)+(b)+(d) painted layers anchored": Coherence(carry=False),
    DEFAULT: COHERENT,
}
#: The targets for the default mode: E_warp at most these times the input's and the per-frame render's, SSIM.
FLOORS = {"x input": 2.0, "x per-frame": 0.4, "SSIM": 0.75, "x single render": 1.2}


PAN, PAN_ZOOM = (3.5, 1.5), 0.005


def clip(frames: int, width: int, height: int) -> list[np.ndarray]:
    photo = data.astronaut().astype(np.float32) / 255.0
    return camera_move(photo, frames, (width, height), PAN, PAN_ZOOM)


def zoom_matrix(t: int, width: int, height: int, rate: float = 0.01) -> np.ndarray:
    """The 2×3 affine map from frame 0 of :func:`zoom` to frame ``t``."""
    import cv2

    return cv2.getRotationMatrix2D((width / 2, height / 2), 0, (1 + rate) ** t)


def moving_object(frames: int, width: int, height: int, step: float = 6.0) -> list[np.ndarray]:
    """The coffee cup (an ellipse cut from skimage's coffee) sliding left to right over china.jpg, which stays still."""
    import cv2

    from mixmedia.nodes.apps.rendering import demo_photo

    background = cv2.imread(str(demo_photo()))[..., ::-1].astype(np.float32) / 255.0
    background = cv2.resize(background, (width, height), interpolation=cv2.INTER_AREA)
    cup = data.coffee()[40:340, 160:500].astype(np.float32) / 255.0
    cup = cv2.resize(cup, (int(height * 0.7 * cup.shape[1] / cup.shape[0]), int(height * 0.7)), interpolation=cv2.INTER_AREA)
    mask = np.zeros(cup.shape[:2], np.float32)
    cv2.ellipse(mask, (cup.shape[1] // 2, cup.shape[0] // 2), (cup.shape[1] // 2 - 2, cup.shape[0] // 2 - 2), 0, 0, 360, 1.0, -1)
    mask = cv2.GaussianBlur(mask, (0, 0), 1.0)
    views = []
    for t in range(frames):
        place = np.float32([[1, 0, 10 + step * t], [0, 1, height * 0.15]])
        layer = cv2.warpAffine(cup, place, (width, height), flags=cv2.INTER_LINEAR)
        alpha = cv2.warpAffine(mask, place, (width, height), flags=cv2.INTER_LINEAR)[..., None]
        views.append(np.clip(alpha * layer + (1 - alpha) * background, 0, 1).astype(np.float32))
    return views


def zoom(frames: int, width: int, height: int, rate: float = 0.01) -> list[np.ndarray]:
    """The camera zooming in by ``rate`` per frame on the middle of skimage's chelsea (bilinear, sub-pixel)."""
    import cv2

    photo = cv2.resize(data.chelsea().astype(np.float32) / 255.0, (width, height), interpolation=cv2.INTER_AREA)
    views = []
    for t in range(frames):
        views.append(np.clip(cv2.warpAffine(photo, zoom_matrix(t, width, height, rate), (width, height), flags=cv2.INTER_LINEAR,
                                            borderMode=cv2.BORDER_REFLECT), 0, 1).astype(np.float32))
    return views


CLIPS = {"pan": clip, "zoom": zoom, "object": moving_object, "portrait": clip}
#: The graph of a clip, from the filters asked for (the portrait clip has its preset's).
CLIP_GRAPHS = {"portrait": lambda filters: presets.load_preset("portrait")}
#: The exact camera motion of the camera clips: frame t's affine map from frame 0 (t, width, height -> 2×3).
CAMERA_MOTION = {"pan": lambda t, width, height: camera_matrix(t, PAN, PAN_ZOOM), "zoom": zoom_matrix}
MOVED = "frame 0's render moved by the exact camera"


def moved_with_the_camera(painting: np.ndarray, motion, frames: int) -> list[np.ndarray]:
    """``painting`` carried to every frame by the exact camera motion (bicubic): a painting whose marks are perfectly
    attached to the scene and never repainted, the least E_warp a painting of these marks can have here."""
    import cv2

    height, width = painting.shape[:2]
    return [np.clip(cv2.warpAffine(painting, motion(t, width, height), (width, height), flags=cv2.INTER_CUBIC,
                                   borderMode=cv2.BORDER_REFLECT), 0, 1) for t in range(frames)]


def reseeded(graph, frame: int):
    """``graph`` with every seed parameter set from the frame number (a new texture on every frame)."""
    graph = copy.deepcopy(graph)
    for node in graph.nodes.values():
        if any(p.name == "seed" for p in NODE_TYPES[node.type].params):
            node.params["seed"] = 1000 + frame
    return graph


def render_all(graph, frames, coherence, new_seeds=False, faces=None):
    """The renders of ``frames`` and the median seconds per frame; a carried face's mask of each frame is appended to
    ``faces`` (a list) if given."""
    renderer = SequenceRenderer(graph, coherence)
    outputs, seconds = [], []
    for number, rgb in enumerate(frames):
        if new_seeds:
            renderer.graph = reseeded(graph, number)
        start = time.perf_counter()
        outputs.append(renderer.render(rgb))
        seconds.append(time.perf_counter() - start)
        if faces is not None and renderer.faces:
            faces.append(next(iter(renderer.faces.values())).levels > 0)
    return outputs, statistics.median(seconds)


def detected_faces(graph, frames) -> list[np.ndarray]:
    """The mask of the graph's (first) Face Mask node detected on every frame on its own, as the node finds it."""
    from mixmedia.engine import face

    face_id = next(node.id for node in graph.nodes.values() if node.type == "face_mask")
    params = {name: value for name, value in graph.resolved_params(face_id).items() if name != "separate"}
    masks = [face.face_mask(rgb, **params) for rgb in frames]
    return [np.zeros(rgb.shape[:2], bool) if mask is None else mask for mask, rgb in zip(masks, frames)]


def interleaved_seconds(graph, frames, coherence) -> dict[str, tuple[float, float]]:
    """Median seconds per frame of a single-photo render and of ``coherence``'s, timed frame by frame in turn (on a
    shared machine the load drifts; timed in turn, both see the same): {"wall": (single, sequence), "CPU": (…)}. The
    process's CPU seconds (both threads) are what other work on the machine changes least."""
    from mixmedia.nodes.executor import Executor

    renderer = SequenceRenderer(graph, coherence)
    seconds = {"wall": ([], []), "CPU": ([], [])}

    def timed(render, which: int) -> None:
        wall, cpu = time.perf_counter(), time.process_time()
        render()
        seconds["wall"][which].append(time.perf_counter() - wall)
        seconds["CPU"][which].append(time.process_time() - cpu)

    for rgb in frames:
        timed(lambda: Executor().run(graph, rgb, retain=False), 0)
        timed(lambda: renderer.render(rgb), 1)
    # frame 0 has no flow to compute
    return {clock: (statistics.median(single[1:]), statistics.median(sequence[1:])) for clock, (single, sequence) in seconds.items()}


def mean_ssim(a, b) -> float:
    return float(np.mean([structural_similarity(x, y, channel_axis=2, data_range=1.0) for x, y in zip(a, b)]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--size", type=int, nargs=2, default=(400, 300), metavar=("W", "H"))
    parser.add_argument("--filters", nargs="+", default=["watercolor", "oil", "pencil"], help="one filter per level")
    parser.add_argument("--clips", nargs="+", choices=sorted(CLIPS), default=list(CLIPS))
    parser.add_argument("--modes", nargs="+", choices=list(MODES), default=list(MODES),
                        help=f"modes to render ({PER_FRAME!r} always is, as the reference)")
    parser.add_argument("--pictures", metavar="FOLDER", help="also save, for each clip, three consecutive frames of the "
                                                              "per-frame and the default renders side by side (<clip>.png), "
                                                              "and the default render as a video (<clip>.mp4)")
    args = parser.parse_args()
    for clip_name in args.clips:
        graph = CLIP_GRAPHS.get(clip_name, presets.standard_graph)(args.filters)
        print(f"clip {clip_name!r}: {args.frames} frames of {args.size[0]}x{args.size[1]}; graph {graph.description}")
        renders = table(graph, CLIPS[clip_name](args.frames, *args.size), args.modes, CAMERA_MOTION.get(clip_name))
        if args.pictures and DEFAULT in renders:
            save_frames(f"{args.pictures}/{clip_name}.png", renders[PER_FRAME], renders[DEFAULT])
        print()


def fine_contrast(images) -> float:
    """Mean over ``images`` of the standard deviation of each minus a 1.5 px Gaussian of it: how sharp the marks are."""
    import cv2

    return float(np.mean([np.std(image - cv2.GaussianBlur(image, (0, 0), 1.5)) for image in images]))


def save_frames(path: str, per_frame, coherent, first: int | None = None) -> None:
    """Three consecutive frames (from the middle of the clip), per-frame above and coherent below, at 1:1; and the
    coherent render whole as a video beside them (``<clip>.mp4``, H.264 as mixmedia writes it)."""
    from mixmedia.engine.io import images as imageio
    from mixmedia.engine.io.images import Picture
    from mixmedia.engine.io.video_writer import VideoWriter

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    first = len(coherent) // 2 if first is None else first
    rows = [np.hstack([frame for frame in renders[first:first + 3]]) for renders in (per_frame, coherent)]
    imageio.write(path, Picture(np.vstack(rows)))
    with VideoWriter(Path(path).with_suffix(".mp4"), 24) as video:
        for frame in coherent:
            video.write(frame)
        video.commit()


def table(graph, frames, modes, motion=None) -> dict:
    """Print the table of one clip; the renders of each mode by name."""
    floor = warping_error(frames, frames)
    print(f"{'mode':45s} {'E_warp':>9s} {'x input':>8s} {'x per-frame':>11s} {'SSIM to per-frame':>17s} "
          f"{'fine contrast x per-frame':>25s} {'s/frame':>8s} {'x per-frame':>11s}")
    print(f"{'input frames (floor)':45s} {floor:9.5f} {1:8.2f}")
    reference, reference_seconds = render_all(graph, frames, NO_COHERENCE)
    reference_error, reference_contrast = warping_error(reference, frames), fine_contrast(reference)
    rows = [("per-frame, new seeds every frame", NO_COHERENCE, True),
            *((name, MODES[name], False) for name in MODES if name in modes or name == PER_FRAME)]
    if motion:
        rows.append((MOVED, None, False))
    measured, renders, carried_faces = {}, {}, []
    for name, mode, new_seeds in rows:
        if name == MOVED:
            outputs, seconds = moved_with_the_camera(reference[0], motion, len(frames)), None
        elif name == PER_FRAME:
            outputs, seconds = reference, reference_seconds
        else:
            outputs, seconds = render_all(graph, frames, mode, new_seeds, carried_faces if name == DEFAULT else None)
        error = warping_error(outputs, frames)
        measured[name] = {"x input": error / floor, "x per-frame": error / reference_error, "SSIM": mean_ssim(outputs, reference)}
        row, renders[name] = measured[name], outputs
        print(f"{name:45s} {error:9.5f} {row['x input']:8.2f} {row['x per-frame']:11.2f} {row['SSIM']:17.3f} "
              f"{fine_contrast(outputs) / reference_contrast:25.2f} "
              + (f"{seconds:8.2f} {seconds / reference_seconds:11.2f}" if seconds is not None else ""))
    if carried_faces:
        as_float = lambda masks: [mask.astype(np.float32) for mask in masks]
        detected = warping_error(as_float(detected_faces(graph, frames)), frames)
        carried = warping_error(as_float(carried_faces), frames)
        print(f"face mask E_warp: carried along the flow {carried:.5f}, detected on every frame {detected:.5f} "
              f"({carried / detected:.2f}x)")
    if DEFAULT in measured:
        verdicts = [f"E_warp {measured[DEFAULT]['x input']:.2f}x input (floor <= {FLOORS['x input']})",
                    f"{measured[DEFAULT]['x per-frame']:.2f}x per-frame (floor <= {FLOORS['x per-frame']})",
                    f"SSIM {measured[DEFAULT]['SSIM']:.3f} (floor >= {FLOORS['SSIM']})"]
        met = [measured[DEFAULT]["x input"] <= FLOORS["x input"], measured[DEFAULT]["x per-frame"] <= FLOORS["x per-frame"],
               measured[DEFAULT]["SSIM"] >= FLOORS["SSIM"]]
        timings = interleaved_seconds(graph, frames, COHERENT)
        (single, coherent), (single_cpu, coherent_cpu) = timings["wall"], timings["CPU"]
        verdicts.append(f"s/frame {coherent:.2f} against {single:.2f} for a single photo, timed in turn: {coherent / single:.2f}x "
                        f"(CPU s {coherent_cpu:.2f} against {single_cpu:.2f}: {coherent_cpu / single_cpu:.2f}x) "
                        f"(floor <= {FLOORS['x single render']})")
        met.append(coherent / single <= FLOORS["x single render"])
        print("floors, default mode: " + "; ".join(f"{v}: {'met' if ok else 'MISSED'}" for v, ok in zip(verdicts, met)))
    return renders


if __name__ == "__main__":
    main()
