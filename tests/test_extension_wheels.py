"""The extension zips, one per platform and Python: each holds a wheel of everything the extension needs for that Python,
with tags that fit that platform, a manifest that lists exactly those wheels, and a Blender range that covers the Blenders
running that Python; Blender's own tools accept every zip and find no two that collide.

What must be there is derived, not listed by hand: the dependency closure from the metadata of mixmedia's own wheel in the
zip (``Requires-Dist`` with markers evaluated for each Python and platform, versions checked against the specifiers), and
the third-party modules that the source of engine/, nodes/ and addon/ imports.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.metadata
import importlib.util
import io
import json
import sys
import tomllib
import zipfile
from dataclasses import dataclass
from email.parser import HeaderParser
from pathlib import Path

import pytest

pytest.importorskip("bpy")  # the build uses Blender's own extension tool, from the bpy wheel
from packaging.requirements import Requirement  # noqa: E402
from packaging.tags import Tag, compatible_tags, cpython_tags, mac_platforms  # noqa: E402
from packaging.utils import canonicalize_name, parse_wheel_filename  # noqa: E402
from packaging.version import Version  # noqa: E402

from mixmedia.addon import build  # noqa: E402

#: The support matrix: the Blenders that run each Python (3.13: 5.1 and later, and Debian 13's 4.3.2 on its system Python;
#: 3.14: Debian unstable's 5.2.2 on its system Python).
SUPPORTED_BLENDERS = {"3.11": ("4.2.0", "4.2.16", "4.5.3", "5.0.1"), "3.13": ("4.3.2", "5.1.0", "5.3.1"), "3.14": ("5.2.2",)}
#: Blender 4.2.0 installs an extension's wheels for any Python (it picks them by platform only; 4.3.2 and 4.5.3 pick by
#: Python too), so no 3.13 zip may claim a 4.2 release; later 4.2 LTS releases are taken to be alike.
PYTHON_BLIND_BLENDERS = ("4.2.0", "4.2.16")
#: The numpy those Blenders bring: 1.26 (4.2 LTS to 5.0); 2.2 (Debian 13's python3-numpy, for its 4.3.2) and 2.3 (5.1 and
#: later, which follow VFX Platform 2026); 2.4 (Debian unstable's python3-numpy).
BLENDER_NUMPY = {"3.11": ("1.26.4",), "3.13": ("2.2.4", "2.3.5"), "3.14": ("2.4.6",)}
#: The platform tags of the machines each zip is for: Linux with glibc 2.28 (what Blender 4.2+ needs), Windows, macOS 13+
#: (14+ on Apple silicon).
MACHINE_TAGS = {
    "linux-x64": [f"manylinux_2_{minor}_x86_64" for minor in range(28, 4, -1)]
                 + ["manylinux2014_x86_64", "manylinux2010_x86_64", "manylinux1_x86_64"],
    "windows-x64": ["win_amd64"],
    "macos-arm64": list(mac_platforms((14, 0), "arm64")),
    "macos-x64": list(mac_platforms((13, 0), "x86_64")),
}
MARKER_PLATFORM = {
    "linux-x64": {"sys_platform": "linux", "platform_system": "Linux", "os_name": "posix", "platform_machine": "x86_64"},
    "windows-x64": {"sys_platform": "win32", "platform_system": "Windows", "os_name": "nt", "platform_machine": "AMD64"},
    "macos-arm64": {"sys_platform": "darwin", "platform_system": "Darwin", "os_name": "posix", "platform_machine": "arm64"},
    "macos-x64": {"sys_platform": "darwin", "platform_system": "Darwin", "os_name": "posix", "platform_machine": "x86_64"},
}


@dataclass
class Wheel:
    filename: str
    name: str
    version: Version
    tags: frozenset[Tag]
    requires: list[Requirement]
    top_level: set[str]  # the importable names it installs


def read_wheel(data: bytes, filename: str) -> Wheel:
    name, version, _, tags = parse_wheel_filename(filename)
    with zipfile.ZipFile(io.BytesIO(data)) as wheel:
        entries = wheel.namelist()
        metadata_path = next(e for e in entries if e.count("/") == 1 and e.endswith(".dist-info/METADATA"))
        metadata = HeaderParser().parsestr(wheel.read(metadata_path).decode("utf-8"))
    top_level = {e.split("/")[0].split(".")[0] for e in entries if not e.split("/")[0].endswith((".dist-info", ".data"))}
    return Wheel(filename, name, version, tags, [Requirement(r) for r in metadata.get_all("Requires-Dist", [])], top_level)


@dataclass
class Extension:
    path: Path
    manifest: dict
    wheel_entries: list[str]
    wheels: list[Wheel]


@pytest.fixture(scope="module")
def extensions(tmp_path_factory) -> dict[tuple[str, str], Extension]:
    """Every zip, by (platform, python)."""
    found = {}
    for key, path in build.build(tmp_path_factory.mktemp("dist")).items():
        with zipfile.ZipFile(path) as archive:
            entries = [n for n in archive.namelist() if n.startswith("wheels/")]
            found[key] = Extension(path, tomllib.loads(archive.read("blender_manifest.toml").decode("utf-8")), entries,
                                   [read_wheel(archive.read(e), e.removeprefix("wheels/")) for e in entries])
    return found


def blender_range_holds(manifest: dict, blender: str) -> bool:
    version = Version(blender)
    return Version(manifest["blender_version_min"]) <= version and (
        "blender_version_max" not in manifest or version < Version(manifest["blender_version_max"]))


def machine_tags(python: str, platform: str) -> set[Tag]:
    version = tuple(int(part) for part in python.split("."))
    return (set(cpython_tags(version, platforms=MACHINE_TAGS[platform]))
            | set(compatible_tags(version, "cp" + python.replace(".", ""), platforms=MACHINE_TAGS[platform])))


def installable(extension: Extension, python: str, platform: str) -> dict[str, list[Wheel]]:
    """The zip's wheels that fit ``python`` on ``platform``, by distribution name."""
    fit = machine_tags(python, platform)
    by_name: dict[str, list[Wheel]] = {}
    for wheel in extension.wheels:
        if wheel.tags & fit:
            by_name.setdefault(wheel.name, []).append(wheel)
    return by_name


def marker_environment(python: str, platform: str) -> dict[str, str]:
    return {"python_version": python, "python_full_version": python + ".0", "implementation_name": "cpython",
            "platform_python_implementation": "CPython", "extra": "", **MARKER_PLATFORM[platform]}


def test_every_platform_and_python_has_a_zip_that_blenders_validator_accepts(extensions):
    every = {(platform, python) for platform in MACHINE_TAGS for python in SUPPORTED_BLENDERS}
    assert set(build.UNBUILT) == {("macos-x64", "3.14")}  # no stable numba wheel: the one pair left out, said so by the build
    assert sorted(extensions) == sorted(every - set(build.UNBUILT))
    builder = build.extension_builder()
    for (platform, python), extension in extensions.items():
        assert extension.path.name.endswith(f"-{platform.replace('-', '_')}-python{python}.zip")
        build.run_builder(builder, "validate", str(extension.path))  # raises on a rejected zip


def test_each_manifest_names_its_platform_its_blenders_and_exactly_the_wheels_in_its_zip(extensions):
    for (platform, python), extension in extensions.items():
        assert extension.manifest["platforms"] == [platform]
        assert sorted(extension.manifest["wheels"]) == sorted("./" + e for e in extension.wheel_entries)
        assert len(set(extension.wheel_entries)) == len(extension.wheel_entries)
        for blender in SUPPORTED_BLENDERS[python]:
            assert blender_range_holds(extension.manifest, blender), (platform, python, blender)
        # Blender 4.3+ refuses wheels for another Python itself; 4.2 cannot, so only its Python's zip may claim it.
        assert all(blender_range_holds(extension.manifest, b) == (python == "3.11") for b in PYTHON_BLIND_BLENDERS), python


def test_the_build_writes_a_repository_index_that_reads_each_zip_as_its_platform_and_python(extensions):
    """The output folder is a remote repository: Blender's index.json lists every zip with its size and hash, each as its
    platform and Python, so no two collide."""
    folder = next(iter(extensions.values())).path.parent
    assert (folder / "index.html").is_file()
    index = {entry["archive_url"].removeprefix("./"): entry for entry in json.loads((folder / "index.json").read_text())["data"]}
    assert sorted(index) == sorted(extension.path.name for extension in extensions.values())
    if not any("python_versions" in entry for entry in index.values()):
        pytest.skip("this bpy's repository tools (Blender 4.2's) know no Python versions, so they take a platform's 3.11 and "
                    "3.13 zips for duplicates; Blender 4.5's and later tell them apart")
    for (platform, python), extension in extensions.items():
        entry = index[extension.path.name]
        assert entry["platforms"] == [platform] and entry["python_versions"] == [python]
        assert entry["archive_size"] == extension.path.stat().st_size
        assert entry["archive_hash"] == "sha256:" + hashlib.sha256(extension.path.read_bytes()).hexdigest()
        assert entry["version"] == extension.manifest["version"]


def test_every_wheel_fits_its_zips_platform_and_python(extensions):
    for (platform, python), extension in extensions.items():
        strays = [w.filename for w in extension.wheels if not w.tags & machine_tags(python, platform)]
        assert not strays, (platform, python, strays)


def test_each_zip_has_the_whole_dependency_closure_at_versions_that_fit(extensions):
    """From mixmedia's own Requires-Dist down: one wheel per distribution, its version inside every specifier; what Blender
    ships (numpy) gets no wheel and must be one of the numpy versions those Blenders bring; no wheel is there that nothing needs."""
    for (platform, python), extension in extensions.items():
        wheels = installable(extension, python, platform)
        where = f"{platform}, Python {python}"
        assert all(len(found) == 1 for found in wheels.values()), (where, {n: len(f) for n, f in wheels.items()})
        environment = marker_environment(python, platform)
        reached, pending = set(), [Requirement("mixmedia")]
        while pending:
            requirement = pending.pop()
            if requirement.marker is not None and not requirement.marker.evaluate(environment):
                continue
            name = canonicalize_name(requirement.name)
            if name in build.SHIPPED_BY_BLENDER:
                assert name not in wheels, (where, name)
                assert all(requirement.specifier.contains(v) for v in BLENDER_NUMPY[python]), (where, str(requirement))
                continue
            assert name in wheels, (where, f"no wheel for {requirement}")
            wheel = wheels[name][0]
            assert requirement.specifier.contains(wheel.version, prereleases=True), (where, str(requirement), wheel.filename)
            if name not in reached:
                reached.add(name)
                pending.extend(wheel.requires)
        assert reached == set(wheels), (where, "needed by nothing:", set(wheels) - reached)


def imported_modules() -> set[str]:
    """Top-level names of the modules that the extension's code (engine/, nodes/, addon/) imports, less the standard library."""
    names = set()
    for folder in ("engine", "nodes", "addon"):
        for source in (build.PROJECT_DIR / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"), str(source))):
                if isinstance(node, ast.Import):
                    names.update(alias.name.split(".")[0] for alias in node.names)
                elif isinstance(node, ast.ImportFrom) and node.level == 0:
                    names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names)


def provided_by_blender(module: str) -> bool:
    """Blender's own modules (bpy, mathutils, bpy_extras, …) and those of the distributions it ships (numpy)."""
    import bpy  # noqa: F401  (puts Blender's own modules on the path)

    shipped = importlib.metadata.packages_distributions().get(module, [])
    if any(canonicalize_name(d) in build.SHIPPED_BY_BLENDER for d in shipped):
        return True
    if module in sys.modules and getattr(sys.modules[module], "__file__", None) is None:
        return True  # built into Blender, like mathutils and gpu
    blender = Path(importlib.util.find_spec("bpy").origin).parent  # the bpy wheel's folder: Blender's scripts are inside
    spec = importlib.util.find_spec(module)
    return spec is not None and spec.origin is not None and Path(spec.origin).is_relative_to(blender)


#: Imported by nodes/batch.py only for a batch on a Dask cluster (--workers, --scheduler: the optional mixmedia[dask]);
#: Blender renders its chunks of a farm batch in a loop, so the zips leave Dask out.
CLUSTER_ONLY = {"dask", "distributed"}


def test_every_module_the_extension_imports_comes_from_a_wheel_in_each_zip_or_from_blender(extensions):
    modules = imported_modules()
    assert {"bpy", "cv2", "scipy", "numba", "xxhash", "mixmedia"} <= modules  # the scan sees the imports
    assert CLUSTER_ONLY <= modules
    needed = {m for m in modules if not provided_by_blender(m)} - CLUSTER_ONLY
    assert "numpy" not in needed and "bpy" not in needed and "cv2" in needed
    for (platform, python), extension in extensions.items():
        provided = set().union(*(w.top_level for found in installable(extension, python, platform).values() for w in found))
        assert needed <= provided, (platform, python, sorted(needed - provided))


def test_this_platforms_zip_for_this_python_carries_the_library_of_kernels_compiled_ahead_of_time(extensions):
    """The first Evaluate after installing it then imports no numba; a zip for another platform carries none (it
    cannot be compiled here), and neither does a zip where this machine cannot build one."""
    from mixmedia.engine.runtime import ahead_of_time

    python = f"{sys.version_info.major}.{sys.version_info.minor}"
    for (platform, zip_python), extension in extensions.items():
        with zipfile.ZipFile(extension.path) as archive:
            own = next(e for e in extension.wheel_entries if e.startswith("wheels/mixmedia-"))
            with zipfile.ZipFile(io.BytesIO(archive.read(own))) as wheel:
                library = [n for n in wheel.namelist() if n.startswith("mixmedia/engine/runtime/kernels/kernels-")]
        if (platform, zip_python) == (build.this_platform(), python) and ahead_of_time.can_build():
            assert sorted(n.rsplit(".", 1)[-1] for n in library) == ["json", "so"], library
            assert sys.implementation.cache_tag in next(n for n in library if n.endswith(".so"))
        elif platform != build.this_platform():
            assert library == [], (platform, zip_python, library)
