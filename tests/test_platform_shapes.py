"""The main jobs as Windows and macOS users run them, in a Python shaped like theirs (tests/platform_shape/).

Each job runs in a fresh Python that lacks what that platform lacks, starts processes by ``spawn`` and (Windows) has a
backslash ``os.sep``, from a folder whose name is not ASCII: a photo to PNG and to a multilayer EXR, a sequence, a
batch on a local Dask cluster, a video to a video, and the add-on's headless render in bpy.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from skimage import data

from mixmedia.engine.io import exr, images as imageio

SOURCE = Path(__file__).resolve().parent.parent
SHAPE_FOLDER = Path(__file__).resolve().parent / "platform_shape"
SHAPES = ("windows", "macos")
FOLDER_NAME = "Zoë фото"


def shaped_run(shape: str, args: list, cwd: Path, module: str = "mixmedia.nodes.apps.cli") -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    env.update(MIXMEDIA_PLATFORM_SHAPE=shape, MIXMEDIA_PLATFORM_SOURCE=str(SOURCE),
               PYTHONPATH=os.pathsep.join([str(SHAPE_FOLDER), env.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    return subprocess.run([sys.executable, "-m", module, *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)


def succeeded(done: subprocess.CompletedProcess) -> None:
    assert done.returncode == 0, f"exit {done.returncode}\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"


def write_photo(path: Path, image: np.ndarray) -> Path:
    imageio.write(path, imageio.Picture(image.astype(np.float32) / 255.0))
    return path


def painted(out: Path, photo: np.ndarray) -> np.ndarray:
    """The rendering at ``out``, checked to be the photo's size and visibly painted."""
    rendered = imageio.read(out).rgb
    assert rendered.shape == photo.shape
    assert np.abs(rendered - photo.astype(np.float32) / 255.0).mean() > 0.01
    return rendered


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """A user's folder, not ASCII, with a photo, three frames and the default preset saved as a file."""
    where = tmp_path_factory.mktemp("shapes") / FOLDER_NAME
    (where / "frames").mkdir(parents=True)
    write_photo(where / "photo.png", data.coffee()[::5, ::5])
    for number in range(3):
        write_photo(where / "frames" / f"shot_{number:03d}.png", np.roll(data.astronaut()[::8, ::8], 3 * number, axis=1))
    shutil.copy(SOURCE / "nodes" / "presets" / "default.json", where / "my preset.json")
    return where


@pytest.fixture(scope="module")
def video(folder) -> Path:
    import av

    path = folder / "clip.mp4"
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=12)
        stream.width, stream.height, stream.pix_fmt = 96, 64, "yuv420p"
        for number in range(4):
            image = np.ascontiguousarray(np.roll(data.astronaut()[::8, ::8][:64, :96], 2 * number, axis=1))
            container.mux(stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")))
        container.mux(stream.encode())
    return path


@pytest.mark.parametrize("shape", SHAPES)
def test_a_photo_to_png_with_a_preset_file(shape, folder):
    out = folder / f"{shape} out.png"
    succeeded(shaped_run(shape, ["render", "photo.png", "-o", out.name, "--preset", folder / "my preset.json"], folder))
    painted(out, data.coffee()[::5, ::5])


@pytest.mark.parametrize("shape", SHAPES)
def test_a_photo_to_a_multilayer_exr(shape, folder):
    out = folder / f"{shape} out.exr"
    succeeded(shaped_run(shape, ["render", folder / "photo.png", "-o", out], folder))
    layers = exr.read_multilayer(out)
    assert len(layers) > 3 and all(np.isfinite(layer).all() for layer in layers.values())


@pytest.mark.parametrize("shape", SHAPES)
def test_a_sequence_to_frames(shape, folder):
    out = folder / f"{shape} frames out"
    succeeded(shaped_run(shape, ["render", "frames", "-o", out.name, "--sequence"], folder))
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(p.name for p in (folder / "frames").iterdir())
    painted(out / names[-1], np.roll(data.astronaut()[::8, ::8], 6, axis=1))


@pytest.mark.parametrize("shape", SHAPES)
def test_a_batch_on_a_local_dask_cluster(shape, folder):
    pytest.importorskip("distributed")
    out = folder / f"{shape} batch"
    out.mkdir()
    succeeded(shaped_run(shape, ["render", folder / "photo.png", *sorted((folder / "frames").iterdir()), "-o", f"{out}{os.sep}",
                                 "--workers", "2"], folder))
    assert sorted(p.name for p in out.iterdir()) == ["photo.png", "shot_000.png", "shot_001.png", "shot_002.png"]
    painted(out / "photo.png", data.coffee()[::5, ::5])


@pytest.mark.parametrize("shape", SHAPES)
def test_a_video_to_a_video(shape, folder, video):
    import av

    out = folder / f"{shape} painted.mp4"
    succeeded(shaped_run(shape, ["render", video.name, "-o", out.name], folder))
    with av.open(str(out)) as container:
        frames = [frame.to_ndarray(format="rgb24") for frame in container.decode(video=0)]
    assert len(frames) == 4 and frames[0].shape == (64, 96, 3)


@pytest.mark.parametrize("shape", SHAPES)
def test_the_addon_headless_render_in_bpy(shape, folder):
    pytest.importorskip("bpy")
    out = folder / f"{shape} blend.png"
    blend = folder / "landscape.blend"
    shutil.copy(SOURCE / "blend_examples" / "landscape.blend", blend)
    succeeded(shaped_run(shape, [blend, "-i", folder / "photo.png", "-o", out], folder, module="mixmedia.addon.render"))
    painted(out, data.coffee()[::5, ::5])


def test_the_shape_takes_away_what_the_platform_lacks(tmp_path):
    """The shaped Python refuses mixmedia's code what Windows lacks, so the jobs above prove something."""
    probe = tmp_path / "engine" / "probe.py"
    probe.parent.mkdir()
    probe.write_text("import os\nfrom pathlib import Path\n"
                     "def ask():\n"
                     "    found = {'sysconf': hasattr(os, 'sysconf'), 'proc': Path('/proc/self/status').exists()}\n"
                     "    try:\n        import fcntl\n        found['fcntl'] = True\n"
                     "    except ImportError:\n        found['fcntl'] = False\n"
                     "    import multiprocessing\n    found['start'] = multiprocessing.get_start_method()\n"
                     "    return found\n")
    script = (f"import sys, json; sys.path.insert(0, {str(probe.parent)!r}); import probe, os, psutil; "
              "print(json.dumps([probe.ask(), hasattr(os, 'sysconf'), os.sep, psutil.virtual_memory().total > 0]))")
    env = {**os.environ, "MIXMEDIA_PLATFORM_SHAPE": "windows", "MIXMEDIA_PLATFORM_SOURCE": str(tmp_path),
           "PYTHONPATH": str(SHAPE_FOLDER)}
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True)
    asked, outside, separator, psutil_works = json.loads(done.stdout)
    assert asked == {"sysconf": False, "proc": False, "fcntl": False, "start": "spawn"}
    assert outside and separator == "\\" and psutil_works  # the libraries keep their own backends
