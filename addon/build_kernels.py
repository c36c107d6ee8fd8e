"""The build's precompiled kernels: numba's cache of every kernel, compiled by the target Python on a zip's own wheels and
added to the zip's wheel of mixmedia, so a fresh install's first render compiles nothing (see ``mixmedia.nodes.apps.precompile``).

Compiling takes most of a build's time, so what it gives is kept between builds, named by a digest of everything it is
made from: mixmedia's engine and node layer, the dependency wheels, the interpreter's Python and numpy, the CPU target. numba finds
a cached kernel by its source's content, so a later build of the same sources (another version number, say) reuses them.
"""

from __future__ import annotations

import base64
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from mixmedia.nodes.host_api import machine

#: The numba CPU target of the kernels a zip ships precompiled. numba finds a cached kernel only for the target it was
#: compiled for, so not this machine's CPU but numba's portable target (bench/portable_kernels.py compares the two).
KERNEL_TARGET = "generic"
#: Where the library of kernels compiled ahead of time goes in the wheel (``ahead_of_time.SHIPPED_FOLDER``).
LIBRARY_FOLDER = Path("mixmedia", "engine", "runtime", "kernels")


def target_python(python: str) -> str | None:
    """An interpreter of that Python version on this machine with numpy (which the zips leave to Blender): this one,
    else a working ``pythonX.Y`` on PATH (a pyenv shim of a version not installed is not one)."""
    if f"{sys.version_info.major}.{sys.version_info.minor}" == python:
        return sys.executable
    found = shutil.which(f"python{python}")
    if found is None:
        return None
    check = subprocess.run([found, "-c", "import numpy"], capture_output=True)
    return found if check.returncode == 0 else None


def with_precompiled_kernels(own_wheel: Path, dependencies: list[Path], python: str, folder: Path, cache: Path) -> Path:
    """A copy of ``own_wheel`` in ``folder`` that also holds numba's cache of every kernel, compiled by that Python on
    ``own_wheel`` and ``dependencies`` (or taken from ``cache``, where an earlier build kept the same); ``own_wheel`` itself
    where this machine has no such Python with numpy."""
    interpreter = target_python(python)
    if interpreter is None:
        print(f"Python {python}: kernels not precompiled (this machine has no Python {python} with numpy); a fresh install "
              "compiles them on its first render", flush=True)
        return own_wheel
    with tempfile.TemporaryDirectory(prefix="mixmedia-kernels-") as work:
        site = Path(work)
        for wheel in (own_wheel, *dependencies):
            with zipfile.ZipFile(wheel) as archive:
                archive.extractall(site)
        target_file = site / "mixmedia" / "engine" / "runtime" / "precompiled_kernels.txt"
        target_file.write_text(KERNEL_TARGET, encoding="utf-8")
        kept = cache / f"{inputs_digest(own_wheel, dependencies, interpreter)}.zip"
        if kept.is_file():
            print(f"Python {python}: the kernels compiled from these sources before ({kept})", flush=True)
            with zipfile.ZipFile(kept) as archive:
                archive.extractall(site)
        else:
            run_precompile(interpreter, site)
        caches = sorted(p for p in (site / "mixmedia").rglob("__pycache__/*") if p.suffix in (".nbi", ".nbc"))
        caches += sorted((site / LIBRARY_FOLDER).glob("kernels-*"))
        if not kept.is_file():
            keep(caches, site, kept)
        return wheel_with(own_wheel, site, [target_file, *caches], folder)


def interpreter_environment() -> dict[str, str]:
    """This environment less what would steer numba or Python away from the build's own site."""
    return {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "PYTHON"))}


def inputs_digest(own_wheel: Path, dependencies: list[Path], interpreter: str) -> str:
    """A digest of what the kernels are compiled from: mixmedia's engine and nodes, the dependency wheels, the interpreter's Python
    and numpy, the target."""
    digest = hashlib.sha256(f"{KERNEL_TARGET} and the library".encode())
    with zipfile.ZipFile(own_wheel) as archive:
        for info in sorted(archive.infolist(), key=lambda entry: entry.filename):
            if info.filename.startswith(("mixmedia/engine/", "mixmedia/nodes/")):  # what the precompilation runs
                digest.update(info.filename.encode() + b"\0" + archive.read(info))
    for wheel in dependencies:
        digest.update(wheel.name.encode())
    versions = subprocess.run([interpreter, "-s", "-c", "import sys, numpy; print(sys.version, numpy.__version__)"],
                              env=interpreter_environment(), capture_output=True, text=True, check=True).stdout
    digest.update(versions.encode())
    return digest.hexdigest()[:24]


def keep(files: list[Path], site: Path, kept: Path) -> None:
    """``files`` (under ``site``) stored in the zip ``kept``, which appears only once complete."""
    kept.parent.mkdir(parents=True, exist_ok=True)
    partial = kept.with_name(f".{kept.name}.{os.getpid()}")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in files:
            archive.write(path, path.relative_to(site).as_posix())
    machine.replace(partial, kept)


def run_precompile(interpreter: str, site: Path) -> None:
    """``mixmedia.nodes.apps.precompile`` run by ``interpreter`` on the unpacked wheels in ``site`` (and nothing else of ours):
    numba's cache of every kernel, then, where that interpreter can build it (a C compiler and setuptools), the library of
    kernels compiled ahead of time (portable: pycc compiles for the platform's generic CPU), which serves the zip's first
    render without numba."""
    print(f"precompiling the kernels with {interpreter}", flush=True)
    done = precompile_in_site(interpreter, site, [])
    if done.returncode:
        raise SystemExit(f"build: precompiling the kernels with {interpreter} failed:\n{done.stdout}{done.stderr}")
    library = precompile_in_site(interpreter, site, ["--into", str(site / LIBRARY_FOLDER)])
    if library.returncode:
        print(f"the kernels not compiled ahead of time with {interpreter}: {library.stderr.strip()}", flush=True)


def precompile_in_site(interpreter: str, site: Path, args: list[str]) -> subprocess.CompletedProcess:
    code = (f"import sys; sys.path.insert(0, {str(site)!r}); import mixmedia.engine as engine; "
            f"assert engine.__file__.startswith({str(site)!r}), engine.__file__; "
            f"from mixmedia.nodes.apps.precompile import main; sys.exit(main({args!r}))")
    return subprocess.run([interpreter, "-s", "-c", code], env=interpreter_environment(), capture_output=True, text=True)


def wheel_with(wheel: Path, root: Path, files: list[Path], folder: Path) -> Path:
    """A copy of ``wheel`` in ``folder`` with ``files`` (paths under ``root``) added and listed in its RECORD."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / wheel.name
    with zipfile.ZipFile(wheel) as source, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
        record = next(name for name in source.namelist() if name.endswith(".dist-info/RECORD"))
        for info in source.infolist():
            if info.filename != record:
                out.writestr(info, source.read(info))
        lines = [line for line in source.read(record).decode().splitlines() if line and not line.startswith(record + ",")]
        for path in files:
            data, name = path.read_bytes(), path.relative_to(root).as_posix()
            out.writestr(name, data)
            digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
            lines.append(f"{name},sha256={digest},{len(data)}")
        out.writestr(record, "\n".join([*lines, f"{record},,"]) + "\n")
    return target
