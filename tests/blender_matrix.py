"""The Blenders the add-on supports, each as an environment the tests can run in (the support matrix).

    python tests/blender_matrix.py            # build every cell that is missing, then print where each lives
    python tests/blender_matrix.py --run CELL # build CELL and run its tests (what tests/test_blender_matrix.py does)
    python tests/blender_matrix.py --build CELL   # build CELL only (CI builds the Debian unstable root beside the others)
    python tests/blender_matrix.py --exec "blender --version" [--cell debian-sid]   # a shell command in a Debian root, in /src

A test run starts every cell it collected in the background as soon as collection is done (:class:`CellRuns`, from
tests/conftest.py), as many at once as the machine has cores, beside the rest of the suite; the cells' tests, run last,
wait for their outcomes.

| cell        | Blender                      | Python | numpy | how                                                        |
|-------------|------------------------------|--------|-------|------------------------------------------------------------|
| bpy-5.0.1   | 5.0 (bpy module)             | 3.11   | 1.26  | the README's own test run (this interpreter)               |
| bpy-4.2.0   | 4.2 LTS (bpy module)         | 3.11   | 1.26  | a venv beside this Python                                  |
| bpy-4.5.3   | 4.5 LTS (bpy module)         | 3.11   | 1.26  | a venv beside this Python                                  |
| debian-13   | 5.3 (bpy 5.3.1) and Debian's | 3.13   | 2.x   | a Debian 13 root (debootstrap), entered with unshare+chroot |
|             | own `blender` 4.3.2 binary   |        |       | the binary headless and in a real window under Xvfb        |
| debian-sid  | Debian unstable's `blender`  | 3.14   | 2.4   | a Debian unstable root: the binary headless (SID_TESTS)     |
|             | 5.2 binary                   |        |       |                                                            |

Everything is kept in ``$MIXMEDIA_MATRIX_CACHE`` (default ``~/.cache/mixmedia``) and rebuilt only when
its recipe changes; a Debian root is entered in a private mount namespace, so no mount outlives a run.
A cell that cannot be built here (not root, no network) raises :class:`Unavailable` with the reason.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

SOURCE = Path(__file__).resolve().parent.parent
#: Debian's blender does not depend on numpy, which the add-on needs (a user installs it the same way).
ROOT_PACKAGES = ("blender", "python3-numpy", "xvfb", "xauth", "libgl1-mesa-dri", "libglx-mesa0", "libegl-mesa0", "imagemagick",
                 "nodejs")  # Node.js runs the Flamenco job script (tests/test_flamenco.py)
#: The add-on's tests: what every Blender cell runs (the Debian cell runs the whole suite).
ADDON_TESTS = ("tests/test_addon.py", "tests/test_addon_faults.py", "tests/test_addon_levels.py", "tests/test_addon_groups.py",
               "tests/test_addon_install.py", "tests/test_blend_examples.py")


class Unavailable(Exception):
    """This machine cannot build the cell (the message says why)."""


@dataclass(frozen=True)
class Cell:
    name: str
    blender: str
    python: str
    numpy: str
    recipe: tuple[str, ...]  # what the environment is made of (with the checkout's path, for an editable install): a change rebuilds it

    @property
    def key(self) -> str:
        return hashlib.sha256(json.dumps(self.recipe).encode()).hexdigest()[:16]


#: Blender 4.2 to 5.0 bundle numpy 1.26.4; bpy 4.2.0 from PyPI does not pin it, so the cell does.
VENV_CELLS = {
    version: Cell(f"bpy-{version}", blender, "3.11", "1.26",
                  (f"bpy=={version}", "numpy==1.26.4", "-e", f"{SOURCE}[test-engine]", "opencv-contrib-python-headless<4.12"))
    for version, blender in (("4.2.0", "4.2 LTS"), ("4.5.3", "4.5 LTS"))
}
DEBIAN = Cell("debian-13", "5.3 (bpy 5.3.1) + Debian's blender 4.3.2", "3.13", "2.x",
              ("trixie", *ROOT_PACKAGES, "bpy==5.3.1", "-e", "/src[test]"))
#: Debian unstable: its blender 5.2 on the system's Python 3.14. No bpy runs Python 3.14, so the tests' own Python is a venv
#: of the root's python3 without Blender, and the zip is built there with the binary's extension tool (addon/build.py).
#: Debian's blender 5.2.2 does not pull python3-cattr and python3-requests, without which its Extensions add-on fails to
#: register (a traceback at start).
SID_PACKAGES = ("blender", "python3-numpy", "python3-cattr", "python3-requests", "python3-venv", "python3-pip", "mount")
SID = Cell("debian-sid", "Debian's blender 5.2", "3.14", "2.4",
           ("sid", *SID_PACKAGES, "-e", "/src[test-engine]"))
#: What the Debian unstable cell runs: the tests of the real binary with the cp314 zip (the add-on's bpy-module tests need
#: a bpy, which Python 3.14 has none of).
SID_TESTS = ("tests/test_blender_binary.py", "tests/test_addon_without_numpy.py", "tests/test_farm.py",
             "tests/test_extension_repository.py")
ROOTS = {DEBIAN.name: DEBIAN, SID.name: SID}
#: What each root's pytest runs. The Debian 13 cell: every test that needs a Blender, the main jobs in Pythons shaped like
#: Windows' and macOS', and the rest of the suite but its slow tests of things no Blender or numpy version changes (zips
#: for every platform, fresh venvs, clusters): all on numpy 2 and Python 3.13. Not the compositor's Asset Shelf window
#: test, which needs a Blender 5 binary (Debian 13's is 4.3.2), nor the real binary's farm and repository tests, which the
#: Debian unstable cell runs.
ROOT_TESTS = {DEBIAN.name: ("--ignore=tests/test_blender_matrix.py", "--ignore=tests/test_compositor_window.py",
                            "--ignore=tests/test_farm.py", "--ignore=tests/test_extension_repository.py",
                            "-m", "'blender or platforms or not slow'", "tests"),
              SID.name: SID_TESTS}
CELLS = {cell.name: cell for cell in (*VENV_CELLS.values(), DEBIAN, SID)}


def cache() -> Path:
    return Path(os.environ.get("MIXMEDIA_MATRIX_CACHE", "~/.cache/mixmedia")).expanduser()


def run(command: list[str], log: Path, **kwargs) -> None:
    """Run ``command``, its output appended to ``log``; a failure raises with the log's tail."""
    with log.open("a") as out:
        out.write(f"$ {' '.join(command)}\n")
        out.flush()
        done = subprocess.run(command, stdout=out, stderr=subprocess.STDOUT, **kwargs)
    if done.returncode:
        tail = log.read_text(errors="replace")[-3000:]
        raise RuntimeError(f"{command[0]} failed (exit {done.returncode}); {log}:\n{tail}")


@contextmanager
def locked(folder: Path):
    """One builder of ``folder`` at a time (two test runs may share the cache)."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    with open(folder.parent / f".{folder.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def built(folder: Path, cell: Cell) -> bool:
    stamp = folder / ".mixmedia-cell"
    return stamp.is_file() and stamp.read_text() == cell.key


def stamp(folder: Path, cell: Cell) -> None:
    (folder / ".mixmedia-cell").write_text(cell.key)
    (folder / ".mixmedia-dependencies").write_text(dependencies_key())


def dependencies_key() -> str:
    """mixmedia's declared dependencies (pyproject.toml): when they change, a cell reinstalls its editable mixmedia."""
    return hashlib.sha256((SOURCE / "pyproject.toml").read_bytes()).hexdigest()[:16]


def dependencies_current(folder: Path) -> bool:
    stamp = folder / ".mixmedia-dependencies"
    return stamp.is_file() and stamp.read_text() == dependencies_key()


#: A cell's editable install builds no kernel library: the tests run with it off (tests/conftest.py), and the zips a
#: cell installs carry their own.
INSTALL_ENV = {**os.environ, "MIXMEDIA_AHEAD_OF_TIME": "off"}


def venv(cell: Cell) -> Path:
    """The cell's venv, built beside this Python 3.11 if missing; returns its python."""
    if sys.version_info[:2] != (3, 11):
        raise Unavailable(f"{cell.name} needs Python 3.11 (Blender {cell.blender}'s); this is {sys.version.split()[0]}")
    folder = cache() / cell.name
    with locked(folder):
        if not built(folder, cell):
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir(parents=True)
            log = folder / "build.log"
            run([sys.executable, "-m", "venv", str(folder)], log)
            run([str(folder / "bin" / "python"), "-m", "pip", "install", "--quiet", *cell.recipe], log, env=INSTALL_ENV)
            stamp(folder, cell)
        elif not dependencies_current(folder):
            run([str(folder / "bin" / "python"), "-m", "pip", "install", "--quiet", *cell.recipe], folder / "build.log",
                env=INSTALL_ENV)
            stamp(folder, cell)
    return folder / "bin" / "python"


def debian_root(cell: Cell = DEBIAN) -> Path:
    """A Debian root (``cell`` is debian-13 or debian-sid) with Blender and the tests' Python venv."""
    if os.geteuid() != 0:
        raise Unavailable(f"the {cell.name} cell needs root (debootstrap, chroot, mount namespaces)")
    if shutil.which("unshare") is None:
        raise Unavailable(f"the {cell.name} cell needs unshare (util-linux)")
    root = cache() / cell.name
    with locked(root):
        if not built(root, cell):
            build_debian_root(root, cell)
        elif not dependencies_current(root):
            in_root(root, VENV_INSTALL[cell.name], root.parent / f"{cell.name}-build.log")
            stamp(root, cell)
    return root


#: Each root's test environment: for Debian 13, bpy 5.3.1 and mixmedia with its test extras in a Python 3.13 venv; for
#: Debian unstable, mixmedia with the engine's test extras in a Python 3.14 venv.
VENV_INSTALL = {DEBIAN.name: "MIXMEDIA_AHEAD_OF_TIME=off /v313/bin/pip install --quiet bpy==5.3.1 -e '/src[test]'",
                SID.name: "MIXMEDIA_AHEAD_OF_TIME=off /v314/bin/pip install --quiet -e '/src[test-engine]'"}
VENV_PYTHON = {DEBIAN.name: "/v313/bin/python", SID.name: "/v314/bin/python"}
#: Debian unstable's mirror serves a Release file past its Valid-Until date.
APT_UPDATE = {DEBIAN.name: "apt-get update -q", SID.name: "apt-get -o Acquire::Check-Valid-Until=false update -q"}


def build_debian_root(root: Path, cell: Cell) -> None:
    shutil.rmtree(root, ignore_errors=True)
    root.parent.mkdir(parents=True, exist_ok=True)
    log = root.parent / f"{cell.name}-build.log"
    log.write_text("")
    if shutil.which("debootstrap") is None:
        if shutil.which("apt-get") is None:
            raise Unavailable(f"the {cell.name} cell needs debootstrap, and this machine has no apt-get to install it")
        # Two roots may be built at once (CI builds Debian unstable's beside the others): wait for the other's install.
        run(["apt-get", "-o", "DPkg::Lock::Timeout=600", "install", "-y", "-q", "debootstrap"], log,
            env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})
    suite, packages = cell.recipe[0], ROOT_PACKAGES if cell is DEBIAN else SID_PACKAGES
    run(["debootstrap", "--variant=minbase", "--include=python3,python3-venv,python3-pip,ca-certificates", suite, str(root)], log)
    for name in ("etc/resolv.conf", "etc/ssl/certs/ca-certificates.crt", "etc/pip.conf"):
        if (Path("/") / name).is_file():
            shutil.copy2(Path("/") / name, root / name)
    in_root(root, f"{APT_UPDATE[cell.name]} && apt-get install -y -q --no-install-recommends " + " ".join(packages), log)
    venv_folder = VENV_PYTHON[cell.name].rsplit("/bin/", 1)[0]
    in_root(root, f"python3 -m venv {venv_folder} && " + VENV_INSTALL[cell.name], log)
    stamp(root, cell)


def root_command(root: Path, script: str, env: dict[str, str] | None = None, binds: dict[str, Path] | None = None) -> list[str]:
    """A command that runs ``script`` (sh) inside ``root``, with /src this checkout, in a mount namespace of its own."""
    binds = {"/src": SOURCE, "/root/.cache/pip": pip_cache(), **(binds or {})}
    mounts = [f"mount -t proc proc {root}/proc", f"mount --bind /dev {root}/dev", f"mount --bind /dev/pts {root}/dev/pts",
              f"mount -t tmpfs tmpfs {root}/dev/shm"]  # /dev/pts: pseudo-terminals, as on a Debian machine
    for inside, outside in binds.items():
        outside.mkdir(parents=True, exist_ok=True)
        (root / inside.lstrip("/")).mkdir(parents=True, exist_ok=True)
        mounts.append(f"mount --bind {outside} {root}{inside}")
    variables = {"HOME": "/tmp/home", "PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "LANG": "C.UTF-8", "DEBIAN_FRONTEND": "noninteractive", **(env or {})}
    inner = "mkdir -p /tmp/home && " + script
    chroot = ["chroot", str(root), "env", "-i", *(f"{k}={v}" for k, v in variables.items()), "sh", "-c", inner]
    return ["unshare", "--mount", "--fork", "sh", "-c", " && ".join(mounts) + " && exec " + " ".join(map(sh_quote, chroot))]


def in_root(root: Path, script: str, log: Path) -> None:
    run(root_command(root, script), log)


def pip_cache() -> Path:
    return Path(os.environ.get("PIP_CACHE_DIR", "~/.cache/pip")).expanduser()


def sh_quote(text: str) -> str:
    return "'" + text.replace("'", "'\\''") + "'"


@dataclass
class Outcome:
    passed: int
    failed: int
    skipped: int
    returncode: int  # pytest's: a crash at exit (Blender's, say) fails the cell though every test passed
    log: str

    @property
    def ok(self) -> bool:
        return self.failed == 0 and self.passed > 0 and self.returncode == 0


def enabled() -> bool:
    """Whether the matrix runs: always in CI; locally only when asked (``MIXMEDIA_MATRIX=1``: it builds ~3 GB)."""
    return os.environ.get("CI", "").lower() == "true" or os.environ.get("MIXMEDIA_MATRIX") == "1"


def artefacts_folder() -> Path:
    return Path(os.environ.get("MIXMEDIA_ARTEFACTS") or cache() / "artefacts")


class CellRuns:
    """Cells run in the background, ``workers`` at a time (longest first), while the rest of the suite runs."""

    def __init__(self, names: list[str], artefacts: Path, workers: int):
        order = sorted(names, key=lambda name: (name not in ROOTS, name))
        self._processes: list[subprocess.Popen] = []
        self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=max(1, workers), thread_name_prefix="matrix")
        self._runs = {name: self._pool.submit(run_cell, name, artefacts / name, self._processes) for name in order}

    def outcome(self, name: str) -> Outcome:
        """The outcome of cell ``name`` (waits for it); raises :class:`Unavailable` if the cell cannot be built here."""
        return self._runs[name].result()

    def stop(self) -> None:
        """End the cells still running or waiting (an interrupted test run), their processes' children first."""
        for run in self._runs.values():
            run.cancel()
        for process in self._processes:
            end_process_tree(process)
        self._pool.shutdown(wait=True)


def end_process_tree(process: subprocess.Popen) -> None:
    import psutil

    if process.poll() is not None:
        return
    try:
        family = psutil.Process(process.pid).children(recursive=True)
    except psutil.NoSuchProcess:
        family = []
    for member in (*family, process):
        try:
            member.kill()
        except (psutil.NoSuchProcess, ProcessLookupError):
            pass
    process.wait()


def run_cell(name: str, artefacts: Path, processes: list[subprocess.Popen] | None = None) -> Outcome:
    """Build cell ``name`` if needed and run its tests; ``artefacts`` receives the JUnit report, log and screenshots.
    The test process is added to ``processes`` while it runs (so that a stopped test run can end it)."""
    artefacts.mkdir(parents=True, exist_ok=True)
    cell = CELLS[name]
    variables = {"MIXMEDIA_MATRIX_CELL": name, "MIXMEDIA_REQUIRE_BLENDER": "1", "CI": os.environ.get("CI", "")}
    if name in ROOTS:
        root = debian_root(cell)
        variables.update(MIXMEDIA_ARTEFACTS="/artefacts", MIXMEDIA_WHEEL_CACHE="/wheel-cache")
        pytest_args = "-p no:cacheprovider -q -ra --junitxml=/artefacts/junit.xml " + " ".join(ROOT_TESTS[name])
        command = root_command(root, f"cd /src && {VENV_PYTHON[name]} -m pytest {pytest_args}", variables,
                               {"/artefacts": artefacts, "/wheel-cache": wheel_cache()})
        env = None
    else:
        python = venv(cell)
        command = [str(python), "-m", "pytest", "-p", "no:cacheprovider", "-q", "-ra", f"--junitxml={artefacts / 'junit.xml'}",
                   *ADDON_TESTS]
        env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "PYTEST"))} | variables
        env["MIXMEDIA_ARTEFACTS"] = str(artefacts)
    with (artefacts / "pytest.log").open("w") as log_file:
        process = subprocess.Popen(command, cwd=SOURCE, env=env, stdout=log_file, stderr=subprocess.STDOUT, text=True)
        if processes is not None:
            processes.append(process)
        returncode = process.wait()
    return outcome(artefacts / "junit.xml", (artefacts / "pytest.log").read_text(errors="replace"), returncode)


def wheel_cache() -> Path:
    return Path(os.environ.get("MIXMEDIA_WHEEL_CACHE", "~/.cache/mixmedia-wheels")).expanduser()


def outcome(junit: Path, log: str, returncode: int) -> Outcome:
    if not junit.is_file():
        return Outcome(0, 1, 0, returncode, log)
    suite = ElementTree.parse(junit).getroot()
    suite = suite if suite.tag == "testsuite" else suite.find("testsuite")
    tests, failures, errors, skipped = (int(suite.get(k, 0)) for k in ("tests", "failures", "errors", "skipped"))
    return Outcome(tests - failures - errors - skipped, failures + errors, skipped, returncode, log)


def where(cell: Cell) -> Path:
    """Build ``cell`` if it is missing; the folder it lives in."""
    return debian_root(cell) if cell.name in ROOTS else venv(cell).parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", choices=sorted(CELLS), help="build this cell and run its tests")
    parser.add_argument("--build", choices=sorted(CELLS), action="append", help="build only this cell (repeatable)")
    parser.add_argument("--artefacts", type=Path, default=cache() / "artefacts")
    parser.add_argument("--exec", dest="script", help="run this shell command inside a Debian root (--cell), in /src")
    parser.add_argument("--cell", choices=sorted(ROOTS), default=DEBIAN.name, help="the root of --exec (default: debian-13)")
    args = parser.parse_args(argv)
    if args.script:
        return subprocess.run(root_command(debian_root(ROOTS[args.cell]), "cd /src && " + args.script)).returncode
    if args.run:
        result = run_cell(args.run, args.artefacts / args.run)
        print(result.log[-4000:])
        print(f"{args.run}: {result.passed} passed, {result.failed} failed, {result.skipped} skipped, pytest exit {result.returncode}")
        return 0 if result.ok else 1
    for cell in (CELLS[name] for name in args.build) if args.build else CELLS.values():
        try:
            print(f"{cell.name:10} Blender {cell.blender}, Python {cell.python}: {where(cell)}", flush=True)
        except Unavailable as reason:
            print(f"{cell.name:10} unavailable: {reason}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
