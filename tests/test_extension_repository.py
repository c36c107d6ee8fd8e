"""Updates through a remote extension repository: the folder the build writes (the zips and Blender's index.json) served
over HTTP on 127.0.0.1, added as a repository in the real Blender binary, mixmedia installed from it; then a newer build
(the same sources, the manifest's version bumped) written into the folder, installed by Blender as an update, and the
updated add-on renders.

Runs where a ``blender`` executable is (the Debian unstable cell of tests/blender_matrix.py); elsewhere it skips, or fails
under ``MIXMEDIA_REQUIRE_BLENDER=1``.
"""

from __future__ import annotations

import functools
import importlib.util
import re
import shutil
import subprocess
import sys
import threading
import tomllib
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import cv2
import numpy as np
import pytest

from mixmedia import engine
from mixmedia.addon import build
from mixmedia.engine.io.images import Picture

_spec = importlib.util.spec_from_file_location("farm_node", Path(__file__).with_name("farm_node.py"))
farm = sys.modules["farm_node"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(farm)

EXAMPLE = build.PROJECT_DIR / "blend_examples" / "still_life.blend"
TIMEOUT = 300
REPOSITORY = "mixmedia_repo"
PYTHON = f"{sys.version_info.major}.{sys.version_info.minor}"


class QuietHandler(SimpleHTTPRequestHandler):
    """Serves the repository folder; keeps the paths asked for instead of logging them."""

    requests: list[str] = []

    def log_message(self, format, *args):
        self.requests.append(self.path)


@pytest.fixture
def repository(tmp_path):
    """A folder served on 127.0.0.1 (an ephemeral port) for the test's length; its URL of the index."""
    folder = tmp_path / "repository"
    folder.mkdir()
    server = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(QuietHandler, directory=str(folder)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield folder, f"http://127.0.0.1:{server.server_address[1]}/index.json"
    server.shutdown()
    thread.join()


def newer_build(folder: Path, work: Path) -> str:
    """The build run on a copy of the sources whose manifest's version is one patch release later, into ``folder``; that
    version."""
    source = work / "source"
    source.mkdir()
    for name in build.WHEEL_SOURCES:
        if (build.PROJECT_DIR / name).is_dir():
            shutil.copytree(build.PROJECT_DIR / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(build.PROJECT_DIR / name, source / name)
    manifest = source / "addon" / "blender_manifest.toml"
    text = manifest.read_text(encoding="utf-8")
    major, minor, patch = tomllib.loads(text)["version"].split(".")
    version = f"{major}.{minor}.{int(patch) + 1}"
    manifest.write_text(re.sub(r'^version = ".*"$', f'version = "{version}"', text, count=1, flags=re.MULTILINE), encoding="utf-8")
    subprocess.run([sys.executable, str(source / "addon" / "build.py"), "--output-dir", str(folder), "--platform", "linux-x64",
                    "--python", PYTHON], check=True, capture_output=True, timeout=TIMEOUT)
    return version


def blender_run(blender: Path, env: dict, *args: str) -> str:
    done = subprocess.run([str(blender), "--online-mode", *args], env=env, capture_output=True, text=True, timeout=TIMEOUT)
    output = done.stdout + done.stderr
    assert done.returncode == 0 and "Traceback" not in output, output[-3000:]
    return output


def installed_version(home: Path) -> str:
    (manifest,) = home.glob(f".config/blender/*/extensions/{REPOSITORY}/mixmedia/blender_manifest.toml")
    return tomllib.loads(manifest.read_text(encoding="utf-8"))["version"]


def test_blender_installs_from_the_served_repository_then_updates_to_a_newer_build_which_renders(
        blender_binary, extension_zip, repository, tmp_path):
    folder, url = repository
    first = Path(shutil.copy2(extension_zip, folder / extension_zip.name))
    build.write_repository_index(build.extension_builder(), folder, {("linux-x64", PYTHON): first})
    old_version = tomllib.loads((build.ADDON_DIR / "blender_manifest.toml").read_text(encoding="utf-8"))["version"]
    home = tmp_path / "home"
    env = farm.node_environment(home, tmp_path / "no-system-extensions")

    blender_run(blender_binary, env, "--command", "extension", "repo-add", "--name", "Mixed Media", "--url", url, REPOSITORY)
    assert 'Installed "mixmedia"' in blender_run(blender_binary, env, "--command", "extension", "install", "-s", "-e", "mixmedia")
    assert installed_version(home) == old_version
    assert f"/{first.name}" in QuietHandler.requests

    new_version = newer_build(folder, tmp_path)
    assert sorted(p.name for p in folder.glob("*.zip")) == [build.zip_name("linux-x64", PYTHON).replace(old_version, new_version)]
    blender_run(blender_binary, env, "--command", "extension", "update", "-s")
    assert installed_version(home) == new_version

    from skimage import data

    rgb = cv2.resize(data.astronaut(), (300, 300), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    photo = engine.write(tmp_path / "astronaut.png", Picture(rgb))
    script = farm.render_script(photo, tmp_path / "out.png", tmp_path / "preset.json", enable=None)
    output = blender_run(blender_binary, env, "-b", str(EXAMPLE), "--python-expr", script)
    assert Path(output.split("ENGINE=")[1].splitlines()[0]).is_relative_to(home)
    farm.assert_the_painting_is_the_presets(tmp_path, photo)
