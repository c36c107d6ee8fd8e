"""Writing a video whole or not at all (the format rules are in :mod:`engine.video`).

Every step that touches the disk — making the part file, each frame, the sound, the trailer, the check, the move —
is inside the error handling: a failure (a read-only folder, a name too long, a full disk) is one
:class:`MixmediaError` naming the video, the part file is removed, and an earlier video at that path is untouched.
"""

from __future__ import annotations

import glob
import io
import os
import secrets
from contextlib import contextmanager
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..runtime import machine
from ..errors import MixmediaError
from .video import CONTAINERS, ENCODER_OPTIONS, PIXEL_FORMATS, VIDEO_CODECS, _reason, encoded_size, even_sided

#: FFmpeg's numbers for the BT.709 matrix, primaries and transfer, and for video (limited) range.
BT709, VIDEO_RANGE = 1, 1


def part_file(path: Path) -> Path:
    """A new hidden part file beside ``path``, named after the process writing it (:func:`clear_stale_parts`)."""
    return path.with_name(f".{path.name}.{machine.process_tag()}.{secrets.token_hex(4)}.part")


def clear_stale_parts(path) -> list[Path]:
    """Remove the part files beside ``path`` that processes no longer running left (killed while writing it); those
    a running process is writing are left alone. The part files removed."""
    path = Path(path)
    removed = []
    for part in path.parent.glob(f".{glob.escape(path.name)}.*.part"):
        owner = part.name[len(path.name) + 2:].split(".")[0]
        if not machine.is_running(owner):
            part.unlink(missing_ok=True)
            removed.append(part)
    return removed


def check_video_output(path: Path) -> None:
    """Refuse, before any work, a video output that cannot be: an unknown suffix, a folder, a missing folder, a name
    the system cannot hold."""
    if path.suffix.lower() not in VIDEO_CODECS:
        raise MixmediaError(f"{path}: not a video name (use {', '.join(VIDEO_CODECS)})")
    try:
        if path.is_dir():
            raise MixmediaError(f"{path}: is a folder, not a video file")
        if not path.parent.is_dir():
            raise MixmediaError(f"{path}: the folder {path.parent} does not exist")
    except OSError as error:  # a name too long for the file system, a folder not searchable
        raise MixmediaError(f"{path}: cannot write there ({_reason(error)})") from None
    machine.check_output_name(path)


@contextmanager
def writing(path: Path, what: str = "write the video"):
    """Turn an FFmpeg or OS failure while writing ``path`` into one line naming it."""
    import av

    try:
        yield
    except (av.FFmpegError, OSError) as error:
        full = isinstance(error, OSError) and machine.is_full_disk(error)
        raise MixmediaError(f"{path}: cannot {what} ({'the disk is full' if full else _reason(error)})") from None


class VideoWriter:
    """A video written frame by frame to a part file beside ``path``, and moved into place by :meth:`commit` once it
    is read back whole. ``audio`` (a video file) gives the sound, from ``span`` (start, end seconds) of it."""

    def __init__(self, path, rate: Fraction, audio=None, span: tuple[float, float] | None = None):
        import av

        self.path, self.rate = Path(path), Fraction(rate).limit_denominator(1_000_000)
        check_video_output(self.path)
        self._audio_source, self._span = audio, span
        self._container = self._stream = self._sound = None
        self.frames = 0
        self.temporary = None
        try:
            with writing(self.path, "write there"):
                clear_stale_parts(self.path)
                self.temporary = part_file(self.path)
                open(self.temporary, "xb").close()  # made now, not at FFmpeg's first write: a refusal is said at once
                self._container = av.open(str(self.temporary), "w", format=CONTAINERS[self.path.suffix.lower()])
        except BaseException:
            self.discard()
            raise

    def write(self, rgb: np.ndarray) -> None:
        """Add the next frame (float32 RGB in [0, 1])."""
        import av

        rgb8 = np.clip(rgb * 255 + 0.5, 0, 255).astype(np.uint8)
        with writing(self.path):
            if self._stream is None:
                self._start((rgb8.shape[1], rgb8.shape[0]))
            frame = self._encoded_frame(av.VideoFrame.from_ndarray(np.ascontiguousarray(even_sided(rgb8, self._size)),
                                                                   format="rgb24"))
            frame.pts, frame.time_base = self.frames, 1 / self.rate
            self._container.mux(self._stream.encode(frame))
            self.frames += 1
            if self._sound:
                self._sound.mux_until(float(self.frames / self.rate))

    def _encoded_frame(self, frame):
        """H.264 frames converted to YUV by the BT.709 matrix in video range, as the stream is tagged (a player that
        guesses the matrix of an untagged video shifts its colours); Motion JPEG's own full-range YUV otherwise."""
        if self._stream.codec_context.name != "libx264":
            return frame
        frame = frame.reformat(format="yuv420p", dst_colorspace="ITU709", dst_color_range="MPEG")
        frame.colorspace, frame.color_range = BT709, VIDEO_RANGE
        return frame

    def _start(self, size: tuple[int, int]) -> None:
        codec = VIDEO_CODECS[self.path.suffix.lower()]
        self._frame_size, self._size = size, encoded_size(size, self.path.suffix.lower())
        stream = self._container.add_stream(codec, rate=self.rate)
        stream.width, stream.height = self._size
        stream.pix_fmt = PIXEL_FORMATS[codec]
        stream.time_base = 1 / self.rate
        stream.codec_context.options = dict(ENCODER_OPTIONS[codec])
        if codec == "libx264":
            context = stream.codec_context
            context.colorspace = context.color_primaries = context.color_trc = BT709
            context.color_range = VIDEO_RANGE
        self._stream = stream
        if self._audio_source is not None:
            self._sound = Sound(self._audio_source, self._container, self._span)

    def commit(self) -> Path:
        """Finish the video, read it back, and move it into place; the path written."""
        if self._stream is None:
            raise MixmediaError(f"{self.path}: no frame to write")
        with writing(self.path):
            self._container.mux(self._stream.encode())
            if self._sound:
                self._sound.mux_until(float("inf"))
                self._sound.close()
            self._container.close()
            self._container = None
            self._verify()
            os.chmod(self.temporary, 0o666 & ~_umask())  # an ordinary file, not the part file's private mode
            machine.replace(self.temporary, self.path)
        return self.path

    def _verify(self) -> None:
        """Refuse a part file that does not read back with every frame written (and the sound, if carried)."""
        import av

        with av.open(str(self.temporary)) as written:
            stream = written.streams.video[0]
            frames = sum(packet.size > 0 for packet in written.demux(stream))
            sound = bool(written.streams.audio)
        if frames != self.frames or sound != bool(self._sound):
            raise MixmediaError(f"{self.path}: the video written reads back with {frames} of {self.frames} frames"
                                f"{'' if sound == bool(self._sound) else ' and no sound'}: not kept")

    def notes(self, dropped=()) -> list[str]:
        """What the video written does not keep of its frames: ``dropped`` (what they held beyond 8-bit RGB: a video
        holds 8-bit RGB) and an odd side made even."""
        notes = [f"{self.path}: a video holds 8-bit RGB: the frames' {' and '.join(sorted(dropped))} not kept (write "
                 f"the sequence into a folder of frames to keep them)"] if dropped else []
        if self._stream is not None and self._size != self._frame_size:
            (width, height), (even_width, even_height) = self._frame_size, self._size
            notes.append(f"{self.path}: frames of {width}×{height} written as {even_width}×{even_height}, the last "
                         f"row or column repeated (H.264 takes even sides; an .avi keeps the size)")
        return notes

    def discard(self) -> None:
        """Remove the part file (after a failure, or when the video is not wanted)."""
        import av

        if self._sound:
            self._sound.close()
        if self._container is not None:
            try:
                self._container.close()
            except (av.FFmpegError, OSError):
                pass  # a full disk refuses the trailer too: the part file goes anyway
            self._container = None
        if self.temporary is not None and os.path.lexists(self.temporary):
            os.unlink(self.temporary)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, kind, error, trace) -> None:
        self.discard()


class Sound:
    """The audio stream of a video (FFmpeg's best) carried into another as it is written: its packets copied where the
    output container takes the codec, else decoded and encoded again as AAC; only what falls within ``span`` seconds."""

    def __init__(self, source, output, span: tuple[float, float] | None):
        import av

        self._input = av.open(str(source), metadata_errors="ignore")
        audio = self._input.streams.best("audio")
        self._start, self._end = span or (0.0, float("inf"))
        self._copy = takes_codec(output.format.name, source)
        if self._copy:
            self._stream = output.add_stream_from_template(audio)
        else:
            self._stream = output.add_stream("aac", rate=audio.rate or 48000)
            self._stream.layout = {1: "mono"}.get(audio.channels, "stereo")  # AAC takes an ordered layout: more channels are mixed down
            self._stream.format = "fltp"  # the sample format FFmpeg's AAC encoder takes
        self._source, self._output = audio, output
        self._items = self._copied() if self._copy else self._encoded()
        self._pending = None

    def _copied(self):
        start = int(self._start / self._source.time_base)
        for packet in self._input.demux(self._source):
            if packet.dts is None or packet.pts is None:
                continue
            seconds = float(packet.pts * self._source.time_base)
            if self._start <= seconds < self._end:
                packet.pts, packet.dts = packet.pts - start, packet.dts - start
                packet.stream = self._stream
                yield seconds - self._start, packet

    def _encoded(self):
        for frame in self._input.decode(self._source):
            seconds = float(frame.time) if frame.time is not None else self._start
            if self._start <= seconds < self._end:
                frame.pts = round((seconds - self._start) * frame.sample_rate)
                frame.time_base = Fraction(1, frame.sample_rate)
                for packet in self._stream.encode(frame):
                    yield seconds - self._start, packet
        for packet in self._stream.encode():
            yield float("inf"), packet

    def mux_until(self, seconds: float) -> None:
        """Write the sound up to ``seconds`` into the output (the video is written that far)."""
        while True:
            self._pending = self._pending or next(self._items, None)
            if self._pending is None or (self._pending[0] >= seconds and seconds != float("inf")):
                return
            self._output.mux(self._pending[1])
            self._pending = None

    def close(self) -> None:
        self._input.close()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def takes_codec(container: str, source) -> bool:
    """Whether a ``container`` (FFmpeg's name) holds the codec of the audio stream of video file ``source`` as
    it is: a few of its packets written to one in memory, trailer and all, say (some refuse it only at the trailer)."""
    import av

    try:
        with av.open(str(source), metadata_errors="ignore") as video, \
                av.open(io.BytesIO(), "w", format=container.split(",")[0]) as probe:
            audio = video.streams.best("audio")
            stream = probe.add_stream_from_template(audio)
            for number, packet in enumerate(video.demux(audio)):
                if number == 4:
                    break
                if packet.dts is not None:
                    packet.stream = stream
                    probe.mux(packet)
        return True
    except (av.FFmpegError, ValueError, OSError):
        return False
