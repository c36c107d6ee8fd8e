"""What a sequence is made from and where it may go, refused before any frame is rendered when it cannot be.

Frames come from image files (in name order, 16-bit and alpha kept) or a video (:mod:`engine.video`); a sequence goes
to a folder of frames or a video. Nothing here allocates per frame a file claims to hold: a video's frames are the
ones it really holds, named as they are reached.
"""

from __future__ import annotations

import glob
import re
import secrets
import shutil
from contextlib import contextmanager
from fractions import Fraction
from pathlib import Path

from ...engine.runtime import machine
from ...engine.errors import MixmediaError
from ...engine.io.video import VIDEO_CODECS, VideoReader, is_video, is_video_input

#: Frame rate of a video made from image files.
FRAMES_PER_SECOND = Fraction(24)
#: Suffixes of single pictures: a sequence is a folder of frames or a video, never one of these.
PICTURE_SUFFIXES = frozenset({".png", ".jpg", ".jpeg", ".tif", ".tiff", ".exr", ".bmp", ".gif", ".webp"})
#: The stage folders of a video's frames: ``frame_0001`` …
_VIDEO_FRAME_NAME = re.compile(r"frame_(\d{4,})")


def frame_paths(inputs: list[str]) -> list[Path]:
    """The frames of a sequence in name order: the image files given, or those inside one folder given; refused when
    two would write one output frame (their names share a stem, or differ only in case)."""
    from ...engine.io.images import READABLE

    paths = [Path(p) for p in inputs]
    if len(paths) == 1 and paths[0].is_dir():
        paths = [p for p in paths[0].iterdir() if p.suffix.lower() in READABLE and not p.name.startswith(".")]
        if not paths:
            raise MixmediaError(f"{inputs[0]}: the sequence is empty (no .png, .jpg, .tif or .exr frames in this folder)")
    for path in paths:
        if not path.is_file():
            raise MixmediaError(f"{path}: no such frame")
    by_stem = {path.with_name(path.stem): path for path in paths}
    in_case = [(by_stem[one], by_stem[other]) for one, other in machine.case_collisions(by_stem)]
    for one, other in [*shared_stems(paths), *in_case]:
        raise MixmediaError(f"{one} and {other}: two frames that would write one output frame ({one.stem}); "
                            f"rename one")
    return sorted(paths, key=lambda p: p.name)


def shared_stems(paths: list[Path]) -> list[tuple[Path, Path]]:
    """Pairs of ``paths`` in one folder whose names differ only in their suffix (m1.jpg, m1.png)."""
    seen: dict[Path, Path] = {}
    pairs = []
    for path in paths:
        key = path.with_name(path.stem)
        if key in seen:
            pairs.append((seen[key], path))
        seen.setdefault(key, path)
    return pairs


class ImageFrames:
    """The frames of an image sequence as pictures (alpha and bit depth kept), read one at a time."""

    def __init__(self, paths: list[Path], max_size: int | None = None):
        self.paths, self.max_size = paths, max_size
        self.count = len(paths)
        self.rate = FRAMES_PER_SECOND
        self.audio = self.span = None  # no sound

    def name(self, index: int) -> str:
        return self.paths[index].stem

    def where(self, index: int) -> str:
        return str(self.paths[index])

    def names(self) -> list[str]:
        return [path.stem for path in self.paths]

    def __iter__(self):
        from ...engine.io import images as imageio

        for path in self.paths:
            yield imageio.read(path, max_size=self.max_size)


class VideoFrames:
    """The frames of a video as pictures (16-bit where the video has more than 8 bits a colour), named ``frame_0001``
    … as numbered in the video."""

    def __init__(self, path, first: int = 1, last: int | None = None):
        self.path = Path(path)
        self._reader = VideoReader(path).between(first, last)
        self.first, self.count, self.rate = first, self._reader.count, self._reader.rate
        self.audio = self.path if self._reader.has_audio else None
        self.span = (self._reader.start_seconds, self._reader.end_seconds)
        self.paths = []  # no frame file of the input to protect

    def name(self, index: int) -> str:
        return f"frame_{self.first + index:04d}"

    def where(self, index: int) -> str:
        return f"{self.path}: frame {self.first + index}"

    def names(self):
        return None  # named as they are reached: see :func:`sequence_stages`

    def __iter__(self):
        from ...engine.io.images import Picture

        for rgb in self._reader:
            yield Picture(rgb, bits=self._reader.bits)  # a 10-bit video's frames go to 16-bit files


def open_frames(inputs: list[str], frame_range: tuple[int, int] | None, max_size: int | None):
    """The frames of a sequence: a video's (one video given) or image files' (:func:`frame_paths`), in ``frame_range``
    (first, last; from 1, both included)."""
    first, last = frame_range or (1, None)
    if frame_range and not 1 <= first <= last:
        raise MixmediaError(f"frame range {first}–{last}: frames are numbered from 1, the first no later than the last")
    if len(inputs) == 1 and is_video_input(inputs[0]):
        frames = VideoFrames(inputs[0], first, last)
        if not frames.count:
            raise MixmediaError(f"{inputs[0]}: frame range {first}–{last} holds none of its {frames._reader.held} frames")
        return frames
    paths = frame_paths(inputs)
    frames = ImageFrames(paths[first - 1:last], max_size)
    if not frames.paths:
        raise MixmediaError(f"{inputs[0]}: frame range {first}–{last} holds none of its {len(paths)} frames")
    return frames


def check_output(output: Path, frames, inputs: list[str], extension: str, resume: bool) -> None:
    """Refuse an output a sequence cannot be written to, before any work."""
    from ...engine.io.files import same_file
    from ...engine.io.video_writer import check_video_output

    if is_video(output):
        check_video_output(output)
        if any(same_file(path, output) for path in inputs if Path(path).exists()):
            raise MixmediaError(f"{output}: refusing to overwrite an input")
        if resume:
            raise MixmediaError(f"{output}: --resume: a video is written whole, at the end; resume a sequence into a "
                                f"folder")
        return
    try:
        a_file = output.exists() and not output.is_dir()
    except OSError as error:  # a name too long for the file system, a folder not searchable
        raise MixmediaError(f"{output}: cannot write there ({error.strerror or error})") from None
    if is_video_input(output):
        raise MixmediaError(f"{output}: mixmedia reads {output.suffix} videos but writes {', '.join(VIDEO_CODECS)}")
    if output.suffix.lower() in PICTURE_SUFFIXES or a_file:
        raise MixmediaError(f"{output}: a sequence is written into a folder of frames or a video "
                            f"({', '.join(VIDEO_CODECS)}), not into one {output.suffix or 'file'} file")
    machine.check_output_name(output)
    for path in frames.paths:
        target = output / f"{path.stem}.{extension}"
        machine.check_output_name(target)
        if same_file(target, path):
            raise MixmediaError(f"{target}: refusing to overwrite an input frame")


def sequence_stages(graph, folder: Path, frames, keep: list[Path]) -> list[tuple[str, str, str]]:
    """The stage files of each frame, ``<folder>/<name>/…`` (from :func:`rendering.check_stages`), refused before any
    work when one would overwrite a file of ``keep`` (the inputs, the frames in and out) or one the graph reads.
    Each protected file is looked up among the stages (not each frame's stages among the files)."""
    from .rendering import check_stages

    for path in keep:
        if folder.resolve() == path.resolve() and (is_video(path) or path.is_file()):
            raise MixmediaError(f"--stages {folder}: the stages folder would take the place of {path}")
    stages = check_stages(graph, folder / frames.name(0), keep)
    names = frames.names()
    stage_files = {file for file, _, _ in stages}
    for path in keep:
        try:
            name, file = path.resolve().relative_to(folder.resolve()).parts
        except ValueError:  # not two levels inside the stages folder
            continue
        frame = _VIDEO_FRAME_NAME.fullmatch(name) if names is None else None
        in_sequence = name in names if names is not None else bool(frame) and \
            frames.first <= int(frame.group(1)) < frames.first + frames.count
        if in_sequence and file in stage_files:
            raise MixmediaError(f"--stages {folder}: the stage {name}/{file} would overwrite {folder / name / file}")
    return stages


@contextmanager
def claimed(output: Path):
    """This run's claim on the folder ``output`` while it writes there: a hidden marker beside it named after the
    process. Part files a killed run left in or beside ``output`` are cleared first, unless a process still running
    claims it too (two runs into one folder do not delete each other's part files); claims of processes gone go."""
    if not output.parent.is_dir():  # a folder made anew, parents and all: no part file can be beside it yet
        yield
        return
    markers = list(output.parent.glob(f".{glob.escape(output.name)}.*.run"))
    live = [marker for marker in markers if machine.is_running(marker.name[len(output.name) + 2:].split(".")[0])]
    for marker in set(markers) - set(live):
        marker.unlink(missing_ok=True)
    if not live:
        clear_part_files(output)
    marker = output.with_name(f".{output.name}.{machine.process_tag()}.{secrets.token_hex(4)}.run")
    try:
        marker.touch(exist_ok=False)
    except OSError as error:
        raise MixmediaError(f"{output}: cannot write there ({error.strerror or error})") from None
    try:
        yield
    finally:
        marker.unlink(missing_ok=True)


def clear_part_files(output: Path) -> None:
    """The part files (and part folders) of writes into ``output``: beside it, and of its frames inside it."""
    beside = list(output.parent.glob(f".{glob.escape(output.name)}.*.part"))
    inside = list(output.glob(".*.part")) if output.is_dir() else []
    for part in [*beside, *inside]:
        if part.is_dir() and not part.is_symlink():
            shutil.rmtree(part, ignore_errors=True)
        else:
            part.unlink(missing_ok=True)
