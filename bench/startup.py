"""How long a command takes as a user meets it: whole processes, start-up included.

    python bench/startup.py [--repeat 5] [--mixmedia PATH]
    python bench/startup.py --fresh-install CHECKOUT [--fresh-install CHECKOUT2] [--system-site-packages]

Each row is the median of ``--repeat`` runs of a fresh process; the ratio is against ``python -c pass`` measured in
the same run (the machine is shared, so absolute times wander; the ratios less), and the CPU time (user + system) of
the process, which a busy machine disturbs least. The targets: ``--help`` 0.3 s, ``nodes`` 0.5 s, a 0.3 MP default
render 1.5 s. Three render rows tell the kernels' sources apart: numba with an empty cache folder (the first render
after an install), numba with its cache warm, and the library of kernels compiled ahead of time (built here first,
into a scratch folder, and timed), the last also with its standard error on a terminal, where the progress bar is
drawn (elsewhere tqdm is not imported). The last line is a second render inside one process: what a render costs with
no start-up at all. numba's own load (its import and one kernel from its cache) is timed too: the first render after
an install, numba's cache warm and no library being built beside it, is held to 2 s and to the render with the library
plus that load.

``--fresh-install CHECKOUT`` times instead what a new user meets, for each checkout given (say the main branch's and
this one): a new venv, ``pip install -e CHECKOUT`` (the README's command; with pip's cache warm, the downloads do not
count), then the first three renders at 0.3 MP, each a whole process, with empty numba and user cache folders (so
nothing an earlier install compiled is found) and whatever the install or the first render started in the background
left running beside them. ``--system-site-packages`` lets the venvs see this Python's packages (pip then installs
nothing else), which the project's CI machine does not.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from mixmedia.engine.runtime import machine
from timing import markdown_table, time_runs


def mixmedia_command(script: str | None) -> list[str]:
    script = script or shutil.which("mixmedia")
    return [script] if script else [sys.executable, "-m", "mixmedia.nodes.apps.cli"]


def run_on_a_terminal(argv: list[str], env: dict | None = None) -> None:
    """``argv`` with its standard error on a pseudo-terminal 100 columns wide, as in a user's terminal (where the
    progress bar is drawn)."""
    status = machine.run_on_a_terminal(argv, env)
    if status:
        raise subprocess.CalledProcessError(status, argv)


def median_seconds(argv: list[str], repeat: int, env: dict | None = None, before=None,
                   terminal: bool = False) -> tuple[float, float]:
    """Medians of the wall-clock time and of the CPU time (user + system) of ``repeat`` runs of ``argv`` (its standard
    error on a terminal, or on nothing)."""
    cpu = []

    def run() -> None:
        used = machine.cpu_seconds(children=True) - machine.cpu_seconds()
        if terminal:
            run_on_a_terminal(argv, env)
        else:
            subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        cpu.append(machine.cpu_seconds(children=True) - machine.cpu_seconds() - used)

    return time_runs(run, repeat, before).median, statistics.median(cpu)


def second_render(photo: Path, work: Path) -> str:
    """A script that renders twice in one process and times the second: the floor of what a first render could cost."""
    render = f"render_file(load_preset('default'), Path({str(photo)!r}), Path({str(work / 'again.png')!r}))"
    return ("import time, sys; from pathlib import Path; from mixmedia.nodes.apps.rendering import render_file; "
            f"from mixmedia.nodes.presets import load_preset; {render}; start = time.perf_counter(); {render}; "
            "sys.stdout.write(f'{time.perf_counter() - start}')")


#: A kernel numba caches beside it: what loading numba and one cached kernel costs, a process's floor with numba.
NUMBA_LOAD = """
import numba

@numba.njit(cache=True, nogil=True)
def add(a, b):
    return a + b

add(1.0, 2.0)
"""


def fresh_install(checkout: Path, photo: Path, work: Path, system_site: bool) -> list[str]:
    """The seconds of ``pip install -e checkout`` in a new venv and of its first three renders (a table's row)."""
    venv = work / f"venv-{checkout.name}"
    subprocess.run([sys.executable, "-m", "venv", *(["--system-site-packages"] if system_site else []), str(venv)], check=True)
    caches = work / f"caches-{checkout.name}"
    env = {key: value for key, value in os.environ.items() if not key.startswith(("MIXMEDIA_", "NUMBA_"))}
    env.update(PIP_CACHE_DIR=os.environ.get("PIP_CACHE_DIR") or str(Path.home() / ".cache" / "pip"),  # pip's own, warm
               XDG_CACHE_HOME=str(caches / "user"), NUMBA_CACHE_DIR=str(caches / "numba"))
    shutil.rmtree(checkout / "engine" / "runtime" / "kernels", ignore_errors=True)  # an earlier install's library
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "-e", str(checkout)]
    install = time_runs(lambda: subprocess.run(pip, check=True, env=env, stdout=subprocess.DEVNULL), 1).median
    render = [str(venv / "bin" / "mixmedia"), "render", str(photo), "-o", str(work / "fresh.png")]
    renders = time_runs(lambda: subprocess.run(render, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
                        3).seconds
    built = sorted(path.name for path in checkout.glob("engine/runtime/kernels/*.json")) + sorted(
        path.name for path in (caches / "user" / "mixmedia" / "kernels").glob("*.json"))
    return [str(checkout), f"{install:.1f}", *(f"{seconds:.2f}" for seconds in renders),
            f"2.0 {'ok' if renders[0] <= 2.0 else 'OVER'}", ", ".join(built) or "none"]


def fresh_installs(checkouts: list[Path], system_site: bool) -> None:
    import cv2
    from skimage import data

    work = Path(tempfile.mkdtemp(prefix="mixmedia-fresh-"))
    photo = work / "photo.png"
    cv2.imwrite(str(photo), cv2.resize(data.astronaut(), (640, 480))[..., ::-1])  # 0.3 MP
    rows = [fresh_install(checkout.resolve(), photo, work, system_site) for checkout in checkouts]
    print(f"fresh venvs{' on the system site' if system_site else ''}: pip install -e, then three renders of 0.3 MP\n")
    print(markdown_table(["checkout", "pip install s", "1st render s", "2nd s", "3rd s", "target (1st) s", "libraries afterwards"],
                         rows))
    shutil.rmtree(work, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per row (the median is shown)")
    parser.add_argument("--mixmedia", metavar="PATH", help="the mixmedia script to time, e.g. a fresh venv's (default: the one on PATH)")
    parser.add_argument("--fresh-install", metavar="CHECKOUT", type=Path, action="append",
                        help="time pip install -e CHECKOUT in a new venv and its first three renders (repeatable)")
    parser.add_argument("--system-site-packages", action="store_true", help="the fresh venvs see this Python's packages")
    args = parser.parse_args()
    if args.fresh_install:
        return fresh_installs(args.fresh_install, args.system_site_packages)

    import cv2
    from skimage import data

    import mixmedia.engine
    import mixmedia.nodes

    # Python writes each module's bytecode on first import; where PYTHONDONTWRITEBYTECODE is set (as on these
    # machines) an edited module would be compiled again by every process timed here, which a user never sees.
    packages = [str(Path(package.__file__).parent) for package in (mixmedia.engine, mixmedia.nodes)]
    subprocess.run([sys.executable, "-m", "compileall", "-q", *packages], check=True, stdout=subprocess.DEVNULL)

    work = Path(tempfile.mkdtemp(prefix="mixmedia-startup-"))
    photo = work / "photo.png"
    cv2.imwrite(str(photo), cv2.resize(data.astronaut(), (640, 480))[..., ::-1])  # 0.3 MP
    mixmedia = mixmedia_command(args.mixmedia)
    print(f"timing {' '.join(mixmedia)}")
    cold_cache = work / "numba-cache"

    def empty_the_cache() -> None:
        shutil.rmtree(cold_cache, ignore_errors=True)

    render = [*mixmedia, "render", str(photo), "-o", str(work / "out.png")]
    numba_only = {**os.environ, "MIXMEDIA_AHEAD_OF_TIME": "off"}
    library = {**os.environ, "MIXMEDIA_KERNEL_LIBRARY": str(work / "kernels")}
    (work / "numba_load.py").write_text(NUMBA_LOAD, encoding="utf-8")
    numba_load = [sys.executable, str(work / "numba_load.py")]
    subprocess.run(numba_load, check=True)  # its kernel cached
    rows = [
        ("python -c pass (reference)", [sys.executable, "-c", "pass"], None, None, None),
        ("numba's load: import numba, one kernel from its cache", numba_load, None, None, None),
        ("python -c 'import numpy, cv2'", [sys.executable, "-c", "import numpy, cv2"], None, None, None),
        ("mixmedia --help", [*mixmedia, "--help"], None, None, 0.3),
        ("mixmedia presets", [*mixmedia, "presets"], None, None, None),
        ("mixmedia nodes", [*mixmedia, "nodes"], None, None, 0.5),
        ("render 0.3 MP, numba cache empty", render, {**numba_only, "NUMBA_CACHE_DIR": str(cold_cache)}, empty_the_cache, None),
        ("render 0.3 MP, numba cache warm", render, numba_only, None, None),
        ("render 0.3 MP, kernels compiled ahead of time", render, library, None, 1.5),
        ("the same on a terminal (progress bar drawn)", render, library, None, 1.5),
    ]
    subprocess.run(render, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=numba_only)  # warm cache
    build = time_runs(lambda: subprocess.run([sys.executable, "-m", "mixmedia.nodes.apps.precompile", "--ahead-of-time"],
                                             check=True, stdout=subprocess.DEVNULL, env=library), 1).median
    print(f"building the library of kernels compiled ahead of time took {build:.1f} s (once per install, in the background)\n")
    reference, table, measured = None, [], {}
    for label, argv, env, before, floor in rows:
        seconds, cpu = measured[label] = median_seconds(argv, args.repeat, env, before, terminal="terminal" in label)
        reference = reference or seconds
        mark = "" if floor is None else f"{floor:.1f} {'ok' if seconds <= floor else 'OVER'}"
        table.append([label, f"{seconds:.3f}", f"{seconds / reference:.1f}", f"{cpu:.2f}", mark])
    warm, library_row, load = "render 0.3 MP, numba cache warm", "render 0.3 MP, kernels compiled ahead of time", rows[1][0]
    first, floor = measured[warm][0], measured[library_row][0] + measured[load][0]
    table[[row[0] for row in table].index(warm)][4] = (f"2.0 and ≤ {floor:.2f} (library + numba's load) "
                                                       f"{'ok' if first <= min(2.0, floor) else 'OVER'}")
    again = statistics.median(float(subprocess.run([sys.executable, "-c", second_render(photo, work)], check=True,
                                                   capture_output=True, text=True, env=library).stdout)
                              for _ in range(args.repeat))
    table.append(["a second render in the same process (no start-up at all)", f"{again:.3f}", f"{again / reference:.1f}", "", ""])
    print(markdown_table(["command", "median s", "× python", "CPU s", "target s"], table))
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
