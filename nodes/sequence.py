"""Rendering image sequences and videos, frame by frame, coherent in time.

Frames come from image files (in name order) or a video (OpenCV's VideoCapture) and go to image files
in a folder or a video (VideoWriter: ``mp4v`` in .mp4, ``MJPG`` in .avi; frame rate and size kept).
Nothing is written until the last frame is done: frames go to temporary files renamed into place at
the end, a video to a temporary file beside its place; or, resumable, each frame as it is done, with a
fingerprint beside it (:func:`render_sequence`).

Coherence (:class:`Coherence`, on by default) keeps what a per-frame render recomputes from jumping:
the thresholds of each Cluster node's mixture are fitted on the first frame and carried forward
(smoothed over time); a pixel keeps the level it had (followed along the DIS flow) unless its detail
clearly crossed a threshold; every filter node's painting — its strokes, hatching, grain, canvas —
is attached to the scene (:class:`engine.temporal.AnchoredLayers`): a pixel samples the painting of
the frame it was last painted on, where the flow followed it back to, and is painted anew only where
the flow is not trusted (on crops around those pixels alone, where the filter allows it:
``FilterSpec.crops``), so marks move with what they depict and stay put where the camera is still;
a portrait's face (each Face Mask node) is detected on the first frame and followed along the flow,
detected again every few frames and where the flow under it is not trusted
(:class:`engine.face.track.FaceTrack`); last, the render is carried along the flow where the flow is
trusted.
"""

from __future__ import annotations

import os
import sys
import tempfile
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..engine import filters
from ..engine.runtime import machine
from ..engine.errors import MixmediaError
from .catalog import face_outputs, faces_on_top
from .graph import Graph
from .declaration import FILTER_PREFIX
from .sockets import LevelMap

#: Suffixes read and written as videos, and the codec each is written with.
VIDEO_CODECS = {".mp4": "mp4v", ".avi": "MJPG"}
#: Longest side of the copies of the frames the flow is computed on (the flow is then scaled up to the frame).
FLOW_SIDE = 800
#: Frame rate of a video made from image files.
FRAMES_PER_SECOND = 24.0


@dataclass(frozen=True)
class Coherence:
    """What a sequence carries from frame to frame; :data:`NO_COHERENCE` is the independent per-frame render."""

    levels: bool = True  # Cluster thresholds fitted on the first frame, carried forward and smoothed
    threshold_memory: float = 0.9  # share of the last frame's thresholds in this frame's
    hysteresis: float = 0.25  # a pixel changes level only past a threshold by this fraction of it (where the flow holds)
    carry: bool = True  # the last render carried along the flow where it is trusted
    carry_memory: float = 0.6  # share of the carried render in a trusted pixel
    anchor: bool = True  # each filter's painting attached to the scene by the flow, painted anew where it is not trusted
    tone_scale: float = 16.0  # px: an anchored painting moved by the base of how its source changed (light and colour)
    faces: bool = True  # a Face Mask node's face levels carried along the flow (engine.face.track), re-detected now and then
    face_every: int = 12  # frames between detections of a carried face (sooner where the flow under it is not trusted)


COHERENT = Coherence()
NO_COHERENCE = Coherence(levels=False, hysteresis=0.0, carry=False, anchor=False, faces=False)


class SequenceRenderer:
    """Renders the frames of one sequence in order, carrying state from each frame to the next."""

    def __init__(self, graph: Graph, coherence: Coherence = COHERENT, preview: bool = False, images: dict | None = None,
                 stages: bool = False):
        self.graph, self.images = graph, images
        self.coherence = coherence
        self.preview = preview
        self.clusters = carried_clusters(graph) if coherence.levels else []
        self._face_nodes = carried_faces(graph) if coherence.faces else []
        self._keeps_stages = stages
        self._start_afresh()

    def _start_afresh(self) -> None:
        """No frame carried yet: the state a sequence starts from."""
        from ..engine.face.track import FaceTrack

        self.faces = {node_id: FaceTrack(self.coherence.face_every) for node_id in self._face_nodes}
        self._input = self._output = None
        self._flow_copy = None  # the last frame's grey copy the flow is computed on (temporal.flow_copy)
        self._followed = False  # the last frame is one rendered earlier (follow): its marks are not this one's
        self._breaks: dict[str, np.ndarray] = {}
        self._layers = None  # the level maps and the filters' paintings attached to the scene (temporal.AnchoredLayers)
        self.stages: dict | None = {} if self._keeps_stages else None  # node id -> outputs on the last frame (--stages)

    def render(self, rgb: np.ndarray) -> np.ndarray:
        """The rendering of the next frame (float32 H×W×3). A coherent sequence renders a frame that repeats the last
        one exactly (a held frame) as the last one, without running the graph."""
        from ..engine import temporal
        from .executor import Executor

        if self._input is not None and self._input.shape != rgb.shape:
            raise MixmediaError(f"frame of {rgb.shape[1]}×{rgb.shape[0]} pixels after frames of "
                                f"{self._input.shape[1]}×{self._input.shape[0]}: a sequence keeps one size")
        coherent = self.clusters or self.faces or self.coherence.carry or self.coherence.anchor
        if coherent and self._input is not None and np.array_equal(rgb, self._input) and self.stages != {}:
            return self._output.copy()  # (with stages asked for, a frame held from one rendered earlier is rendered)
        back_flow, keep = self._motion(rgb) if coherent else (None, None)
        if self.clusters or self.coherence.anchor:
            self._layers = self._layers or temporal.AnchoredLayers(tone_scale=self.coherence.tone_scale)
            self._layers.advance(rgb.shape[:2], back_flow, keep)
        given = {}
        for face_id, track in self.faces.items():
            track.advance(rgb.shape[:2], back_flow, keep)
            if not track.due:
                given[face_id] = face_outputs(track.levels, track.count)
        around = self._around if self.clusters or self.coherence.anchor or self.faces else None
        if self.stages is not None:
            self.stages = dict(given)
            around = self._recording(around)
        output = Executor().run(self.graph, rgb, preview=self.preview, retain=False, given=given, around=around,
                                images=self.images).output
        if self.stages is not None:
            self._add_muted_stages()
        if back_flow is not None and self.coherence.carry:
            output = temporal.carry_forward(self._output, output, back_flow, keep, self.coherence.carry_memory,
                                            shared_marks=self.coherence.anchor and not self._followed)
        self._input, self._output, self._followed = rgb, output, False
        return output

    def follow(self, rgb: np.ndarray, rendered: np.ndarray) -> None:
        """Go on from a frame rendered earlier (a resumed sequence): ``rgb`` and its rendering ``rendered`` are carried
        into the next frame as if just rendered; the levels, the paintings and the face start afresh from there (so
        the next frame's marks are not the carried ones: it blends them keeping their contrast)."""
        from ..engine import temporal

        self._start_afresh()
        self._input, self._output, self._followed = rgb, rendered, True
        self._flow_copy = temporal.flow_copy(rgb, FLOW_SIDE)

    def _add_muted_stages(self) -> None:
        """The outputs of the muted nodes, passed on from their inputs (the executor runs no hook for them)."""
        from .executor import passed_on
        from .node_types import NODE_TYPES

        for node_id in self.graph.order():
            node = self.graph.nodes[node_id]
            if node.muted and all(source in self.stages for source, _ in node.inputs.values()):
                self.stages[node_id] = passed_on(node, NODE_TYPES[node.type], self.stages)

    def _recording(self, around):
        """``around`` (or a node's own run) that also keeps each node's outputs in :attr:`stages`."""
        def recorded(node_id: str, inputs: dict, run) -> dict:
            self.stages[node_id] = outputs = around(node_id, inputs, run) if around else run(inputs)
            return outputs

        return recorded

    def _motion(self, rgb: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The flow from this frame back to the last and where it is trusted (none on the first frame), from small grey
        copies of the two (this frame's is kept for the next pair)."""
        from ..engine import temporal

        flow_copy = temporal.flow_copy(rgb, FLOW_SIDE)
        previous, self._flow_copy = self._flow_copy, flow_copy
        if previous is None:
            return None, None
        return temporal.motion(previous, flow_copy, rgb.shape[:2])

    def _around(self, node_id: str, inputs: dict, run) -> dict:
        """A carried Cluster node's levels (:meth:`_levels`); a filter node's painting attached to the scene, painted
        only where the frame is new (:class:`engine.temporal.AnchoredLayers`); a carried face's detection reconciled
        with its track (:class:`engine.face.track.FaceTrack`); other nodes run as they are."""
        if node_id in self.clusters:
            return {"levels": self._levels(node_id, inputs["detail"], inputs.get("faces"))}
        if node_id in self.faces:
            faces = run(inputs)["faces"]
            return face_outputs(self.faces[node_id].detected(faces.labels, faces.count), self.faces[node_id].count)
        if not self.coherence.anchor or not self.graph.nodes[node_id].type.startswith(FILTER_PREFIX):
            return run(inputs)
        paint = lambda image: run({**inputs, "image": image})["image"]
        node = self.graph.nodes[node_id]
        crops = filters.get(node.type[len(FILTER_PREFIX):]).crops
        source = "{}.{}".format(*node.inputs["image"])  # the socket the filter reads: layers of one source share it
        return {"image": self._layers.carry(node_id, inputs["image"], paint, crops, source)}

    def _levels(self, cluster_id: str, detail: np.ndarray, faces: LevelMap | None) -> LevelMap:
        """The levels of one Cluster node for this frame, as the node makes them (its ``faces``, if any, on top) but with
        the thresholds carried forward, and each pixel's detail level held where the flow is trusted."""
        from ..engine import temporal

        params = self.graph.resolved_params(cluster_id)
        count = params["count"]
        on_face = faces.labels > 0 if faces is not None and faces.labels.any() else None
        if on_face is not None and on_face.all():  # nothing but face: no detail levels to fit (as the node has none)
            return faces_on_top(np.zeros(detail.shape, np.uint8), count, faces)
        fitted = temporal.level_breaks(detail if on_face is None else detail[~on_face], count, params["seed"])
        breaks = self._breaks[cluster_id] = temporal.smoothed_breaks(self._breaks.get(cluster_id), fitted,
                                                                     self.coherence.threshold_memory)
        previous = self._layers.carried(cluster_id, np.zeros(detail.shape, np.uint8), "nearest")
        labels = temporal.assign_levels(detail, breaks, previous, ~self._layers.repainted, self.coherence.hysteresis)
        self._layers.paint(cluster_id, labels)
        return LevelMap(labels, count) if on_face is None else faces_on_top(labels, count, faces)


class FrameFiles:
    """A sequence painted one frame file at a time, as the frames arrive (a Blender render writing an animation): each
    frame is read, painted by a :class:`SequenceRenderer` that carries the state of the frame before, and written
    atomically at once. The frames painted in order are those :func:`render_sequence` paints from the same files; a
    frame that does not follow the last one (by ``step``) starts the sequence afresh."""

    def __init__(self, graph: Graph, coherence: Coherence = COHERENT, images: dict | None = None, step: int = 1):
        self.graph, self.coherence, self.images, self.step = graph, coherence, images, step
        self._renderer: SequenceRenderer | None = None
        self._next: int | None = None  # the number of the frame that continues the sequence

    def render(self, number: int, source, target) -> Path:
        """Paint frame ``number``, read from the image file ``source``, into the image file ``target`` (its alpha kept)."""
        from ..engine.io import images as imageio
        from ..engine.io.images import Picture

        if number != self._next:
            self._renderer = SequenceRenderer(self.graph, self.coherence, images=self.images)
        picture = imageio.read(source)
        try:
            rendered = self._renderer.render(picture.rgb)
        except MixmediaError as error:
            raise MixmediaError(f"{source}: frame {number}: {error}") from None
        written = imageio.write(target, Picture(rendered, alpha=picture.alpha, bits=picture.bits))
        self._next = number + self.step
        return written


def carried_clusters(graph: Graph) -> list[str]:
    """The Cluster nodes whose levels a sequence can carry forward: those fed by a Detail Map node of the photo (a
    portrait's among them: its face, carried on its own by :func:`carried_faces`, is laid over the carried levels)."""
    carried = []
    for node in graph.nodes.values():
        if node.type != "cluster" or node.muted or "detail" not in node.inputs:
            continue
        detail = graph.nodes[node.inputs["detail"][0]]
        if detail.type == "detail_map" and not detail.muted and graph.nodes[detail.inputs["image"][0]].type == "image_input":
            carried.append(node.id)
    return carried


def carried_faces(graph: Graph) -> list[str]:
    """The Face Mask nodes of the photo (not muted): those whose face a sequence follows along the flow."""
    return [node.id for node in graph.nodes.values() if node.type == "face_mask" and not node.muted
            and graph.nodes[node.inputs["image"][0]].type == "image_input"]


def is_video(path) -> bool:
    return Path(path).suffix.lower() in VIDEO_CODECS


def frame_paths(inputs: list[str]) -> list[Path]:
    """The frames of a sequence in name order: the image files given, or those inside one folder given."""
    from ..engine.io.images import EXTENSIONS

    paths = [Path(p) for p in inputs]
    if len(paths) == 1 and paths[0].is_dir():
        paths = [p for p in paths[0].iterdir() if p.suffix.lower() in EXTENSIONS and not p.name.startswith(".")]
        if not paths:
            raise MixmediaError(f"{inputs[0]}: the sequence is empty (no .png, .jpg or .tif frames in this folder)")
    for path in paths:
        if not path.is_file():
            raise MixmediaError(f"{path}: no such frame")
    return sorted(paths, key=lambda p: p.name)


class VideoFrames:
    """The frames of a video file as float32 RGB images, with its frame rate and size."""

    def __init__(self, path):
        import cv2

        self.path = Path(path)
        if not self.path.is_file():
            raise MixmediaError(f"{path}: no such video")
        self._capture = cv2.VideoCapture(str(path))
        ok, first = self._capture.read() if self._capture.isOpened() else (False, None)
        if not ok:
            self._capture.release()
            raise MixmediaError(f"{path}: cannot read this video (not a video OpenCV can decode, or no frames)")
        self._first = first
        self.fps = self._capture.get(cv2.CAP_PROP_FPS) or FRAMES_PER_SECOND
        self.count = int(self._capture.get(cv2.CAP_PROP_FRAME_COUNT)) or None
        self.size = (first.shape[1], first.shape[0])
        self._range: tuple[int, int | None] = (1, None)

    def between(self, first: int, last: int | None) -> "VideoFrames":
        """Only frames ``first`` to ``last`` (from 1, both included; ``None``: to the end)."""
        self._range = (first, last)
        if self.count:
            self.count = max(0, min(self.count, last or self.count) - first + 1)
        return self

    def __iter__(self):
        first, last = self._range
        for number, frame in enumerate(self._frames(), start=1):
            if last is not None and number > last:
                break
            if number >= first:
                yield frame

    def _frames(self):
        frame = self._first
        try:
            while frame is not None:
                yield video_rgb(frame)
                ok, frame = self._capture.read()
                frame = frame if ok else None
        finally:
            self._capture.release()


def video_rgb(frame: np.ndarray) -> np.ndarray:
    """A frame as OpenCV decodes it (8-bit BGR) as the engine takes it: float32 sRGB in [0, 1]."""
    return frame[..., ::-1].astype(np.float32) / 255.0


def video_frame(path, number: int) -> np.ndarray | None:
    """Frame ``number`` (from 1) of a video file, as :class:`VideoFrames` gives it, reached by seeking; None if it
    cannot be read."""
    import cv2

    capture = cv2.VideoCapture(str(path))
    try:
        capture.set(cv2.CAP_PROP_POS_FRAMES, number - 1)
        ok, frame = capture.read() if capture.isOpened() else (False, None)
    finally:
        capture.release()
    return video_rgb(frame) if ok else None


class ImageFrames:
    """The frames of an image sequence, read one at a time."""

    def __init__(self, paths: list[Path], max_size: int | None = None):
        self.paths, self.max_size = paths, max_size
        self.count = len(paths)
        self.fps = FRAMES_PER_SECOND

    def __iter__(self):
        from ..engine.io import images as imageio

        for path in self.paths:
            yield imageio.read(path, max_size=self.max_size).rgb


class VideoOutput:
    """A video written to a temporary file beside ``path`` and renamed into place by :meth:`commit`."""

    def __init__(self, path: Path, fps: float):
        self.path, self.fps = path, fps
        fd, self.temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".part{path.suffix}", dir=path.parent)
        os.close(fd)
        self._writer = None

    def write(self, rgb: np.ndarray) -> None:
        import cv2

        if self._writer is None:
            size = (rgb.shape[1], rgb.shape[0])
            self._writer = cv2.VideoWriter(self.temporary, cv2.VideoWriter_fourcc(*VIDEO_CODECS[self.path.suffix.lower()]),
                                           self.fps, size)
            if not self._writer.isOpened():
                raise MixmediaError(f"{self.path}: OpenCV cannot write this kind of video here")
        self._writer.write(np.clip(rgb[..., ::-1] * 255 + 0.5, 0, 255).astype(np.uint8))

    def commit(self) -> None:
        self._writer.release()
        os.chmod(self.temporary, 0o644)
        machine.replace(self.temporary, self.path)

    def discard(self) -> None:
        if self._writer is not None:
            self._writer.release()
        if os.path.exists(self.temporary):
            os.unlink(self.temporary)


def render_sequence(graph: Graph, inputs: list[str], output, *, coherence: Coherence = COHERENT, extension: str = "png",
                    max_size: int | None = None, preview: bool = False, frame_range: tuple[int, int] | None = None,
                    images: dict | None = None, stages: str | None = None, resume: bool = False,
                    skipped: list | None = None) -> list[Path]:
    """Render a video or an image sequence into a video or a folder of frames; the files written.

    A video in (one .mp4/.avi input) keeps its frame rate; frames in are read in name order. Output: a
    video file (.mp4, .avi), or a folder (made if missing) of ``<name>.<extension>`` frames — named after
    the input frames, or ``frame_0001`` … for a video (numbered as in the video). ``frame_range`` (first,
    last; from 1, both included) renders only those frames, coherent from the first of them. ``images``
    binds named images (painted level maps) as for a photo. ``stages`` is a folder for every stage of
    every frame, a folder per frame (``<stages>/<name>/``).

    Nothing is written until the last frame is done, unless ``resume``: then each frame (and its stages) is
    written as soon as it is rendered, with a fingerprint beside it of the graph, the settings and every
    frame up to it, and the frames that open the sequence already rendered the same way are not rendered
    again (their paths go into ``skipped``); the first frame rendered goes on from the last of them
    (:meth:`SequenceRenderer.follow`).
    """
    from tqdm import tqdm

    from ..engine.io import images as imageio
    from ..engine.io.files import FileSet, same_file
    from ..engine.io.images import EXTENSIONS, Picture
    from .resume import fingerprint_path, is_done, remove_part_files, write_fingerprint
    from .rendering import downscale, write_stages

    output = Path(output)
    video_in = len(inputs) == 1 and is_video(inputs[0])
    first, last = frame_range or (1, None)
    if frame_range and not 1 <= first <= last:
        raise MixmediaError(f"frame range {first}–{last}: frames are numbered from 1, the first no later than the last")
    if video_in:
        frames = VideoFrames(inputs[0]).between(first, last)
    else:
        paths = frame_paths(inputs)
        frames = ImageFrames(paths[first - 1:last], max_size)
        if not frames.paths:
            raise MixmediaError(f"{inputs[0]}: frame range {first}–{last} holds none of its {len(paths)} frames")
    names = [f"frame_{n:04d}" for n in range(first, first + (frames.count or 0))] if video_in else [p.stem for p in frames.paths]
    targets = [output / f"{name}.{extension}" for name in names]
    if is_video(output):
        if not output.parent.is_dir():
            raise MixmediaError(f"{output}: the folder {output.parent} does not exist")
        if video_in and same_file(inputs[0], output):
            raise MixmediaError(f"{output}: refusing to overwrite the input video")
    elif (output.exists() and not output.is_dir()) or output.suffix.lower() in EXTENSIONS:
        raise MixmediaError(f"{output}: a sequence is written into a folder or a video (.mp4, .avi), not over a file")
    else:
        protected = [] if video_in else frames.paths
        for target in targets:
            if any(same_file(target, p) for p in protected):
                raise MixmediaError(f"{target}: refusing to overwrite an input frame")
    if resume and is_video(output):
        raise MixmediaError(f"{output}: --resume: a video is written whole, at the end; resume a sequence into a folder")
    frame_files = [*([] if video_in else frames.paths), *targets]
    stage_files = sequence_stages(graph, Path(stages), names, [*map(Path, inputs), output, *frame_files]) if stages else []
    if resume:
        remove_part_files(list(map(str, targets)))  # what a killed run was writing
    stamps = FrameStamps(graph, {"coherence": vars(coherence), "extension": extension, "max_size": max_size,
                                 "preview": preview, "first": first}, images) if resume else None
    renderer = SequenceRenderer(graph, coherence, preview, images, stages=bool(stages))
    written, opening, last_done = [], resume, None  # the opening frames already rendered, the last of them (frame, path)
    video = VideoOutput(output, frames.fps) if is_video(output) else None
    try:
        with (nullcontext() if resume else FileSet()) as run_files, \
                tqdm(total=frames.count, unit="frame", file=sys.stderr, disable=None, leave=False) as bar:
            number = -1
            for number, rgb in enumerate(frames):
                rgb = downscale(rgb, max_size) if max_size else rgb
                name = names[number] if number < len(names) else f"frame_{first + number:04d}"
                target = output / f"{name}.{extension}"
                stamp = stamps.next(rgb) if stamps else None
                if opening and is_done(target, stamp):
                    last_done = (rgb, target)
                    if skipped is not None:
                        skipped.append(target)
                    bar.update(1)
                    continue
                opening = False  # every frame after the first one rendered is rendered
                if stamp:
                    fingerprint_path(target).unlink(missing_ok=True)  # a run stopped mid-frame leaves no stale one
                if last_done:
                    renderer.follow(last_done[0], imageio.read(last_done[1]).rgb)
                    last_done = None
                try:
                    rendered = renderer.render(rgb)
                except MixmediaError as error:
                    raise MixmediaError(f"{inputs[0] if video_in else frames.paths[number]}: frame {first + number}: {error}") from None
                if video:
                    video.write(rendered)
                with (FileSet() if resume else nullcontext(run_files)) as files:
                    if not video:
                        files.write(files.folder(output) / target.name, imageio.encode(Picture(rendered), f".{extension}"))
                        written.append(target)
                    if stages:
                        write_stages(files, Path(stages) / name, stage_files, graph, renderer.stages)
                if stamp:
                    write_fingerprint(target, stamp)
                bar.update(1)
            if number < 0:
                raise MixmediaError(f"{inputs[0]}: frame range {first}–{last} holds none of its frames")
            if video:
                video.commit()
                written = [output]
    finally:
        if video:
            video.discard()
    return written


def sequence_stages(graph: Graph, folder: Path, names: list[str], keep: list[Path]) -> list[tuple[str, str, str]]:
    """The stage files of each frame, ``<folder>/<name>/…`` (from :func:`rendering.check_stages`), refused before any
    work when one would overwrite a file of ``keep`` (the inputs, the frames in and out) or one the graph reads."""
    from .rendering import check_stages

    stages = check_stages(graph, folder / names[0], keep) if names else []
    protected = {path.resolve() for path in keep}
    for name in names:
        for file, _, _ in stages:
            if (folder / name / file).resolve() in protected:
                raise MixmediaError(f"--stages {folder}: the stage {name}/{file} would overwrite {folder / name / file}")
    return stages


class FrameStamps:
    """The fingerprints of a resumable sequence's frames: frame k's is a digest of the graph, the ``settings`` and the
    pixels of frames 0 … k (a coherent frame is made from all the frames before it)."""

    def __init__(self, graph: Graph, settings: dict, images: dict | None = None):
        from .resume import graph_digest

        self._digest = graph_digest(graph, {"sequence": settings}, images)

    def next(self, rgb: np.ndarray) -> str:
        """The fingerprint of the next frame, whose pixels are ``rgb``."""
        from .resume import FINGERPRINT_FORMAT
        from .fingerprints import image_key

        self._digest.update(image_key(rgb).encode())
        return f"{FINGERPRINT_FORMAT} {self._digest.hexdigest()}\n"


def cmd_render_sequence(graph: Graph, args) -> int:
    """`mixmedia render` of a video, or of frames with --sequence: the video written, or how many frames."""
    if args.bits or args.format == "exr" or args.workers != 1 or args.scheduler:
        raise MixmediaError("--bits, --format exr, --workers and --scheduler are for photos, not (yet) for a sequence or a "
                            "video (its frames are rendered in order, each from the last)")
    skipped = []
    written = render_sequence(graph, args.input, args.output, coherence=NO_COHERENCE if args.no_coherence else COHERENT,
                              extension=args.format, max_size=args.max_size, preview=args.preview, stages=args.stages,
                              resume=args.resume, skipped=skipped)
    report(args.output, written, skipped)
    return 0


def report(output, written: list[Path], skipped: list[Path]) -> None:
    """What a sequence render wrote: the video, or how many frames (on stderr, how many were skipped by --resume)."""
    if skipped:
        print(f"mixmedia: --resume: the opening {len(skipped)} frame(s) were already rendered: skipped", file=sys.stderr)
    print(written[0] if is_video(output) else f"{output}: {len(written)} frames")


def wants_sequence(args) -> bool:
    """Whether a `mixmedia render` is of a sequence: --sequence, or a video in or out."""
    return args.sequence or is_video(args.output) or (len(args.input) == 1 and is_video(args.input[0]))
