"""A render node of a farm, as an administrator sets one up: the extension unpacked once into a system repository
(``$BLENDER_SYSTEM_EXTENSIONS/system/mixmedia/``) that the node sees read-only, a fresh home directory, and Blender run
headless. Used by tests/test_farm.py and bench/farm.py.

The read-only view is a bind mount in a mount namespace of its own (``unshare``), so it needs root, as a farm's setup does.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import zipfile
from pathlib import Path

#: The add-on's module name in Blender once it sits in the system repository.
MODULE = "bl_ext.system.mixmedia"


def can_mount() -> str | None:
    """None where this process can make private mounts (``unshare --mount``), else why not."""
    try:
        done = subprocess.run(["unshare", "--mount", "--propagation", "unchanged", "true"], capture_output=True, text=True)
    except FileNotFoundError:
        return "unshare (util-linux) is not installed"
    return None if done.returncode == 0 else f"unshare --mount is refused here: {done.stderr.strip()}"


def require_private_mounts(needed_for: str) -> None:
    """Skip (fail, where a Blender is promised: ``MIXMEDIA_REQUIRE_BLENDER=1``) unless private mounts can be made."""
    import pytest

    reason = can_mount()
    if reason is None:
        return
    if os.environ.get("MIXMEDIA_REQUIRE_BLENDER") == "1":
        pytest.fail(f"required but missing: private mounts ({reason})")
    pytest.skip(f"{needed_for} needs private mounts: {reason}")


def install_system_extension(zip_path: Path, system: Path) -> Path:
    """The zip unpacked into ``system/system/mixmedia`` (``system`` is what BLENDER_SYSTEM_EXTENSIONS names); that folder."""
    folder = system / "system" / "mixmedia"
    folder.mkdir(parents=True)
    with zipfile.ZipFile(zip_path) as archive:
        archive.extractall(folder)
    return folder


def node_environment(home: Path, system: Path) -> dict[str, str]:
    """What a render node's Blender starts with: a home of its own, the system repository, nothing of this test run."""
    return {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "LANG": "C.UTF-8", "HOME": str(home),
            "BLENDER_SYSTEM_EXTENSIONS": str(system)}


def render_script(photo: Path, output: Path, preset: Path, enable: str | None = MODULE) -> str:
    """Blender's --python-expr for one render: the add-on enabled from the system repository (``enable``; None where it is
    enabled already), the .blend's tree rendered on ``photo``, its tree exported as a preset (for the reference), and
    where numba's kernels came from."""
    enabling = f"addon_utils.enable({enable!r}, default_set=True); " if enable else ""
    return (f"import addon_utils, bpy; {enabling}"
            f"bpy.ops.mixmedia.render(input={str(photo)!r}, output={str(output)!r}); "
            f"bpy.ops.mixmedia.export_preset(filepath={str(preset)!r}); "
            "import mixmedia.engine; from mixmedia.engine.runtime.compiled import cache_report; "
            "print('ENGINE=' + mixmedia.engine.__file__); print('KERNELS=' + repr(cache_report()))")


def node_command(blender: Path, blend: Path, script: str, extension: Path, read_only: bool = True) -> list[str]:
    """``blender -b blend --python-expr script`` in a mount namespace where ``extension`` is read-only (unless not)."""
    folder = shlex.quote(str(extension))
    mounts = f"mount --bind {folder} {folder} && mount -o remount,bind,ro {folder} && " if read_only else ""
    blender_line = shlex.join([str(blender), "-b", str(blend), "--python-expr", script])
    return ["unshare", "--mount", "--propagation", "unchanged", "sh", "-c", mounts + "exec " + blender_line]


def assert_the_painting_is_the_presets(work: Path, photo: Path) -> None:
    """``work/out.png`` is what the engine paints on ``photo`` from the .blend's own tree (``work/preset.json``, exported by
    the same Blender run), to a level of 8 bits (the zip's OpenCV and SciPy need not be this environment's)."""
    import numpy as np

    from mixmedia import engine, nodes
    from mixmedia.engine.io.images import Picture

    expected = nodes.Executor().run(nodes.loads((work / "preset.json").read_text(encoding="utf-8")), engine.read(photo).rgb).output
    quantised = engine.read(engine.write(work / "expected.png", Picture(expected))).rgb
    rendered = engine.read(work / "out.png").rgb
    assert rendered.shape == quantised.shape, (rendered.shape, quantised.shape)
    assert np.abs(rendered - quantised).max() <= 1 / 255 + 1e-6
    assert rendered.std() > 0.05  # a painting, not a blank


def files_under(folder: Path) -> dict[str, tuple[int, int]]:
    """Every file under ``folder`` with its size and modification time (ns)."""
    return {p.relative_to(folder).as_posix(): (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*") if p.is_file()}
