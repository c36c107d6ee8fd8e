"""Fixtures shared by the tests in real Blender: the bpy module with the add-on, and a real Blender binary (headless, and in
a window under Xvfb)."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

EXIT_STATUS = pytest.StashKey[int]()

_spec = importlib.util.spec_from_file_location("blender_matrix", Path(__file__).with_name("blender_matrix.py"))
matrix = sys.modules["blender_matrix"] = importlib.util.module_from_spec(_spec)  # dataclasses look their module up
_spec.loader.exec_module(matrix)
#: The matrix cells running in the background (tests/test_blender_matrix.py waits for them).
CELL_RUNS = pytest.StashKey["matrix.CellRuns"]()

# The kernels are numba's in the tests, and no render starts a background build of the library compiled ahead of time
# (tests/test_ahead_of_time.py turns it on where it is tested).
os.environ.setdefault("MIXMEDIA_AHEAD_OF_TIME", "off")


@pytest.fixture(scope="module")
def bpy(tmp_path_factory):
    """bpy with the add-on registered, Blender's user folders in a temporary directory."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("BLENDER_USER_RESOURCES", str(tmp_path_factory.mktemp("blender-user")))
        module = pytest.importorskip("bpy")
        from mixmedia import addon

        addon.register()
        yield module
        module.ops.wm.read_factory_settings(use_empty=True)  # bpy 4.2 crashes at exit with a tree of an unregistered type loaded
        addon.unregister()


@pytest.fixture
def blank(bpy):
    """An empty Blender file for each test (the add-on's tests)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy


@pytest.fixture(scope="module")
def photo_path(tmp_path_factory):
    """A small photo file (scikit-image's coffee, 96×64) for the add-on's trees."""
    import cv2
    import numpy as np
    from skimage import data

    from mixmedia import engine
    from mixmedia.engine.io.images import Picture

    rgb = cv2.resize(data.coffee(), (96, 64), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    return engine.write(tmp_path_factory.mktemp("photo") / "coffee.png", Picture(rgb))


def missing(reason: str):
    """Skip for ``reason`` — or fail, where the environment promises a Blender (``MIXMEDIA_REQUIRE_BLENDER=1``, a matrix cell)."""
    if os.environ.get("MIXMEDIA_REQUIRE_BLENDER") == "1":
        pytest.fail(f"required but missing: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def blender_binary() -> Path:
    """A real Blender executable: ``$MIXMEDIA_BLENDER`` or ``blender`` on PATH."""
    found = os.environ.get("MIXMEDIA_BLENDER") or shutil.which("blender")
    if not found:
        missing("no Blender binary (set MIXMEDIA_BLENDER or put blender on PATH; the Debian 13 cell of "
                "tests/blender_matrix.py has one)")
    return Path(found)


@pytest.fixture(scope="session")
def extension_zip(tmp_path_factory) -> Path:
    """The extension zip for this platform: ``$MIXMEDIA_EXTENSION_ZIP``, or built now."""
    given = os.environ.get("MIXMEDIA_EXTENSION_ZIP")
    if given:
        return Path(given)
    from mixmedia.addon import build

    try:
        build.extension_builder()  # inside the bpy module, or beside a Blender binary
    except SystemExit as reason:
        pytest.skip(str(reason))
    dist = tmp_path_factory.mktemp("dist")
    python = f"{sys.version_info.major}.{sys.version_info.minor}"
    subprocess.run([sys.executable, "-m", "mixmedia.addon.build", "--output-dir", str(dist), "--platform", "linux-x64",
                    "--python", python], check=True)
    (made,) = dist.glob(f"*linux*x64*python{python}.zip")
    return made


@pytest.fixture(scope="session")
def artefacts(tmp_path_factory) -> Path:
    """Where a test keeps what a person should look at (screenshots): ``$MIXMEDIA_ARTEFACTS`` or a temporary folder."""
    folder = Path(os.environ["MIXMEDIA_ARTEFACTS"]) if os.environ.get("MIXMEDIA_ARTEFACTS") else tmp_path_factory.mktemp("artefacts")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


#: Test modules that take a minute or more between them (zips built, fresh venvs, Blender binaries, clusters, the matrix):
#: ``pytest -m "not slow"`` leaves them out for a quick answer; the README's command runs everything.
SLOW_MODULES = {"test_blender_matrix", "test_fresh_install", "test_extension_wheels", "test_addon_install", "test_blender_binary",
                "test_ahead_of_time", "test_batch_dask", "test_platform_shapes", "test_video_fuzz", "test_farm",
                "test_extension_repository", "test_blender_window", "test_compositor_window", "test_addon_without_numpy"}
#: Single tests of other modules that take several seconds each (whole renders in fresh processes, waits bounded on
#: purpose), measured with ``--durations``: slow too.
SLOW_TESTS = {"test_max_size_decodes_a_large_jpeg_at_reduced_size_and_lets_it_through", "test_a_garbage_or_empty_blend_is_one_line",
              "test_a_scheduler_that_says_nothing_is_given_up_on_in_bounded_time",
              "test_render_from_a_blend_file_gives_the_pixels_of_mixmedia_render", "test_the_tasks_command_lines_render_their_chunks",
              "test_a_frame_range_of_a_shot_renders_from_a_blend_file_as_mixmedia_renders_it",
              "test_the_addon_render_stops_cleanly_when_asked", "test_the_progress_bar_shows_on_a_terminal_and_costs_nothing_elsewhere"}
#: Test modules that need a Blender (the bpy module or a binary); a test that asks for one by fixture is marked too.
BLENDER_MODULES = {"test_addon", "test_addon_animation", "test_addon_faults", "test_addon_install", "test_addon_levels",
                   "test_addon_without_numpy", "test_blend_examples",
                   "test_blender_binary", "test_blender_matrix", "test_blender_window", "test_compositor", "test_compositor_asset",
                   "test_compositor_window", "test_extension_repository", "test_farm"}
BLENDER_FIXTURES = {"bpy", "blender5", "blender_binary", "extension_zip"}


def pytest_collection_modifyitems(config, items):
    """The ``slow``, ``blender`` and ``platforms`` markers, given by module (and by fixture for ``blender``); the matrix's
    tests last, since they wait for the cells that run in the background."""
    items.sort(key=lambda item: item.path.stem == "test_blender_matrix")
    for item in items:
        module = item.path.stem
        if module in SLOW_MODULES or item.originalname in SLOW_TESTS:
            item.add_marker(pytest.mark.slow)
        if module in BLENDER_MODULES or BLENDER_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.blender)
        if module == "test_platform_shapes":
            item.add_marker(pytest.mark.platforms)


def pytest_collection_finish(session):
    """Start the matrix cells that were collected, beside the rest of the suite, as many at once as there are cores."""
    cells = [item.callspec.params["cell"] for item in session.items if item.path.stem == "test_blender_matrix"]
    if cells and matrix.enabled() and not session.config.option.collectonly:
        import psutil

        cores = len(psutil.Process().cpu_affinity()) if hasattr(psutil.Process, "cpu_affinity") else os.cpu_count()
        session.config.stash[CELL_RUNS] = matrix.CellRuns(cells, matrix.artefacts_folder(), cores or 1)


@pytest.fixture
def cell_runs(request):
    """The matrix cells running in the background, or None where the matrix does not run."""
    return request.config.stash.get(CELL_RUNS, None)


def pytest_sessionfinish(session, exitstatus):
    session.config.stash[EXIT_STATUS] = int(exitstatus)
    runs = session.config.stash.get(CELL_RUNS, None)
    if runs is not None:
        runs.stop()


def pytest_unconfigure(config):
    """End a bpy 4.5 run here, once every report is written: its module can deadlock at exit, its delayed-close thread's
    global state destroyed while that thread still waits on it (gdb: ``GlobalState::~GlobalState`` → ``pthread_cond_destroy``)."""
    bpy = sys.modules.get("bpy")
    if bpy is not None and tuple(bpy.app.version[:2]) == (4, 5) and EXIT_STATUS in config.stash:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(config.stash[EXIT_STATUS])


#: The photos of the batch tests (tests/test_batch.py, tests/test_batch_dask.py): four of scikit-image's.
BATCH_PHOTOS = ("coffee", "astronaut", "chelsea", "rocket")


@pytest.fixture(scope="session")
def write_photos():
    """``write_photos(folder, step)``: the batch tests' photos, every ``step``-th pixel, as PNGs in ``folder``; their paths."""
    import cv2
    from skimage import data

    def write(folder: Path, step: int) -> list[Path]:
        folder.mkdir(exist_ok=True)
        paths = [folder / f"{name}.png" for name in BATCH_PHOTOS]
        for name, path in zip(BATCH_PHOTOS, paths):
            cv2.imwrite(str(path), getattr(data, name)()[::step, ::step, ::-1])
        return paths

    return write


@pytest.fixture(scope="module")
def photos(write_photos, tmp_path_factory) -> list[Path]:
    """A batch of four small photos (a quarter of their size in each direction)."""
    return write_photos(tmp_path_factory.mktemp("photos"), 4)


@pytest.fixture(scope="module")
def serial(photos, tmp_path_factory) -> Path:
    """The batch rendered by the loop, the reference every cluster's outputs must equal byte for byte."""
    from mixmedia.nodes.apps import cli

    folder = tmp_path_factory.mktemp("serial")
    assert cli.main(["render", *map(str, photos), "-o", str(folder)]) == 0
    return folder


@pytest.fixture
def blender5(bpy):
    """``bpy`` emptied, for what starts with Blender 5.0 (the compositor as a scene's node group, rendered headless; the
    compositor's asset shelf); an older Blender skips, naming its version."""
    from mixmedia.addon import compositor

    if bpy.app.version < compositor.FIRST_BLENDER:
        pytest.skip(f"the compositor renders a node group headless, and has an asset shelf, from Blender 5.0 on; this is "
                    f"{bpy.app.version_string}")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy
