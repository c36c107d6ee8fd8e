"""The README's first command as a new user meets it: a fresh venv, ``pip install -e .``, then ``mixmedia demo -o demo``.

Nothing but the project's own dependencies is installed (the test extras would hide a missing one, as they once hid
Pillow). It takes a minute or two with pip's cache.
"""

import subprocess
import venv
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parents[1]


def test_pip_install_then_mixmedia_demo_in_a_fresh_venv(tmp_path):
    venv.create(tmp_path / "venv", with_pip=True)
    bin_dir = tmp_path / "venv" / "bin"
    install = subprocess.run([str(bin_dir / "python"), "-m", "pip", "install", "-v", "-e", str(ROOT)],
                             capture_output=True, text=True, timeout=1800)
    assert install.returncode == 0, install.stdout[-3000:] + install.stderr[-3000:]
    for noise in ("SetuptoolsDeprecationWarning", "is absent from the `packages` configuration"):
        assert noise not in install.stdout + install.stderr, noise

    test_only = subprocess.run([str(bin_dir / "python"), "-c", "import importlib.util as u; print([m for m in "
                                "('pytest', 'skimage', 'PIL', 'bpy') if u.find_spec(m)])"], capture_output=True, text=True)
    assert test_only.stdout.strip() == "[]"  # the venv really has only what `pip install -e .` brings

    demo = subprocess.run([str(bin_dir / "mixmedia"), "demo", "-o", "demo"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert demo.returncode == 0 and demo.stderr == "", demo.stderr
    folder = tmp_path / "demo"
    photo, rendering = cv2.imread(str(folder / "photo.png")), cv2.imread(str(folder / "render.png"))
    assert photo.shape == rendering.shape == (512, 512, 3) and abs(photo.astype(int) - rendering).mean() > 3
    stages = sorted(p.name for p in (folder / "stages").iterdir())
    assert f"({len(stages)} pictures)" in demo.stdout and any("close-levels" in name for name in stages)
    assert not list(tmp_path.rglob("*.part"))

    again = subprocess.run([str(bin_dir / "mixmedia"), "demo", "-o", "demo/photo.png"], cwd=tmp_path, capture_output=True, text=True)
    assert again.returncode == 2 and again.stderr.strip() == "mixmedia: error: demo/photo.png: is a file, not a folder"
    help_text = subprocess.run([str(bin_dir / "mixmedia"), "--help"], capture_output=True, text=True)
    assert help_text.returncode == 0 and "demo" in help_text.stdout
