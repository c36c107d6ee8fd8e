"""A real Blender binary: the built extension zip installed with Blender's own command, every example rendered with the README's line.

Runs where a ``blender`` executable is (the Debian 13 cell of tests/blender_matrix.py: Debian's Blender 4.3.2 on its system
Python 3.13); elsewhere it skips, or fails under ``MIXMEDIA_REQUIRE_BLENDER=1``.
"""

from __future__ import annotations

import ast
import io
import os
import re
import subprocess
import time
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest

from mixmedia import engine
from mixmedia.engine.io.images import Picture

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "blend_examples").glob("*.blend"))
#: Generous bounds for one Blender call: a first start loads numba, scipy and OpenCV from the extension's wheels.
TIMEOUT = 300


@pytest.fixture(scope="module")
def blender(blender_binary, extension_zip, tmp_path_factory):
    """``blender_binary`` with the extension installed, by ``blender --command extension install-file``, into a fresh user folder."""
    user = tmp_path_factory.mktemp("blender-user")
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env.update(BLENDER_USER_RESOURCES=str(user), HOME=str(user))
    start = time.perf_counter()
    done = subprocess.run([str(blender_binary), "--command", "extension", "install-file", "-r", "user_default", "-e",
                           str(extension_zip)], env=env, capture_output=True, text=True, timeout=TIMEOUT)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "incompatible" not in done.stdout + done.stderr, done.stdout + done.stderr
    print(f"install-file: {time.perf_counter() - start:.1f} s")
    (site,) = user.glob("extensions/.local/lib/python*/site-packages")
    return blender_binary, env, site


@pytest.fixture(scope="module")
def photo(tmp_path_factory) -> Path:
    """0.3 MP of a real portrait (skimage's astronaut, 600×600 → 0.36 MP), as a PNG."""
    from skimage import data

    rgb = cv2.resize(data.astronaut(), (600, 600), interpolation=cv2.INTER_CUBIC).astype(np.float32) / 255
    return engine.write(tmp_path_factory.mktemp("photo") / "astronaut.png", Picture(np.clip(rgb, 0, 1)))


def run_blender(blender, *args: str) -> subprocess.CompletedProcess:
    binary, env, _ = blender
    done = subprocess.run([str(binary), *args], env=env, capture_output=True, text=True, timeout=TIMEOUT)
    output = done.stdout + done.stderr
    assert done.returncode == 0 and "Traceback" not in output, output[-3000:]
    return done


def mixmedia_render(blender, *args: str) -> None:
    """``mixmedia render`` with exactly the libraries Blender runs: its Python and numpy, the extension's installed wheels."""
    binary, env, site = blender
    python = subprocess.run([str(binary), "-b", "--python-expr", "import sys; print('PYTHON=' + sys.executable)"], env=env,
                            capture_output=True, text=True, timeout=TIMEOUT).stdout.split("PYTHON=")[1].split()[0]
    subprocess.run([python, "-m", "mixmedia.nodes.apps.cli", "render", *args], env={**env, "PYTHONPATH": str(site)}, check=True,
                   capture_output=True, timeout=TIMEOUT)


def test_there_are_examples():
    assert {p.stem for p in EXAMPLES} >= {"still_life", "landscape", "portrait"}


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.stem)
def test_the_readme_line_renders_each_example_as_mixmedia_render_does(blender, example, photo, tmp_path):
    out = tmp_path / "blender.png"
    start = time.perf_counter()
    done = run_blender(blender, "-b", str(example), "--python-expr",
                       f"import bpy; bpy.ops.mixmedia.render(input={str(photo)!r}, output={str(out)!r})")
    seconds = time.perf_counter() - start
    assert "newer Blender" not in done.stdout + done.stderr, "the example was written by a newer Blender than this one"
    assert out.is_file(), done.stdout[-2000:]

    preset = tmp_path / "preset.json"
    run_blender(blender, "-b", str(example), "--python-expr",
                f"import bpy; bpy.ops.mixmedia.export_preset(filepath={str(preset)!r})")
    reference = tmp_path / "mixmedia.png"
    mixmedia_render(blender, str(photo), "-o", str(reference), "--preset", str(preset))
    blender_rgb, mixmedia_rgb = engine.read(out).rgb, engine.read(reference).rgb
    assert blender_rgb.shape == mixmedia_rgb.shape == (600, 600, 3)
    assert np.abs(blender_rgb - mixmedia_rgb).max() <= 1 / 255 + 1e-6
    assert blender_rgb.std() > 0.05  # a painting, not a blank
    print(f"{example.stem}: Blender render of 0.36 MP in {seconds:.1f} s (process start included)")


def shipped_kernels(extension_zip: Path) -> set[str]:
    """The numba cache files inside the zip's own mixmedia wheel, as paths in site-packages."""
    with zipfile.ZipFile(extension_zip) as archive:
        (wheel,) = [n for n in archive.namelist() if re.fullmatch(r"wheels/mixmedia-[^/]*\.whl", n)]
        with zipfile.ZipFile(io.BytesIO(archive.read(wheel))) as own:
            return {n for n in own.namelist() if n.endswith((".nbi", ".nbc"))}


def test_a_fresh_install_loads_every_kernel_of_a_render_from_the_shipped_cache(blender, extension_zip, photo, tmp_path):
    """The zip ships numba's cache of its kernels, compiled for the portable target: rendering compiles nothing, and
    no render of this install (the tests above included) has added a kernel to the cache."""
    shipped = shipped_kernels(extension_zip)
    assert any(n.endswith(".nbc") for n in shipped), "the zip ships no precompiled kernels"
    report = "from mixmedia.engine.runtime.compiled import cache_report; print('KERNELS=' + repr(cache_report()))"
    done = run_blender(blender, "-b", str(EXAMPLES[0]), "--python-expr",
                       f"import bpy; bpy.ops.mixmedia.render(input={str(photo)!r}, output={str(tmp_path / 'out.png')!r}); {report}")
    kernels = ast.literal_eval(done.stdout.split("KERNELS=")[1].splitlines()[0])
    assert kernels and all(cached >= 1 for cached, _ in kernels.values()), kernels
    assert [name for name, (_, compiled) in kernels.items() if compiled] == []
    site = blender[2]
    installed = {p.relative_to(site).as_posix() for p in (site / "mixmedia").rglob("__pycache__/*.nb[ic]")}
    assert installed == shipped


#: Run by the Blender binary: the standard tree saved as it is and with node groups (two filters grouped, that group
#: nested in a second one with a fusion).
GROUPED_BLENDS = """
import importlib, sys
import bpy
from mixmedia import nodes
package = bpy.types.NodeTree.bl_rna_get_subclass_py("MixmediaNodeTree").__module__.rsplit(".", 1)[0]
convert, groups_edit = (importlib.import_module(f"{package}.{name}") for name in ("convert", "groups_edit"))
flat, grouped = sys.argv[-2:]
tree = convert.new_tree(nodes.standard_graph(["oil", "watercolor", "pencil"]), "painting")
bpy.ops.wm.save_as_mainfile(filepath=flat)
inner = groups_edit.make_group(tree, [tree.nodes["paint0"], tree.nodes["paint1"]])
groups_edit.make_group(tree, [inner, tree.nodes["fuse1"], tree.nodes["mask1"]])
bpy.ops.wm.save_as_mainfile(filepath=grouped)
"""


def test_a_blend_file_with_node_groups_renders_as_the_same_tree_without_them(blender, photo, tmp_path):
    flat, grouped = tmp_path / "flat.blend", tmp_path / "grouped.blend"
    run_blender(blender, "-b", "--python-expr", GROUPED_BLENDS, "--", str(flat), str(grouped))
    rendered = {}
    for blend in (flat, grouped):
        rendered[blend.stem] = tmp_path / f"{blend.stem}.png"
        run_blender(blender, "-b", str(blend), "--python-expr",
                    f"import bpy; bpy.ops.mixmedia.render(input={str(photo)!r}, output={str(rendered[blend.stem])!r})")
    assert np.array_equal(engine.read(rendered["grouped"]).rgb, engine.read(rendered["flat"]).rgb)
    preset = tmp_path / "preset.json"
    run_blender(blender, "-b", str(grouped), "--python-expr", f"import bpy; bpy.ops.mixmedia.export_preset(filepath={str(preset)!r})")
    assert "Group__paint1" in preset.read_text()  # flat: the nodes of the groups, named by the group nodes leading to them
    reference = tmp_path / "mixmedia.png"
    mixmedia_render(blender, str(photo), "-o", str(reference), "--preset", str(preset))
    assert np.abs(engine.read(reference).rgb - engine.read(rendered["grouped"]).rgb).max() <= 1 / 255 + 1e-6
