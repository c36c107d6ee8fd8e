"""Rendering image sequences and videos, frame by frame, coherent in time (:mod:`nodes.coherent`).

Frames come from image files (in name order) or a video, and go to image files in a folder or a video
(:mod:`engine.video`: H.264 in .mp4, .mov and .mkv, Motion JPEG in .avi; frame rate, size and sound kept). Nothing
is written until the last frame is done: frames go to temporary files renamed into place at the end, a video to a
part file beside its place, read back whole before it replaces anything; or, resumable, each frame as it is done,
with a fingerprint beside it (:func:`render_sequence`). What cannot be written is refused before the first frame
(:mod:`nodes.sequence_input`).
"""

from __future__ import annotations

import sys
from contextlib import nullcontext
from pathlib import Path

import numpy as np

from ...engine.errors import MixmediaError
from ...engine.io.video import frame_at as video_frame  # noqa: F401  (a movie's frame, for the add-on)
from ...engine.io.video import is_video, is_video_input
from .coherent import COHERENT, NO_COHERENCE, Coherence, SequenceRenderer, carried_clusters, carried_faces  # noqa: F401
from ..graph import Graph
from .progress import CountBar
from .sequence_input import check_output, claimed, frame_paths, open_frames, sequence_stages  # noqa: F401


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
        from ...engine.io import images as imageio
        from ...engine.io.images import Picture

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


def render_sequence(graph: Graph, inputs: list[str], output, *, coherence: Coherence = COHERENT, extension: str = "png",
                    max_size: int | None = None, preview: bool = False, frame_range: tuple[int, int] | None = None,
                    images: dict | None = None, stages: str | None = None, resume: bool = False,
                    skipped: list | None = None) -> list[Path]:
    """Render a video or an image sequence into a video or a folder of frames; the files written.

    A video in (one .mp4/.mov/.mkv/.avi input) keeps its frame rate and sound; frames in are read in name order.
    Output: a video file, or a folder (made if missing) of ``<name>.<extension>`` frames — named after the input
    frames (16-bit and alpha kept), or ``frame_0001`` … for a video (numbered as in the video). ``frame_range``
    (first, last; from 1, both included) renders only those frames, coherent from the first of them. ``images``
    binds named images (painted level maps) as for a photo. ``stages`` is a folder for every stage of every frame, a
    folder per frame (``<stages>/<name>/``).

    Nothing is written until the last frame is done, unless ``resume``: then each frame (and its stages) is written
    as soon as it is rendered, with a fingerprint beside it of the graph, the settings and every frame up to it, and
    the frames that open the sequence already rendered the same way are not rendered again (their paths go into
    ``skipped``); the first frame rendered goes on from the last of them (:meth:`SequenceRenderer.follow`). A run
    without ``resume`` removes the fingerprints of the frames it replaces, so a later resume trusts none of them.
    """
    output = Path(output)
    frames = open_frames(inputs, frame_range, max_size)
    check_output(output, frames, inputs, extension, resume)
    keep = [*map(Path, inputs), output, *frames.paths]
    stage_files = sequence_stages(graph, Path(stages), frames, keep) if stages else []
    renderer = SequenceRenderer(graph, coherence, preview, images, stages=bool(stages))
    paint = Painter(renderer, frames, graph, Path(stages) if stages else None, stage_files, max_size)
    with claimed(Path(stages)) if stages else nullcontext():  # the stages' part files a killed run left go
        if is_video(output):
            return [render_video(paint, frames, output)]
        settings = {"coherence": vars(coherence), "extension": extension, "max_size": max_size, "preview": preview,
                    "first": frame_range[0] if frame_range else 1}
        stamps = FrameStamps(graph, settings, images) if resume else None
        return render_frames(paint, frames, output, extension, stamps, skipped)


class Painter:
    """One frame rendered by the sequence's renderer, its stages written with it; a failure names the frame."""

    def __init__(self, renderer: SequenceRenderer, frames, graph: Graph, stages: Path | None, stage_files, max_size):
        self.renderer, self.frames, self.graph = renderer, frames, graph
        self.stages, self.stage_files, self.max_size = stages, stage_files, max_size

    def prepared(self, picture):
        from .rendering import downscale

        return downscale(picture.rgb, self.max_size) if self.max_size else picture.rgb

    def __call__(self, index: int, rgb: np.ndarray, files) -> np.ndarray:
        from .rendering import write_stages

        try:
            rendered = self.renderer.render(rgb)
        except MixmediaError as error:
            raise MixmediaError(f"{self.frames.where(index)}: {error}") from None
        if self.stages:
            write_stages(files, self.stages / self.frames.name(index), self.stage_files, self.graph, self.renderer.stages)
        return rendered


def progress(frames) -> CountBar:
    return CountBar(frames.count, "frame", leave=False)


def render_video(paint: Painter, frames, output: Path) -> Path:
    """The frames painted into the video ``output`` (its stages, if asked for, committed with it)."""
    from ...engine.io.files import FileSet
    from ...engine.io.video_writer import VideoWriter

    dropped = set()  # what the frames hold that a video does not
    with VideoWriter(output, frames.rate, audio=frames.audio, span=frames.span) as video, \
            FileSet() as files, progress(frames) as bar:
        for index, picture in enumerate(frames):
            dropped |= {"alpha"} if picture.alpha is not None else set()
            dropped |= {f"{picture.bits}-bit colour"} if (picture.bits or 8) > 8 else set()
            video.write(paint(index, paint.prepared(picture), files))
            bar.count()
        video.commit()
    for note in video.notes(dropped):
        print(f"mixmedia: {note}", file=sys.stderr)
    return output


def render_frames(paint: Painter, frames, output: Path, extension: str, stamps, skipped: list | None) -> list[Path]:
    """The frames painted into the folder ``output``: all committed at the end, or with ``stamps`` each as it is
    done (the opening ones already done skipped)."""
    from ...engine.io import images as imageio
    from ...engine.io.files import FileSet
    from ...engine.io.images import Picture
    from .resume import fingerprint_path, is_done, write_fingerprint

    targets = [output / f"{frames.name(index)}.{extension}" for index in range(frames.count)]
    written, opening, last_done = [], bool(stamps), None  # the opening frames already rendered, the last of them
    with claimed(output), (nullcontext() if stamps else FileSet()) as run_files, progress(frames) as bar:
        for index, picture in enumerate(frames):
            rgb, target = paint.prepared(picture), targets[index]
            stamp = stamps.next(rgb) if stamps else None
            if opening and is_done(target, stamp):
                last_done = (rgb, target)
                if skipped is not None:
                    skipped.append(target)
                bar.count()
                continue
            opening = False  # every frame after the first one rendered is rendered
            if stamp:
                fingerprint_path(target).unlink(missing_ok=True)  # a run stopped mid-frame leaves no stale one
            if last_done:
                paint.renderer.follow(last_done[0], imageio.read(last_done[1]).rgb)
                last_done = None
            with (FileSet() if stamps else nullcontext(run_files)) as files:
                rendered = paint(index, rgb, files)
                kept = Picture(rendered, alpha=picture.alpha, bits=picture.bits) if rgb is picture.rgb else Picture(rendered)
                files.write(files.folder(output) / target.name, imageio.encode(kept, f".{extension}"))
                written.append(target)
            if stamp:
                write_fingerprint(target, stamp)
            bar.count()
        if not stamps:
            for target in targets:  # replaced by frames made without fingerprints: a later resume trusts none
                fingerprint_path(target).unlink(missing_ok=True)
    return written


class FrameStamps:
    """The fingerprints of a resumable sequence's frames: frame k's is a digest of the graph, the ``settings`` and the
    pixels of frames 0 … k (a coherent frame is made from all the frames before it)."""

    def __init__(self, graph: Graph, settings: dict, images: dict | None = None):
        from .resume import graph_digest

        self._digest = graph_digest(graph, {"sequence": settings}, images)

    def next(self, rgb: np.ndarray) -> str:
        """The fingerprint of the next frame, whose pixels are ``rgb``."""
        from .resume import FINGERPRINT_FORMAT
        from ..fingerprints import image_key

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
    return args.sequence or is_video(args.output) or (len(args.input) == 1 and is_video_input(args.input[0]))
