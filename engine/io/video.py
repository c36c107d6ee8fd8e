"""Video files, read and written through PyAV (FFmpeg) by Python paths: frames in and out as float32 RGB in [0, 1].

Written: H.264 (libx264, yuv420p, BT.709 and tagged so) in .mp4, .mov and .mkv — what browsers, QuickTime and
Blender's sequencer play — and Motion JPEG in .avi. The frame rate is kept as the exact fraction the source gives
(30000/1001 stays so); the source's sound is carried into the output (its packets copied where the container takes
the codec, else encoded again as AAC). H.264 in 4:2:0 has even sides only: an odd-sized frame is written with its
last row or column repeated once (:func:`encoded_size`; the writer's ``notes`` say so); Motion JPEG keeps any size.
A video stored on its side with a rotation to apply (a phone's portrait video) is read upright, and so painted and
written; a video of more than 8 bits a colour is read as 16-bit.

Nothing is trusted that a file says about itself: a video's frames are counted by reading its packets before the
first is decoded (a header claiming 2^31 frames costs nothing), a frame the decoder finds damaged is an error naming
it, and a video that yields fewer frames than it holds says where it stopped. A video is written to a hidden part
file beside its place (named after the process writing it, so a later run clears only the part files of processes
gone), read back to check it holds every frame, and only then moved into place.
"""

from __future__ import annotations

import warnings
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..errors import MixmediaError

#: Suffixes read and written as videos, and the video codec each is written with.
VIDEO_CODECS = {".mp4": "libx264", ".mov": "libx264", ".mkv": "libx264", ".avi": "mjpeg"}
#: Suffixes of the other videos read (FFmpeg decodes them), not written.
READ_ONLY_SUFFIXES = frozenset({".webm", ".m4v", ".mpg", ".mpeg", ".ts", ".mts", ".m2ts", ".wmv", ".flv", ".ogv"})
#: FFmpeg's name of the container each suffix is written as (a part file's own name ends in ``.part``).
CONTAINERS = {".mp4": "mp4", ".mov": "mov", ".mkv": "matroska", ".avi": "avi"}
PIXEL_FORMATS = {"libx264": "yuv420p", "mjpeg": "yuvj420p"}
ENCODER_OPTIONS = {"libx264": {"crf": "18", "preset": "medium"}, "mjpeg": {"qmin": "2", "qmax": "4"}}
#: Frame rate of a video whose container gives none.
DEFAULT_RATE = Fraction(24)


def is_video(path) -> bool:
    """Whether ``path`` names a video mixmedia writes (and reads)."""
    return Path(path).suffix.lower() in VIDEO_CODECS


def is_video_input(path) -> bool:
    """Whether ``path`` names a video mixmedia reads: one it writes, or one of the other usual kinds."""
    return is_video(path) or Path(path).suffix.lower() in READ_ONLY_SUFFIXES


def _reason(error: BaseException) -> str:
    return getattr(error, "strerror", None) or str(error) or error.__class__.__name__


def _open_input(path: Path):
    import av

    try:
        if not path.is_file():
            raise MixmediaError(f"{path}: no such video")
        container = av.open(str(path), metadata_errors="ignore")
    except (av.FFmpegError, OSError, UnicodeDecodeError) as error:
        raise MixmediaError(f"{path}: cannot read this video ({_reason(error)})") from None
    if container.streams.best("video") is None:
        container.close()
        raise MixmediaError(f"{path}: no video stream in this file (a cover picture is not one)")
    return container


def stream_rate(stream) -> Fraction:
    """A video stream's frame rate, as the exact fraction its container gives."""
    rate = stream.average_rate or stream.guessed_rate or stream.base_rate
    return Fraction(rate) if rate else DEFAULT_RATE


class VideoReader:
    """The frames of a video file, decoded one at a time as float32 RGB (16-bit sources as 16-bit), counted first.

    ``count`` is the number of frames the file holds (its packets, read without decoding), not what its header
    claims; :meth:`between` keeps a range of them."""

    def __init__(self, path):
        self.path = Path(path)
        container = _open_input(self.path)
        try:
            stream = container.streams.best("video")
            self.rate = stream_rate(stream)
            self.bits = 16 if stream_bits(stream) > 8 else 8  # as the frames are decoded (:func:`frame_rgb`)
            self.claimed = stream.frames or None
            self.count = self.held = self._count_packets(container, stream)
            self.has_audio = container.streams.best("audio") is not None
        finally:
            container.close()
        if not self.held:
            raise MixmediaError(f"{self.path}: this video holds no frames")
        if self.claimed and self.claimed != self.held:
            warnings.warn(f"{self.path}: its header gives {self.claimed} frames but it holds {self.held} (a cut or "
                          f"damaged file?): the {self.held} are read", stacklevel=2)
        self.first, self.last = 1, self.held

    def _count_packets(self, container, stream) -> int:
        import av

        count = 0
        try:
            for packet in container.demux(stream):
                count += packet.size > 0
        except (av.FFmpegError, OSError) as error:
            raise MixmediaError(f"{self.path}: cannot read the video past frame {count} ({_reason(error)})") from None
        return count

    def between(self, first: int, last: int | None) -> VideoReader:
        """Only frames ``first`` to ``last`` (from 1, both included; ``None``: to the end)."""
        self.first, self.last = first, min(last or self.held, self.held)
        self.count = max(0, self.last - first + 1)
        return self

    @property
    def start_seconds(self) -> float:
        return float((self.first - 1) / self.rate)

    @property
    def end_seconds(self) -> float:
        return float(self.last / self.rate)

    def __iter__(self):
        import av

        container = _open_input(self.path)
        stream = container.streams.best("video")
        stream.codec_context.options = {"err_detect": "explode"}  # a damaged frame is an error, not concealed
        number = stored = 0  # frames decoded; packets read (the frame being decoded, in the file's order)
        try:
            for packet in container.demux(stream):
                stored += packet.size > 0
                for frame in packet.decode():
                    number += 1
                    if frame.is_corrupt:
                        raise MixmediaError(f"{self.path}: frame {number} is damaged (the decoder flags it corrupt)")
                    if self.first <= number <= self.last:
                        yield frame_rgb(frame)
                    if number >= self.last:
                        return
        except (av.FFmpegError, OSError) as error:
            raise MixmediaError(f"{self.path}: frame {max(stored, number + 1)} cannot be decoded ({_reason(error)})") from None
        finally:
            container.close()
        if number < self.last:
            raise MixmediaError(f"{self.path}: the video ends after frame {number} of the {self.held} it holds "
                                f"(frame {number + 1} cannot be decoded)")


def stream_bits(stream) -> int:
    """The bits of a video stream's deepest colour component (8 for most, 10 or 12 for HDR and camera footage)."""
    layout = stream.codec_context.format
    return max(component.bits for component in layout.components) if layout else 8


def frame_rgb(frame) -> np.ndarray:
    """A decoded frame as the engine takes it: float32 RGB in [0, 1] (from 16-bit RGB where the source has more
    than 8 bits), turned upright as a player shows it (a phone's portrait video is stored on its side, with a
    rotation to apply: the painting is written upright, so it needs none)."""
    if max(component.bits for component in frame.format.components) > 8:
        rgb = frame.to_ndarray(format="rgb48le").astype(np.float32) / 65535.0
    else:
        rgb = frame.to_ndarray(format="rgb24").astype(np.float32) / 255.0
    turns = round((frame.rotation or 0) / 90) % 4  # counterclockwise quarter turns
    return np.ascontiguousarray(np.rot90(rgb, turns)) if turns else rgb


def frame_at(path, number: int) -> np.ndarray | None:
    """Frame ``number`` (from 1) of a video file, as :class:`VideoReader` decodes it, reached by seeking to the key
    frame before it; None if the video has no such frame."""
    import av

    container = _open_input(Path(path))
    stream = container.streams.best("video")
    rate, start = stream_rate(stream), stream.start_time or 0
    try:
        if number > 1 and stream.time_base:
            container.seek(start + int((number - 1) / rate / stream.time_base), stream=stream, backward=True)
        for frame in container.decode(stream):
            at = 1 + round((frame.pts - start) * stream.time_base * rate) if frame.pts is not None else number
            if at >= number:
                return frame_rgb(frame) if at == number else None
    except av.FFmpegError as error:
        raise MixmediaError(f"{path}: frame {number} cannot be decoded ({_reason(error)})") from None
    finally:
        container.close()
    return None


def encoded_size(size: tuple[int, int], suffix: str) -> tuple[int, int]:
    """The frame size a video of ``size`` (width, height) is encoded at: H.264 in 4:2:0 takes even sides only."""
    if VIDEO_CODECS[suffix] == "libx264":
        return size[0] + size[0] % 2, size[1] + size[1] % 2
    return size


def even_sided(rgb8: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``rgb8`` with its last row and column repeated up to ``size`` (width, height)."""
    height, width = rgb8.shape[:2]
    if (width, height) == size:
        return rgb8
    return np.pad(rgb8, ((0, size[1] - height), (0, size[0] - width), (0, 0)), mode="edge")
