"""The add-on in Blender with faults injected: a float image with holes, a photo file gone, outputs that cannot be written
(a folder, a name too long, a full disk and a read-only folder, both real: small tmpfs mounts in a private mount namespace).
Each is one error report naming the culprit, Blender goes on, and no earlier file is lost or half-written."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from skimage import data

from mixmedia import nodes
from mixmedia.engine.io import images

DEFAULT = nodes.presets.PRESET_DIR / "default.json"


@pytest.fixture(scope="module")
def photo(tmp_path_factory) -> Path:
    return images.write(tmp_path_factory.mktemp("photo") / "coffee.png", images.from_array(data.coffee()[::6, ::6]))


@pytest.fixture
def tree(bpy, photo):
    """The default preset's tree, its Image node reading ``photo``; returns the tree."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mixmedia.import_preset(filepath=str(DEFAULT))
    (made,) = bpy.data.node_groups
    image_node(made).mm_path = str(photo)
    return made


def image_node(tree):
    return next(node for node in tree.nodes if getattr(node, "mm_type", "") == "image_input")


def one_line_error(bpy, call, *culprits: str) -> str:
    with pytest.raises(RuntimeError) as raised:
        call()
    message = str(raised.value).strip()
    assert message.startswith("Error: ") and "\n" not in message and "Traceback" not in message, message
    assert all(culprit in message for culprit in culprits), message
    return message


def test_a_float_image_with_holes_cancels_evaluate_in_one_line_and_blender_goes_on(bpy, tree):
    height, width = 40, 60
    image = bpy.data.images.new("render", width, height, float_buffer=True)
    pixels = np.ones((height, width, 4), np.float32) * 0.5
    pixels[5:10, 10:20, :3] = np.nan
    pixels[0, 0, 0] = np.inf
    image.pixels.foreach_set(pixels.ravel())
    node = image_node(tree)
    node.mm_path = ""
    node.blender_image = image
    one_line_error(bpy, lambda: bpy.ops.mixmedia.evaluate_tree(tree=tree.name), "51 of its 2400 pixels are not numbers")
    pixels[~np.isfinite(pixels)] = 0  # the user fills the holes in, and evaluates again
    image.pixels.foreach_set(pixels.ravel())
    assert bpy.ops.mixmedia.evaluate_tree(tree=tree.name) == {"FINISHED"}


def test_a_photo_file_that_is_gone_is_named(bpy, tree, tmp_path, photo):
    gone = tmp_path / "gone.png"
    shutil.copy(photo, gone)
    image_node(tree).mm_path = str(gone)
    gone.unlink()
    one_line_error(bpy, lambda: bpy.ops.mixmedia.evaluate_tree(tree=tree.name), "gone.png")


@pytest.mark.parametrize("output, says", [("folder", "is a folder"), ("x" * 300 + ".png", "too long")])
def test_a_render_output_that_cannot_be_a_file_is_one_line_and_writes_nothing(bpy, tree, tmp_path, photo, output, says):
    (tmp_path / "folder").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    one_line_error(bpy, lambda: bpy.ops.mixmedia.render(tree=tree.name, input=str(photo), output=str(tmp_path / output)), says)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


FAULTS_IN_BLENDER = """
import json, os, sys
import bpy
from mixmedia import addon
addon.register()
preset, photo, disk = sys.argv[1:4]
bpy.ops.mixmedia.import_preset(filepath=preset)
tree = bpy.data.node_groups[0].name
calls = {"render": lambda: bpy.ops.mixmedia.render(tree=tree, input=photo, output=f"{disk}/out.png"),
         "export": lambda: bpy.ops.mixmedia.export_preset(tree=tree, filepath=f"{disk}/look.json")}
for name, call in calls.items():
    try:
        call()
        print("REPORT " + json.dumps([name, "no error"]))
    except RuntimeError as error:
        print("REPORT " + json.dumps([name, str(error).strip()]))
sys.stdout.flush()
os._exit(0)  # bpy 4.5's module can deadlock at exit (see tests/conftest.py's pytest_unconfigure)
"""


@pytest.mark.parametrize("read_only", [False, True], ids=["full disk", "read-only folder"])
def test_a_full_disk_or_a_read_only_folder_reports_one_line_and_keeps_the_earlier_files(bpy, tmp_path, photo, read_only):
    script = tmp_path / "faults.py"
    script.write_text(FAULTS_IN_BLENDER)
    disk, kept = tmp_path / "disk", tmp_path / "kept"
    disk.mkdir()
    kept.mkdir()
    (kept / "out.png").write_bytes(b"an earlier render")
    (kept / "look.json").write_bytes(b'{"an": "earlier preset"}')
    fill = f"{{ head -c 1M /dev/zero > {disk}/filler 2> /dev/null || true; }}" if not read_only else "true"  # to the brim
    remount = f" && mount -o remount,ro {disk}" if read_only else ""
    run = " ".join(f"'{a}'" for a in (sys.executable, script, DEFAULT, photo, disk))
    done = unshared(f"mount -t tmpfs -o size=64k tmpfs {disk} && cp {kept}/out.png {kept}/look.json {disk}/ && {fill}{remount} "
                    f"&& {run}; echo; cmp {disk}/out.png {kept}/out.png && cmp {disk}/look.json {kept}/look.json && echo same; "
                    f"ls -a {disk}")
    reports = dict(json.loads(line[len("REPORT "):]) for line in done.stdout.splitlines() if line.startswith("REPORT "))
    reasons = ("Read-only",) if read_only else ("disk is full", "No space left")
    assert set(reports) == {"render", "export"}, done.stdout + done.stderr
    for name, report in reports.items():
        culprit = "out.png" if name == "render" else "look.json"
        assert report.startswith("Error: ") and "\n" not in report and culprit in report, report
        assert any(reason in report for reason in reasons), report
    listing = done.stdout.split("same", 1)
    assert len(listing) == 2, done.stdout  # both earlier files byte for byte
    assert ".part" not in listing[1] and "mixmedia-" not in listing[1], listing[1]


def unshared(script: str) -> subprocess.CompletedProcess:
    """``script`` run by sh in a private mount namespace (its mounts vanish with it)."""
    if shutil.which("unshare") is None:
        pytest.skip("needs unshare (and root) for a private tmpfs")
    done = subprocess.run(["unshare", "--mount", "sh", "-c", script], capture_output=True, text=True, timeout=300)
    if "cannot change root filesystem propagation" in done.stderr:  # inside the matrix's Debian roots
        done = subprocess.run(["unshare", "--mount", "--propagation", "unchanged", "sh", "-c", script], capture_output=True,
                              text=True, timeout=300)
    if "unshare:" in done.stderr or "mount:" in done.stderr:
        pytest.skip(f"no private mount namespace here: {done.stderr.strip()}")
    return done
