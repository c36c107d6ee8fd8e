"""Videos made and read for the tests with PyAV directly (not through mixmedia), so the tests check mixmedia's
files against FFmpeg's own reading of them; the clip they show, and the part files a run left."""

from fractions import Fraction

import av
import numpy as np
from skimage import data

from mixmedia.engine.temporal import camera_move


def clip(frames=8, size=(96, 64)):
    """A camera pan over skimage's astronaut (a real photo): float32 RGB frames."""
    return camera_move(data.astronaut().astype(np.float32) / 255.0, frames, size, pan=(2.5, 1.0))


def parts(folder) -> list[str]:
    """The part files (and part folders) anywhere under ``folder``."""
    return sorted(p.name for p in folder.rglob(".*") if ".part" in p.name)


def write_clip(path, frames, rate=Fraction(25, 2), codec="libx264", sound_seconds=None, sound_codec="aac"):
    """``frames`` (float32 RGB) as a video at ``rate``; with ``sound_seconds``, a 440 Hz tone that long beside them."""
    pix_fmt = {"libx264": "yuv420p", "mjpeg": "yuvj420p"}[codec]
    with av.open(str(path), "w") as container:
        video = container.add_stream(codec, rate=rate)
        video.height, video.width = frames[0].shape[:2]
        video.pix_fmt = pix_fmt
        sound = None
        if sound_seconds:
            sound = container.add_stream(sound_codec, rate=48000)
            sound.layout = "stereo"
        for rgb in frames:
            frame = av.VideoFrame.from_ndarray(np.clip(rgb * 255 + 0.5, 0, 255).astype(np.uint8), format="rgb24")
            container.mux(video.encode(frame))
        container.mux(video.encode())
        if sound:
            write_tone(container, sound, sound_seconds)


def write_tone(container, stream, seconds):
    samples = (0.3 * np.sin(2 * np.pi * 440 * np.arange(int(48000 * seconds)) / 48000)).astype(np.float32)
    packed = stream.codec_context.name.startswith("pcm")
    for start in range(0, samples.size, 1024):
        chunk = samples[start:start + 1024]
        if packed:
            frame = av.AudioFrame.from_ndarray((np.repeat(chunk, 2)[None] * 32767).astype(np.int16), format="s16",
                                               layout="stereo")
        else:
            frame = av.AudioFrame.from_ndarray(np.stack([chunk, chunk]), format="fltp", layout="stereo")
        frame.sample_rate, frame.pts = 48000, start
        container.mux(stream.encode(frame))
    container.mux(stream.encode())


def probe(path) -> dict:
    """What FFmpeg reads in a video: codec, pixel format, rate, size, frames decoded, seconds of sound (or None)."""
    with av.open(str(path)) as container:
        video = container.streams.video[0]
        info = {"codec": video.codec_context.name, "pix_fmt": video.codec_context.pix_fmt, "rate": video.average_rate,
                "size": (video.codec_context.width, video.codec_context.height)}
        info["frames"] = [frame.to_ndarray(format="rgb24") for frame in container.decode(video)]
    with av.open(str(path)) as container:
        audio = container.streams.audio
        info["sound"] = None
        if audio:
            packets = [p for p in container.demux(audio[0]) if p.pts is not None]
            end = max(float((p.pts + p.duration) * p.time_base) for p in packets)
            info["sound"] = end - float(min(p.pts for p in packets) * packets[0].time_base)
            info["sound_codec"] = audio[0].codec_context.name
    return info
