"""Build the Blender extension: a zip per platform and Python (3.11, 3.13, 3.14) with mixmedia and its dependencies as wheels.

    python -m mixmedia.addon.build --output-dir dist [--platform linux-x64 ...] [--python 3.13 ...]

For each platform and Python a staging folder gets a copy of addon/ (the extension's code), the
manifest with ``platforms``, ``wheels`` and the Blender range of that Python filled in, and wheels/:
a wheel of mixmedia itself plus that platform's dependency wheels for that Python. numpy is left
out: Blender ships it. Downloaded wheels are cached per Python and platform in
``~/.cache/mixmedia-wheels/<python>-<platform>/`` (or under ``$MIXMEDIA_WHEEL_CACHE``). Blender's
own extension tool (inside the bpy wheel, or beside a Blender binary where no bpy runs, as on Python
3.14) builds and validates each zip.

The output folder is also a remote extension repository: the build writes Blender's ``index.json`` there (``blender_ext.py
server-generate``), so serving the folder over HTTP(S) lets users add its URL once in Blender and get every later build
as an update.

Why not one zip per platform with both Pythons' wheels: Blender 4.2 picks an extension's wheels by
platform only, and of two wheels of one version it keeps the one whose file name sorts last, the
cp313 one, which cannot load on its Python 3.11 (Blender 4.3 and later pick by Python too).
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
import tomllib
from pathlib import Path

from mixmedia.addon import build_kernels as kernels
from mixmedia.nodes.host_api import machine

ADDON_DIR = Path(__file__).resolve().parent
PROJECT_DIR = ADDON_DIR.parent
#: The Pythons of the supported Blenders, each with the Blender range its zips declare (the maximum is the first release not
#: supported): 3.11 for Blender 4.2 LTS to 5.0 (numpy 1.26); 3.13 for 5.1 and later and for distributions' builds on Python
#: 3.13 such as Debian 13's 4.3 (numpy 2.x). Blender 4.3+ refuses a zip whose wheels are for another Python with a clear
#: message; 4.2 does not look, so the 3.13 zips start at 4.3.
#: 3.14 for distributions' builds on Python 3.14, such as Debian unstable's 5.2.
PYTHONS = {"3.11": ("4.2.0", "5.1.0"), "3.13": ("4.3.0", None), "3.14": ("4.3.0", None)}
#: Blender's platform names and the wheel platform tags pip downloads for each. Linux: glibc 2.28, as Blender 4.2+ needs;
#: macOS 13 or later, which OpenCV 4.11's wheels need, and 14 on Apple silicon, which PyAV 18's need (every Apple silicon
#: Mac runs macOS 14).
PLATFORMS = {
    "linux-x64": ("manylinux2014_x86_64", "manylinux_2_28_x86_64"),
    "windows-x64": ("win_amd64",),
    "macos-arm64": ("macosx_14_0_arm64",),
    "macos-x64": ("macosx_13_0_x86_64",),
}
#: The (platform, Python) pairs that get no zip, and why.
UNBUILT = {("macos-x64", "3.14"): "numba publishes no Intel Mac wheel for Python 3.14 but a beta (0.63.0b1), and no "
                                  "Blender for Intel Macs runs Python 3.14"}
#: The same versions for every Python: each has wheels for cp311, cp313 and cp314 on every platform and runs on numpy 1.26
#: and 2.x (OpenCV 4.12+ needs numpy 2; OpenCV 4.11, psutil and PyAV are one abi3 wheel for every Python).
DEPENDENCIES = ("scipy==1.16.3", "opencv-contrib-python-headless==4.11.0.86", "tqdm==4.70.1",
                "xxhash==4.1.0",  # the executor's fingerprints of images
                "psutil==7.2.2",  # the machine's memory, cores and processes on every platform (engine/runtime/machine.py)
                "av==18.1.1",  # video: any container read, H.264 written, by Python paths, with FFmpeg inside the wheel
                "openexr==3.5.3")  # multilayer EXR: the stages out, the Compositor Filter's render back in
#: numba and llvmlite compile the Poisson and slider kernels: 0.68.1 takes numpy 1.22 to 2.5; Intel Macs' last wheels are
#: numba 0.62.1 (numpy 1.22 to 2.3, which covers Blender 5.1+'s numpy 2.3). tqdm needs colorama on Windows (pip evaluates
#: a requirement's markers for the machine it runs on, not for the target platform, so it is listed here).
NUMBA = ("numba==0.68.1", "llvmlite==0.50.0")
PLATFORM_DEPENDENCIES = {"linux-x64": NUMBA, "windows-x64": NUMBA + ("colorama==0.4.6",), "macos-arm64": NUMBA,
                         "macos-x64": ("numba==0.62.1", "llvmlite==0.45.1")}
#: Distributions that every Blender bundles, so they get no wheel.
SHIPPED_BY_BLENDER = ("numpy",)


def wheel_cache() -> Path:
    return Path(os.environ.get("MIXMEDIA_WHEEL_CACHE", "~/.cache/mixmedia-wheels")).expanduser()


def python_tag(python: str) -> str:
    return "cp" + python.replace(".", "")


def this_platform() -> str:
    """The Blender platform name of this machine (``linux-x64``, ``windows-x64``, ``macos-arm64``, …)."""
    import platform

    system = {"darwin": "macos"}.get(platform.system().lower(), platform.system().lower())
    machine = {"x86_64": "x64", "amd64": "x64", "aarch64": "arm64"}.get(platform.machine().lower(), platform.machine().lower())
    return f"{system}-{machine}"


#: Where blender_ext.py lies inside a Blender's scripts folder.
BUILDER_PATH = "scripts/addons_core/bl_pkg/cli/blender_ext.py"


def extension_builder() -> Path:
    """blender_ext.py, Blender's extension command line: from the installed bpy wheel, else from the Blender binary
    (``$MIXMEDIA_BLENDER`` or ``blender`` on PATH; its scripts lie in a version folder beside it, or in ``share/blender/``
    as distributions install them), which is how a Python that no bpy wheel supports builds its zip."""
    spec = importlib.util.find_spec("bpy")
    if spec is not None and spec.submodule_search_locations:
        found = sorted(Path(spec.submodule_search_locations[0]).glob(f"*/{BUILDER_PATH}"))
        if not found:
            raise SystemExit(f"build: bpy has no {BUILDER_PATH}")
        return found[-1]
    binary = os.environ.get("MIXMEDIA_BLENDER") or shutil.which("blender")
    if binary is None:
        raise SystemExit("build: Blender's extension builder is needed: install the bpy module (pip install -e '.[test]') "
                         "or put a Blender binary on PATH")
    home, shared = Path(binary).resolve().parent, Path(binary).resolve().parent.parent / "share" / "blender"
    found = sorted([*home.glob(f"*/{BUILDER_PATH}"), *shared.glob(f"*/{BUILDER_PATH}"), *shared.glob(BUILDER_PATH)])
    if not found:
        raise SystemExit(f"build: the Blender binary {binary} has no {BUILDER_PATH} beside it or in ../share/blender/")
    return found[-1]


def cached_wheel(requirement: str, folder: Path) -> Path | None:
    name, version = requirement.split("==")
    prefix = re.sub(r"[-_.]+", "_", name).lower() + "-" + version + "-"
    return next((p for p in sorted(folder.glob("*.whl")) if p.name.lower().startswith(prefix)), None)


def dependency_wheels(python: str, platform: str) -> list[Path]:
    """The dependency wheels for one Python on one platform, downloaded once into that pair's cache folder."""
    tags = PLATFORMS[platform]
    folder = wheel_cache() / f"{python_tag(python)}-{tags[-1]}"
    folder.mkdir(parents=True, exist_ok=True)
    requirements = DEPENDENCIES + PLATFORM_DEPENDENCIES[platform]
    missing = [r for r in requirements if cached_wheel(r, folder) is None]
    if missing:
        print(f"downloading {len(missing)} wheels for Python {python} on {platform} into {folder}", flush=True)
        subprocess.run([sys.executable, "-m", "pip", "download", *missing, "--no-deps", "--only-binary=:all:",
                        "--python-version", python, *(f"--platform={t}" for t in tags), "--implementation", "cp",
                        "--dest", str(folder), "--quiet"], check=True)
    return [cached_wheel(r, folder) for r in requirements]


#: What a wheel of mixmedia is built from (copied first: an in-tree build/ folder could hold stale modules).
WHEEL_SOURCES = ("pyproject.toml", "setup.py", "build_backend.py", "README.md", "engine", "nodes", "addon")


def mixmedia_wheel(folder: Path) -> Path:
    if not (PROJECT_DIR / "pyproject.toml").is_file():
        raise SystemExit(f"build: {PROJECT_DIR} is not the mixmedia source tree (no pyproject.toml)")
    with tempfile.TemporaryDirectory(prefix="mixmedia-wheel-") as work:
        source, out = Path(work) / "source", Path(work) / "out"
        source.mkdir()
        for name in WHEEL_SOURCES:
            if (PROJECT_DIR / name).is_dir():
                shutil.copytree(PROJECT_DIR / name, source / name, ignore=shutil.ignore_patterns("__pycache__", "kernels"))
            else:
                shutil.copy2(PROJECT_DIR / name, source / name)
        # Pure Python: each zip's library of kernels is compiled by that zip's Python (build_kernels.py), not by this one.
        subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "--wheel-dir", str(out), "--quiet"], check=True,
                       env={**os.environ, "MIXMEDIA_AHEAD_OF_TIME": "off"})
        (built,) = out.glob("mixmedia-*.whl")
        return Path(shutil.copy2(built, folder / built.name))


def link_or_copy(source: Path, folder: Path) -> str:
    """``source`` put into ``folder`` as a hard link (wheels are large; the cache is usually on the same disk), else a copy."""
    target = folder / source.name
    try:
        os.link(source, target)
    except OSError:
        shutil.copy2(source, target)
    return source.name


def stage(staging: Path, platform: str, python: str, own_wheel: Path) -> Path:
    """Fill ``staging`` with the extension's files and one platform's wheels for one Python; returns the staged manifest."""
    shutil.copytree(ADDON_DIR, staging, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    wheels = staging / "wheels"
    wheels.mkdir()
    names = [link_or_copy(own_wheel, wheels)] + [link_or_copy(w, wheels) for w in sorted(dependency_wheels(python, platform))]
    manifest = staging / "blender_manifest.toml"
    listed = ", ".join(f'"./wheels/{n}"' for n in names)
    keys = f'platforms = ["{platform}"]\nwheels = [{listed}]\n'
    manifest.write_text(with_blender_range(manifest.read_text(encoding="utf-8"), *PYTHONS[python], keys), encoding="utf-8")
    return manifest


def with_blender_range(toml: str, version_min: str, version_max: str | None, keys: str) -> str:
    """The manifest with its Blender range set and ``keys`` added, before the first table header (after it they would
    belong to that table)."""
    toml, replaced = re.subn(r'^blender_version_min = ".*"$', f'blender_version_min = "{version_min}"', toml, flags=re.MULTILINE)
    if replaced != 1:
        raise SystemExit("build: addon/blender_manifest.toml needs one blender_version_min line")
    if version_max:
        keys = f'blender_version_max = "{version_max}"\n' + keys
    match = re.search(r"^\[", toml, re.MULTILINE)
    at = match.start() if match else len(toml)
    return toml[:at] + keys + "\n" + toml[at:]


#: The extension's id (blender_manifest.toml), which starts each zip's name.
REPOSITORY_ID = "mixmedia"


def zip_name(platform: str, python: str) -> str:
    """Blender's name for a platform's zip (as ``build --split-platforms`` gives it) and the Python:
    ``mixmedia-0.1.0-linux_x64-python3.11.zip``."""
    manifest = tomllib.loads((ADDON_DIR / "blender_manifest.toml").read_text(encoding="utf-8"))
    if manifest["id"] != REPOSITORY_ID:
        raise SystemExit(f"build: addon/blender_manifest.toml's id is {manifest['id']!r}, not {REPOSITORY_ID!r}")
    return f"{manifest['id']}-{manifest['version']}-{platform.replace('-', '_')}-python{python}.zip"


def build(output_dir: Path, platforms: tuple[str, ...] = tuple(PLATFORMS),
          pythons: tuple[str, ...] = tuple(PYTHONS)) -> dict[tuple[str, str], Path]:
    """Build one extension zip per platform and Python into ``output_dir``, each under its name only once Blender's validator
    has accepted it; returns them by (platform, python)."""
    for asked, known in ((platforms, PLATFORMS), (pythons, PYTHONS)):
        if unknown := sorted(set(asked) - set(known)):
            raise SystemExit(f"build: unknown {', '.join(unknown)} (known: {', '.join(known)})")
    output_dir.mkdir(parents=True, exist_ok=True)
    builder = extension_builder()
    zips = {}
    with tempfile.TemporaryDirectory(prefix="mixmedia-extension-") as folder:
        own_wheel = mixmedia_wheel(Path(folder))
        for platform, python in ((p, v) for p in platforms for v in pythons):
            if (platform, python) in UNBUILT:
                print(f"{platform}, Python {python}: no zip ({UNBUILT[platform, python]})", flush=True)
                continue
            zips[platform, python] = build_zip(builder, own_wheel, platform, python, Path(folder), output_dir)
    write_repository_index(builder, output_dir, zips)
    return zips


def write_repository_index(builder: Path, output_dir: Path, zips: dict[tuple[str, str], Path]) -> None:
    """Make ``output_dir`` a remote extension repository: Blender's ``index.json`` (and an ``index.html`` to browse), after
    removing the zips of other versions for the platforms and Pythons just built (a repository offers one version of each,
    and Blender offers the newest as an update)."""
    for (platform, python), path in zips.items():
        for older in output_dir.glob(f"{REPOSITORY_ID}-*-{platform.replace('-', '_')}-python{python}.zip"):
            if older != path:
                older.unlink()
    run_builder(builder, "server-generate", "--repo-dir", str(output_dir), "--html")


def build_zip(builder: Path, own_wheel: Path, platform: str, python: str, work: Path, output_dir: Path) -> Path:
    """One platform's zip for one Python, staged in ``work``, put into ``output_dir`` once Blender's validator accepts it."""
    staging = work / f"{platform}-{python}" / "mixmedia"
    wheel = own_wheel
    if platform == this_platform():
        wheel = kernels.with_precompiled_kernels(own_wheel, dependency_wheels(python, platform), python,
                                                 work / f"{platform}-{python}-wheel", wheel_cache() / "kernels")
    else:
        print(f"{platform}, Python {python}: kernels not precompiled (only this machine's platform can); a fresh install "
              "compiles them on its first render", flush=True)
    stage(staging, platform, python, wheel)
    path = output_dir / zip_name(platform, python)
    unchecked = path.with_name(f".unchecked-{path.name}")
    try:
        run_builder(builder, "build", "--source-dir", str(staging), "--output-filepath", str(unchecked))
        run_builder(builder, "validate", str(unchecked))
        machine.replace(unchecked, path)
    finally:
        unchecked.unlink(missing_ok=True)
    shutil.rmtree(staging)
    return path


def run_builder(builder: Path, *args: str) -> None:
    done = subprocess.run([sys.executable, str(builder), *args], capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"build: blender_ext.py {args[0]} failed:\n{done.stdout}{done.stderr}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mixmedia.addon.build", description=__doc__.split("\n\n")[0])
    parser.add_argument("--output-dir", default="dist", type=Path, help="folder for the zips (default: dist)")
    parser.add_argument("--platform", action="append", choices=list(PLATFORMS), dest="platforms",
                        help="build only this platform's zips (repeatable; default: all four)")
    parser.add_argument("--python", action="append", choices=list(PYTHONS), dest="pythons",
                        help="build only the zips for this Python (repeatable; default: all three)")
    args = parser.parse_args(argv)
    for path in build(args.output_dir, tuple(args.platforms or PLATFORMS), tuple(args.pythons or PYTHONS)).values():
        print(f"{path}  ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
