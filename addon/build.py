"""Build the Blender extension zip with mixmedia and its dependencies as wheels::

    python -m mixmedia.addon.build --output-dir dist

A staging folder gets a copy of addon/ (the extension's code), the manifest with ``wheels`` and
``platforms`` filled in, and wheels/: a wheel of mixmedia itself plus the dependency wheels for
Blender's Python (cp311, Linux x86-64). numpy is left out: Blender ships it. Downloaded wheels are
cached in ``~/.cache/mixmedia-wheels`` (or ``$MIXMEDIA_WHEEL_CACHE``). Blender's own extension
builder (inside the bpy wheel) validates and zips the folder.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ADDON_DIR = Path(__file__).resolve().parent
PROJECT_DIR = ADDON_DIR.parent
#: Versions that run on Blender's numpy 1.26 (OpenCV 4.12+ needs numpy 2).
DEPENDENCIES = ("scipy==1.16.3", "opencv-contrib-python-headless==4.11.0.86", "scikit-learn==1.7.2", "joblib==1.6.0",
                "threadpoolctl==3.8.0", "cloudpickle==3.1.3", "tqdm==4.70.1",  # joblib needs cloudpickle
                "numba==0.68.1", "llvmlite==0.50.0",  # the compiled Poisson and slider kernels
                "xxhash==4.1.0")  # the executor's fingerprints of images
PYTHON_VERSION = "3.11"
WHEEL_PLATFORMS = ("manylinux2014_x86_64", "manylinux_2_28_x86_64")  # glibc 2.28, as Blender 4.2+ needs
BLENDER_PLATFORM = "linux-x64"


def wheel_cache() -> Path:
    return Path(os.environ.get("MIXMEDIA_WHEEL_CACHE", "~/.cache/mixmedia-wheels")).expanduser()


def extension_builder() -> Path:
    """blender_ext.py, Blender's extension command line, from the installed bpy wheel."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("build: the bpy module is not installed (pip install bpy==5.0.1); its extension builder is needed")
    found = sorted(Path(spec.submodule_search_locations[0]).glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise SystemExit("build: bpy has no scripts/addons_core/bl_pkg/cli/blender_ext.py")
    return found[-1]


def cached_wheel(requirement: str, folder: Path) -> Path | None:
    name, version = requirement.split("==")
    prefix = re.sub(r"[-_.]+", "_", name).lower() + "-" + version + "-"
    return next((p for p in sorted(folder.glob("*.whl")) if p.name.lower().startswith(prefix)), None)


def dependency_wheels() -> list[Path]:
    """The dependency wheels, downloaded once into the cache."""
    cache = wheel_cache()
    cache.mkdir(parents=True, exist_ok=True)
    missing = [r for r in DEPENDENCIES if cached_wheel(r, cache) is None]
    if missing:
        subprocess.run([sys.executable, "-m", "pip", "download", *missing, "--no-deps", "--only-binary=:all:",
                        "--python-version", PYTHON_VERSION, *(f"--platform={p}" for p in WHEEL_PLATFORMS), "--implementation", "cp",
                        "--dest", str(cache), "--quiet"], check=True)
    return [cached_wheel(r, cache) for r in DEPENDENCIES]


#: What a wheel of mixmedia is built from (copied first: an in-tree build/ folder could hold stale modules).
WHEEL_SOURCES = ("pyproject.toml", "README.md", "engine", "nodes", "addon")


def mixmedia_wheel(folder: Path) -> Path:
    if not (PROJECT_DIR / "pyproject.toml").is_file():
        raise SystemExit(f"build: {PROJECT_DIR} is not the mixmedia source tree (no pyproject.toml)")
    with tempfile.TemporaryDirectory(prefix="mixmedia-wheel-") as work:
        source, out = Path(work) / "source", Path(work) / "out"
        source.mkdir()
        for name in WHEEL_SOURCES:
            if (PROJECT_DIR / name).is_dir():
                shutil.copytree(PROJECT_DIR / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
            else:
                shutil.copy2(PROJECT_DIR / name, source / name)
        subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "--wheel-dir", str(out), "--quiet"], check=True)
        (built,) = out.glob("mixmedia-*.whl")
        return Path(shutil.copy2(built, folder / built.name))


def stage(staging: Path) -> Path:
    """Fill ``staging`` with the extension's files and wheels; returns the staged manifest."""
    shutil.copytree(ADDON_DIR, staging, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"), dirs_exist_ok=True)
    wheels = staging / "wheels"
    wheels.mkdir()
    names = [mixmedia_wheel(wheels).name] + [shutil.copy2(w, wheels / w.name) and w.name for w in dependency_wheels()]
    manifest = staging / "blender_manifest.toml"
    listed = ", ".join(f'"./wheels/{n}"' for n in names)
    manifest.write_text(with_top_level_keys(manifest.read_text(encoding="utf-8"), f'platforms = ["{BLENDER_PLATFORM}"]\nwheels = [{listed}]\n'),
                        encoding="utf-8")
    return manifest


def with_top_level_keys(toml: str, keys: str) -> str:
    """``keys`` inserted before the first table header (after it they would belong to that table)."""
    match = re.search(r"^\[", toml, re.MULTILINE)
    at = match.start() if match else len(toml)
    return toml[:at] + keys + "\n" + toml[at:]


def build(output_dir: Path) -> Path:
    """Build the extension zip into ``output_dir``; returns its path."""
    output_dir.mkdir(parents=True, exist_ok=True)
    builder = extension_builder()
    with tempfile.TemporaryDirectory(prefix="mixmedia-extension-") as folder:
        staging = Path(folder) / "mixmedia"
        stage(staging)
        run_builder(builder, "validate", str(staging))
        before = set(output_dir.glob("*.zip"))
        run_builder(builder, "build", "--source-dir", str(staging), "--output-dir", str(output_dir))
    made = sorted(set(output_dir.glob("*.zip")) - before) or sorted(output_dir.glob("mixmedia-*.zip"))
    return max(made, key=lambda p: p.stat().st_mtime)


def run_builder(builder: Path, *args: str) -> None:
    done = subprocess.run([sys.executable, str(builder), *args], capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"build: blender_ext.py {args[0]} failed:\n{done.stdout}{done.stderr}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mixmedia.addon.build", description=__doc__.split("\n\n")[0])
    parser.add_argument("--output-dir", default="dist", type=Path, help="folder for the zip (default: dist)")
    zip_path = build(parser.parse_args(argv).output_dir)
    print(f"{zip_path}  ({zip_path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
