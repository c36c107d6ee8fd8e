"""Video as a user's player and editor take it: H.264 yuv420p in .mp4/.mov/.mkv, Motion JPEG in .avi, the exact frame
rate, the size (odd sides said), the sound carried, and paths as Windows users have them (``Zoë фото``).

Every video here is made and read back with PyAV directly (tests/video_clips.py), not through mixmedia.
"""

import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from skimage import data

from mixmedia.engine.temporal import camera_move
from mixmedia.engine.io.video import VideoReader, frame_at
from mixmedia.nodes.apps import cli

sys.path.insert(0, str(Path(__file__).parent))  # the tests' own video helpers (pytest imports with importlib)
from video_clips import probe, write_clip  # noqa: E402

CHEAP = ("--filters", "none,oil", "--no-coherence")


def run(*args):
    return cli.main([str(a) for a in args])


def clip(frames=6, size=(96, 64)):
    return camera_move(data.astronaut().astype(np.float32) / 255.0, frames, size, pan=(2.5, 1.0))


@pytest.mark.parametrize("suffix, codec, pix_fmt", [(".mp4", "h264", "yuv420p"), (".mov", "h264", "yuv420p"),
                                                   (".mkv", "h264", "yuv420p"), (".avi", "mjpeg", "yuvj420p")])
def test_each_video_suffix_is_written_in_its_codec_with_the_exact_rate_size_and_frames(tmp_path, suffix, codec, pix_fmt):
    source = tmp_path / "clip.mp4"
    write_clip(source, clip(6), rate=Fraction(30000, 1001))
    out = tmp_path / f"painted{suffix}"
    assert run("render", source, "-o", out, *CHEAP) == 0
    written = probe(out)
    assert (written["codec"], written["pix_fmt"]) == (codec, pix_fmt)
    assert written["rate"] == Fraction(30000, 1001) and written["size"] == (96, 64) and len(written["frames"]) == 6
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4", out.name]  # no part file left


@pytest.mark.parametrize("source_suffix, sound_codec, out_suffix, carried", [
    (".mp4", "aac", ".mp4", "aac"),  # the container takes the codec: packets copied
    (".mkv", "pcm_s16le", ".mp4", "aac"),  # mp4 does not take PCM: encoded again as AAC
    (".mkv", "pcm_s16le", ".mkv", "pcm_s16le"),
    (".mp4", "aac", ".avi", "aac"),
])
def test_the_sound_of_the_source_is_carried_into_the_painted_video_whole(tmp_path, source_suffix, sound_codec,
                                                                       out_suffix, carried):
    source = tmp_path / f"clip{source_suffix}"
    write_clip(source, clip(12), rate=24, sound_seconds=0.5, sound_codec=sound_codec)
    out = tmp_path / f"painted{out_suffix}"
    assert run("render", source, "-o", out, *CHEAP) == 0
    written, given = probe(out), probe(source)
    assert written["sound_codec"] == carried
    assert written["sound"] == pytest.approx(given["sound"], abs=0.03)  # within a packet of AAC (1024 samples)
    assert len(written["frames"]) == 12


def test_a_video_without_sound_gives_one_without(tmp_path):
    source = tmp_path / "clip.mp4"
    write_clip(source, clip(4))
    assert run("render", source, "-o", tmp_path / "out.mp4", *CHEAP) == 0
    assert probe(tmp_path / "out.mp4")["sound"] is None


def test_odd_sized_frames_keep_their_size_in_avi_and_are_padded_and_said_in_h264(tmp_path, capsys):
    source = tmp_path / "odd.avi"
    frames = clip(4, (97, 63))
    write_clip(source, frames, rate=24, codec="mjpeg")
    assert run("render", source, "-o", tmp_path / "out.avi", *CHEAP) == 0
    assert probe(tmp_path / "out.avi")["size"] == (97, 63)
    assert "written as" not in capsys.readouterr().err
    assert run("render", source, "-o", tmp_path / "out.mp4", *CHEAP) == 0
    assert "frames of 97×63 written as 98×64" in capsys.readouterr().err
    padded = probe(tmp_path / "out.mp4")["frames"][0].astype(int)
    assert padded.shape == (64, 98, 3)
    assert np.abs(padded[63] - padded[62]).mean() < 3 and np.abs(padded[:, 97] - padded[:, 96]).mean() < 3  # repeated


def test_a_video_is_read_and_written_in_a_folder_named_as_windows_users_name_theirs(tmp_path):
    folder = tmp_path / "Zoë фото"
    folder.mkdir()
    source = folder / "прогулка.mp4"
    write_clip(source, clip(5), rate=25, sound_seconds=0.2)
    out = folder / "Zoë.mov"
    assert run("render", source, "-o", out, *CHEAP) == 0
    assert len(probe(out)["frames"]) == 5 and probe(out)["sound"] is not None
    assert run("render", out, "-o", folder / "кадры", *CHEAP) == 0
    assert sorted(p.name for p in (folder / "кадры").iterdir()) == [f"frame_{n:04d}.png" for n in range(1, 6)]


def test_a_frame_reached_by_seeking_is_the_one_reached_by_reading_on(tmp_path):
    source = tmp_path / "clip.mp4"
    write_clip(source, clip(30), rate=Fraction(30000, 1001))
    decoded = list(VideoReader(source))
    assert len(decoded) == 30
    for number in (1, 2, 13, 30):
        assert np.array_equal(frame_at(source, number), decoded[number - 1])
    assert frame_at(source, 31) is None


def test_sixteen_bit_rgba_frames_are_kept_in_a_folder_and_said_in_a_video(tmp_path, capsys):
    from mixmedia.engine.io import images as imageio
    from mixmedia.engine.io.images import Picture

    folder = tmp_path / "frames"
    folder.mkdir()
    alpha = np.linspace(0, 1, 96 * 64, dtype=np.float32).reshape(64, 96)
    for number, rgb in enumerate(clip(3)):
        imageio.write(folder / f"f{number}.png", Picture(rgb, alpha=alpha, bits=16))
    assert run("render", folder, "-o", tmp_path / "out", "--sequence", *CHEAP) == 0
    for number in range(3):
        painted = imageio.read(tmp_path / "out" / f"f{number}.png")
        assert painted.bits == 16 and painted.alpha.dtype == np.uint16 and np.abs(painted.alpha / 65535 - alpha).max() < 1e-4
    assert run("render", folder, "-o", tmp_path / "out.mp4", "--sequence", *CHEAP) == 0
    assert "the frames' 16-bit colour and alpha not kept" in capsys.readouterr().err


def test_a_fade_to_black_and_back_renders_every_frame(tmp_path):
    folder = tmp_path / "fade"
    folder.mkdir()
    source = folder / "fade.mp4"
    frames = [frame * level for frame, level in zip(clip(7), (0.0, 0.5, 1.0, 0.3, 0.0, 0.0, 0.4))]
    write_clip(source, frames, rate=24)
    out = tmp_path / "out.mp4"
    assert run("render", source, "-o", out) == 0  # the standard graph: its Cluster node meets the black frames
    assert len(probe(out)["frames"]) == 7


@pytest.mark.parametrize("suffix", [".mp4", ".avi"])
def test_colours_come_back_as_written_and_an_h264_video_says_its_matrix(tmp_path, suffix):
    from mixmedia.engine.io.video_writer import VideoWriter

    colours = np.array([[0.8, 0.2, 0.1], [0.1, 0.6, 0.9], [0.5, 0.5, 0.5], [0.95, 0.9, 0.2]], np.float32)
    out = tmp_path / f"flat{suffix}"
    with VideoWriter(out, 24) as video:
        for colour in colours:
            video.write(np.broadcast_to(colour, (64, 96, 3)).copy())
        video.commit()
    read_back = [frame[8:-8, 8:-8].reshape(-1, 3).mean(axis=0) for frame in VideoReader(out)]
    assert np.abs(np.array(read_back) - colours).max() < 3 / 255
    by_ffmpeg = np.array([frame[8:-8, 8:-8].reshape(-1, 3).mean(axis=0) for frame in probe(out)["frames"]]) / 255
    assert np.abs(by_ffmpeg - colours).max() < 3 / 255
    if suffix == ".mp4":
        import av

        with av.open(str(out)) as container:
            context = container.streams.video[0].codec_context
            assert (context.colorspace, context.color_primaries, context.color_trc, context.color_range) == (1, 1, 1, 1)


def test_a_frame_range_of_a_video_carries_the_sound_of_those_frames(tmp_path):
    from mixmedia.nodes import standard_graph
    from mixmedia.nodes.apps.sequence import NO_COHERENCE, render_sequence

    source = tmp_path / "clip.mp4"
    write_clip(source, clip(24), rate=24, sound_seconds=1.0)
    out = tmp_path / "part.mp4"
    render_sequence(standard_graph(["none", "oil"]), [str(source)], out, coherence=NO_COHERENCE, frame_range=(7, 18))
    written = probe(out)
    assert len(written["frames"]) == 12 and written["sound"] == pytest.approx(0.5, abs=0.03)


def test_no_video_goes_through_opencv_whose_paths_are_ansi_on_windows():
    import ast

    package = Path(__file__).parent.parent
    used = []
    for layer in ("engine", "nodes", "addon"):
        for source in (package / layer).rglob("*.py"):
            for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Attribute) and node.attr in ("VideoCapture", "VideoWriter", "VideoWriter_fourcc"):
                    if isinstance(node.value, ast.Name) and node.value.id == "cv2":
                        used.append(f"{source.relative_to(package)}:{node.lineno}")
    assert used == []


def test_a_phone_video_stored_on_its_side_is_painted_upright(tmp_path):
    import av

    source = tmp_path / "portrait.mp4"
    stored = np.zeros((64, 96, 3), np.float32)
    stored[:16, :16] = 1.0  # a white corner, top left as stored
    with av.open(str(source), "w") as container:
        video = container.add_stream("libx264", rate=24)
        video.width, video.height, video.pix_fmt = 96, 64, "yuv420p"
        video.set_display_rotation(-90)  # shown turned a quarter clockwise, as a phone held upright records
        for _ in range(3):
            container.mux(video.encode(av.VideoFrame.from_ndarray((stored * 255).astype(np.uint8), format="rgb24")))
        container.mux(video.encode())
    upright = next(iter(VideoReader(source)))
    assert upright.shape == (96, 64, 3) and upright[:16, -16:].mean() > 0.9 and upright[-16:, :16].mean() < 0.1
    assert run("render", source, "-o", tmp_path / "out.mp4", "--filters", "none") == 0
    with av.open(str(tmp_path / "out.mp4")) as container:
        frame = next(container.decode(video=0))
        assert (frame.width, frame.height) == (64, 96) and not frame.rotation  # upright, nothing left to turn


def test_a_ten_bit_video_gives_sixteen_bit_frames_and_its_painted_video_says_the_bits_are_not_kept(tmp_path, capsys):
    import av

    from mixmedia.engine.io import images as imageio

    source = tmp_path / "camera.mkv"
    with av.open(str(source), "w") as container:
        video = container.add_stream("libx264", rate=24)
        video.width, video.height, video.pix_fmt = 96, 64, "yuv420p10le"
        for rgb in clip(3):
            frame = av.VideoFrame.from_ndarray((rgb * 65535 + 0.5).astype(np.uint16), format="rgb48le")
            container.mux(video.encode(frame))
        container.mux(video.encode())
    assert run("render", source, "-o", tmp_path / "frames", *CHEAP) == 0
    painted = imageio.read(tmp_path / "frames" / "frame_0001.png")
    assert painted.bits == 16  # a frame file as deep as the video
    assert run("render", source, "-o", tmp_path / "out.mp4", *CHEAP) == 0
    assert "the frames' 16-bit colour not kept" in capsys.readouterr().err


def test_a_webm_is_read_though_not_written(tmp_path):
    import av

    source = tmp_path / "clip.webm"
    with av.open(str(source), "w") as container:
        video = container.add_stream("libvpx-vp9", rate=25)
        video.width, video.height, video.pix_fmt = 96, 64, "yuv420p"
        for rgb in clip(4):
            container.mux(video.encode(av.VideoFrame.from_ndarray((rgb * 255).astype(np.uint8), format="rgb24")))
        container.mux(video.encode())
    assert run("render", source, "-o", tmp_path / "out.mp4", *CHEAP) == 0
    assert len(probe(tmp_path / "out.mp4")["frames"]) == 4 and probe(tmp_path / "out.mp4")["rate"] == 25
    assert run("render", tmp_path / "out.mp4", "-o", tmp_path / "back.webm", *CHEAP) == 2  # not a kind written
    assert not (tmp_path / "back.webm").exists()
