"""The Mixed Media editor in a real Blender window under Xvfb, used as a user does: the examples, every node type and the
gallery (tests/blender_window_session.py); painting over the levels (tests/painting_window_session.py); Evaluate with its
status bar and Esc (tests/evaluate_window_session.py); the editor's habits (tests/habits_window_session.py); a slider
dragged with Auto update on (tests/drag_window_session.py). Each
screenshot a test looks at is checked by the pixels of a region the session's report names (tests/window_pictures.py).

Blender is ``$MIXMEDIA_BLENDER`` or ``blender`` on PATH, the X server ``xvfb-run``; without either the
test skips with the reason, unless ``MIXMEDIA_REQUIRE_BLENDER=1`` (then it fails). The extension is
installed the way users install it, ``blender --command extension install-file``, from
``$MIXMEDIA_EXTENSION_ZIP`` or from a zip built with ``mixmedia.addon.build`` for that Blender's
Python. Screenshots and the session's report are kept in ``$MIXMEDIA_ARTEFACTS`` (else pytest's
temporary folder); the test prints where.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from mixmedia import engine
from mixmedia.engine.io.images import Picture
from mixmedia.nodes.sockets import IMAGE
from tests.window_pictures import box, changed, image_pixels, near, status_bar, window_session

ROOT = Path(__file__).resolve().parent.parent
SESSION = Path(__file__).with_name("blender_window_session.py")
PAINTING_SESSION = Path(__file__).with_name("painting_window_session.py")
HABITS_SESSION = Path(__file__).with_name("habits_window_session.py")
EVALUATE_SESSION = Path(__file__).with_name("evaluate_window_session.py")
DRAG_SESSION = Path(__file__).with_name("drag_window_session.py")
EXAMPLES = sorted((ROOT / "blend_examples").glob("*.blend"))
#: Whole session: three examples, every node type, evaluations, auto update and the gallery (about 90 s measured).
TIMEOUT = 300


def tool(name: str, variable: str | None = None) -> str | None:
    return os.environ.get(variable) if variable and os.environ.get(variable) else shutil.which(name)


@pytest.fixture(scope="module")
def blender() -> str:
    found = {"Blender": tool("blender", "MIXMEDIA_BLENDER"), "xvfb-run": tool("xvfb-run"), "ImageMagick's import": tool("import")}
    missing = [name for name, path in found.items() if not path]
    if missing:
        reason = f"no {', no '.join(missing)} (set MIXMEDIA_BLENDER, or install them)"
        if os.environ.get("MIXMEDIA_REQUIRE_BLENDER") == "1":
            pytest.fail(reason)
        pytest.skip(reason)
    return found["Blender"]


def blender_python(blender: str, home: Path) -> str:
    done = subprocess.run([blender, "-b", "--factory-startup", "--python-expr", "import sys; print('PYTHON', *sys.version_info[:2])"],
                          capture_output=True, text=True, timeout=120, env=blender_env(home))
    return ".".join(re.search(r"^PYTHON (\d+) (\d+)$", done.stdout, re.M).groups())


def blender_env(home: Path) -> dict:
    """Blender's user folders (preferences, extensions) in a scratch home."""
    return {**os.environ, "HOME": str(home), "BLENDER_USER_RESOURCES": str(home / "blender")}


def extension_zip(blender: str, home: Path, folder: Path) -> Path:
    given = os.environ.get("MIXMEDIA_EXTENSION_ZIP")
    if given:
        return Path(given)
    from mixmedia.addon import build

    python = blender_python(blender, home)
    return build.build(folder, ("linux-x64",), (python,))["linux-x64", python]


@pytest.fixture(scope="module")
def installed(blender, tmp_path_factory) -> Path:
    """A scratch home whose Blender has the extension installed and enabled; returns the home."""
    home = tmp_path_factory.mktemp("blender-home")
    zip_path = extension_zip(blender, home, tmp_path_factory.mktemp("zip"))
    done = subprocess.run([blender, "--command", "extension", "install-file", "-r", "user_default", "-e", str(zip_path)],
                          capture_output=True, text=True, timeout=300, env=blender_env(home))
    assert done.returncode == 0, done.stdout + done.stderr
    return home


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory) -> Path:
    folder = Path(os.environ.get("MIXMEDIA_ARTEFACTS") or tmp_path_factory.mktemp("blender-window"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"\nscreenshots and report of the Blender window session: {folder}")
    return folder


@pytest.fixture(scope="module")
def photo(artefacts) -> Path:
    from skimage import data

    import cv2

    rgb = cv2.resize(data.coffee(), (360, 240), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    return engine.write(artefacts / "photo.png", Picture(rgb))


@pytest.fixture(scope="module")
def session(blender, installed, artefacts, photo) -> dict:
    """Run the session once; its report, with Blender's output and the tracebacks counted in it."""
    assert EXAMPLES, "no blend_examples/*.blend"
    command = ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", blender, "--python", str(SESSION), "--",
               str(artefacts), str(photo), *map(str, EXAMPLES)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT, env=blender_env(installed))
    log = done.stdout + done.stderr
    (artefacts / "blender.log").write_text(log)
    report_path = artefacts / "report.json"
    assert report_path.is_file(), f"the session wrote no report (exit status {done.returncode}):\n{log[-3000:]}"
    report = json.loads(report_path.read_text())
    report["log"], report["tracebacks"] = log, log.count("Traceback (most recent call last)")
    return report


def test_the_session_ran_every_step_with_no_traceback(session):
    assert session.get("registered_by") == "extension", session["problems"]
    assert session["steps"][-1] == "done", session["steps"]
    for example in EXAMPLES:
        steps = [s for s in session["steps"] if s.startswith(example.stem)]
        for what in ("evaluate", "every sidebar panel", "auto update arrived", "add every node type"):
            assert any(what in s for s in steps), (example.stem, what, steps)
    assert any("gallery {'FINISHED'}" in s for s in session["steps"]) and any("use a look" in s for s in session["steps"])
    assert session["tracebacks"] == 0, session["log"][-5000:]


def test_nodes_are_drawn_no_larger_than_the_layout_reserves_and_none_overlap(session):
    assert session["problems"] == []
    sizes = [size for where in session["sizes"].values() for size in where.values()]
    assert {size["type"] for size in sizes} >= {"image_input", "detail_map", "cluster", "close", "level_mask", "poisson_fuse",
                                                 "color_mix", "output"}
    assert all(size["drawn"][1] > 0 for size in sizes)  # drawn, so measured


def test_every_step_left_a_screenshot(session, artefacts):
    shots = [artefacts / name for name in session["screenshots"]]
    assert len(shots) >= 6 * len(EXAMPLES)
    for shot in shots:
        from mixmedia.engine import read

        picture = read(str(shot)).rgb
        assert picture.shape[:2] == (1000, 1600) and picture.std() > 0.02, shot  # not a black or blank capture


# --- the sessions of the workflows: painting over the levels, Evaluate from the interface, the editor's habits ---------


@pytest.fixture(scope="module")
def painting(blender, installed, artefacts, photo) -> dict:
    return window_session(PAINTING_SESSION, "painting", blender, blender_env(installed), artefacts, photo)


@pytest.fixture(scope="module")
def evaluating(blender, installed, artefacts, photo) -> dict:
    """The Evaluate session, in a Blender that takes simulated events (and no real ones): its Esc is pressed by the session."""
    return window_session(EVALUATE_SESSION, "evaluate", blender, blender_env(installed), artefacts, photo,
                          "--enable-event-simulate")


@pytest.fixture(scope="module")
def habits(blender, installed, artefacts, photo) -> dict:
    return window_session(HABITS_SESSION, "habits", blender, blender_env(installed), artefacts, photo)


@pytest.fixture(scope="module")
def dragging(blender, installed, artefacts) -> dict:
    """The drag session on a 1 MP photo (scikit-image's coffee, 1224×816)."""
    from skimage import data

    rgb = cv2.resize(data.coffee(), (1224, 816), interpolation=cv2.INTER_CUBIC).astype(np.float32) / 255
    photo = engine.write(artefacts / "photo_1mp.png", Picture(np.clip(rgb, 0, 1)))
    return window_session(DRAG_SESSION, "drag", blender, blender_env(installed), artefacts, photo)


# --- painting over the levels (tests/painting_window_session.py) ------------------------------------------------------


def test_the_painting_session_ran_every_step_with_no_traceback(painting):
    assert painting["problems"] == [] and painting["steps"][-1] == "done", painting["problems"] or painting["steps"]
    assert painting["evaluate"] == painting["bake"] == painting["brush"] == painting["evaluate_painted"] == ["FINISHED"]
    assert painting["strokes"] == [["FINISHED"]] * 3
    assert painting["tracebacks"] == 0, painting["log"][-5000:]


def test_the_sidebar_shows_the_tree_and_a_menu_changes_its_node_in_a_window(painting):
    assert painting["menus_before"] == ["watercolor", "oil", "pencil"]
    assert painting["menus_after"] == ["watercolor", "cartoon", "pencil"]
    assert painting["paint1_after"] == "filter.cartoon" and painting["paint1_links_kept"]
    shot = painting["screenshots"]["level_changed"]
    rows, columns = box(shot, "sidebar_box")
    before, after = painting["pixels"]["levels_shown"][rows, columns], painting["pixels"]["level_changed"][rows, columns]
    changed_rows = np.flatnonzero((np.abs(after - before).max(axis=2) > 0.1).any(axis=1))
    assert changed_rows.size > 0, "the sidebar did not change"
    assert changed_rows.max() - changed_rows.min() < 30  # one row of the panel: the Level 2 menu's


def test_the_baked_level_map_is_shown_in_the_paint_mode(painting):
    from mixmedia.nodes.pictures import level_palette

    shot = painting["screenshots"]["baked"]
    assert shot["editor"] == "IMAGE_EDITOR" and shot["image"] == "close Levels"
    shown = painting["pixels"]["baked"][box(shot, "image_box")]
    shares = [near(shown, color).mean() for color in level_palette(3)]
    assert min(shares) > 0.05 and sum(shares) > 0.9, shares  # the three levels' colours, and little else


def test_strokes_paint_the_high_level_where_they_went(painting):
    baked, seen = image_pixels(painting["pixels"]["baked"], painting["screenshots"]["baked"])
    painted, seen_too = image_pixels(painting["pixels"]["painted"], painting["screenshots"]["painted"])
    seen &= seen_too
    high = near(painted, painting["high_color"]) & ~near(baked, painting["high_color"]) & seen
    assert high.sum() > 0.8 * painting["became_high"] * seen.mean()  # what the image says was painted high, seen painted
    rows = np.flatnonzero(high.mean(axis=1) > 0.02) / high.shape[0]  # not the odd pixel on a level's edge, drawn a screen pixel off
    first, last = painting["became_high_rows"]
    assert abs((first + last) / 2 - 0.5) < 0.03 and last - first > 0.1  # around the strokes' rows, 0.45 to 0.55
    assert abs(rows.min() - first) < 0.01 and abs(rows.max() - last) < 0.01  # the window shows what the image holds
    assert painting["painted_pixels"] > 5000 and painting["became_high"] > 5000


def test_evaluate_paints_the_painted_region_with_the_high_levels_medium(painting):
    assert painting["mask_before_covered_painted"] < 0.05 and painting["mask_covers_painted"] == 1.0
    assert painting["pencil_gap_after"] < painting["pencil_gap_before"] / 4  # the fused painting carries the pencil's strokes there
    assert painting["result_change_inside"] > 4 * painting["result_change_outside"]
    shot = painting["screenshots"]["result_after"]
    rows, columns = box(shot, "image_box")
    difference = np.abs(painting["pixels"]["result_after"] - painting["pixels"]["result_before"])[rows, columns].mean(axis=2)
    height = rows.stop - rows.start
    band = slice(int(0.45 * height) - 10, int(0.55 * height) + 10)  # rows 0.45 to 0.55 from the bottom: the same from the top
    outside = np.concatenate([difference[: int(0.3 * height)], difference[int(0.7 * height):]])
    assert difference[band].mean() > 3 * outside.mean(), (difference[band].mean(), outside.mean())


# --- the editor's habits (tests/habits_window_session.py) -------------------------------------------------------------


def test_the_habits_session_ran_every_step_with_no_traceback(habits):
    assert habits["problems"] == [] and habits["steps"][-1] == "done", habits["problems"] or habits["steps"]
    assert habits["tracebacks"] == 0, habits["log"][-5000:]


def test_undo_and_redo_go_over_parameter_edits_media_and_deleted_nodes(habits):
    assert habits["undo_medium"] == ["filter.oil", 9, "oil"]  # the medium back, the edit before it kept
    assert habits["undo_param"] == ["filter.oil", False]
    assert habits["redo"] == ["filter.cartoon", "cartoon"]
    assert habits["undo_delete"] and habits["evaluate_after_undo"] == ["FINISHED"]
    assert changed(habits, "start", "medium_changed", "sidebar_box").sum() > 50  # Level 2 reads Cartoon
    assert changed(habits, "start", "medium_undone", "sidebar_box").mean() < 0.3 * changed(habits, "start", "medium_changed",
                                                                                           "sidebar_box").mean()
    assert changed(habits, "medium_changed", "medium_redone", "sidebar_box").mean() < 0.3 * changed(
        habits, "medium_undone", "medium_redone", "sidebar_box").mean()


def test_nodes_are_copied_and_pasted_within_a_file_and_into_another(habits):
    assert habits["copy"] == habits["paste"] == habits["paste_other_file"] == ["FINISHED"]
    assert habits["pasted"] == [["paint0.001", "filter.watercolor"], ["paint2.001", "filter.pencil"]]
    assert habits["pasted_settings"] == [12.5] and habits["keys_distinct"]
    assert habits["evaluate_with_pasted"] == ["FINISHED"]  # pasted, not linked yet: Evaluate still runs
    assert habits["pasted_other_file"] == ["filter.pencil", "filter.watercolor"]
    shown = habits["pixels"]["pasted_other_file"][box(habits["screenshots"]["pasted_other_file"], "region_box")]
    background = np.median(shown.reshape(-1, 3), axis=0)
    assert (np.abs(shown - background).max(axis=2) > 0.1).mean() > 0.005  # the two nodes drawn in the other file's tree


def test_mute_reroutes_and_frames_work_as_in_blenders_editors(habits):
    assert habits["mute"] == ["FINISHED"] and habits["muted"] and habits["muted_changes_result"] > 0.01
    assert habits["join"] == ["FINISHED"] and habits["framed"] == ["paint0", "paint1", "paint2"]
    assert habits["evaluate_framed"] == ["FINISHED"] and habits["framed_result_difference"] == 0.0
    assert changed(habits, "pasted", "muted").sum() > 100 and changed(habits, "muted", "reroute_and_frame").sum() > 100


def test_node_groups_are_made_entered_reused_and_undone_with_the_result_unchanged(habits):
    assert habits["blender_group_make_poll"] is False  # Blender's own Make Group acts on its built-in tree types only
    assert habits["make_group"] == ["FINISHED"] and habits["evaluate_grouped"] == ["FINISHED"]
    group = habits["group"]
    assert group["inputs"] == ["Image"] and group["outputs"] == ["Image", "Image"]  # the links across the cut, by name
    assert group["inner"] == ["Group Input", "Group Output", "paint0", "paint1"] and group["nodes"] == 14  # 15 - 2 + 1
    assert {"ctrl+G:mixmedia.make_group", "ctrl+alt+G:mixmedia.ungroup", "alt+G:mixmedia.ungroup", "TAB:mixmedia.edit_group",
            "ctrl+TAB:mixmedia.edit_group"} <= set(habits["group_keys"])
    assert habits["grouped_result_difference"] == 0.0 == habits["ungrouped_result_difference"]
    assert habits["tab_in"] == habits["tab_out"] == ["FINISHED"]
    assert habits["path_in"] == ["habits", group["tree"]] and habits["path_out"] == ["habits"]
    assert group["tree"] in habits["add_menu_groups"] and habits["add_group"] == ["FINISHED"]
    assert habits["added_group"] == {"tree": group["tree"], "inputs": 1, "outputs": 2}
    assert habits["ungroup"] == ["FINISHED"] and habits["ungrouped"] == ["paint0", "paint1", "paint2"]
    left, right = socket_dots(habits["pixels"]["grouped"], habits["screenshots"]["grouped"]["group_box"], IMAGE.color[:3])
    assert len(left) == 1 and len(right) == 2  # the group node drawn with its input and its two outputs
    assert min(x for x, _ in right) - max(x for x, _ in left) > 150 and abs(right[0][1] - right[1][1]) > 15
    assert changed(habits, "grouped", "inside_group").mean() > 0.01  # Tab showed the group's own tree


def test_an_imported_preset_is_drawn_with_no_two_nodes_overlapping(habits):
    imported = habits["imported"]
    assert habits["import"] == ["FINISHED"] and imported["tree"] == "portrait"
    assert imported["nodes"] == 14 and imported["drawn"] == 14  # every node drawn, so measured
    assert imported["overlaps"] == [] and imported["selected"] == 0
    shown = changed(habits, "reroute_and_frame", "preset_imported")
    assert shown.mean() > 0.01  # the editor shows the other tree


def test_the_menu_holds_every_operator_and_the_preferences_show(habits):
    menu = changed(habits, "before_menu", "menu")
    rows, columns = np.flatnonzero(menu.any(axis=1)), np.flatnonzero(menu.any(axis=0))
    assert 150 < columns.max() - columns.min() < 450 and 200 < rows.max() - rows.min() < 450  # a popup of eleven rows
    assert habits["one_thread"] and habits["preferences"] == {"threads": 0, "cache_folder": ""}
    assert habits["expand"] == ["FINISHED"] and habits["expanded"]
    opened = changed(habits, "preferences_closed", "preferences")
    rows = np.flatnonzero(opened.any(axis=1))
    assert rows.size and rows.max() - rows.min() > 150  # the add-on's box opened with its settings


def socket_dots(picture: np.ndarray, node_box, color, margin: int = 40) -> tuple[list, list]:
    """The centres (x, y) of the sockets of ``color`` drawn around a node's estimated box (Blender draws each as a dot
    of 5 to 16 pixels across), those left of the box's middle and those right of it."""
    from scipy import ndimage

    left, top, right, bottom = (int(v) for v in node_box)
    window = near(picture[top - margin:bottom + margin, left - margin:right + margin], color, 0.03)
    dots = [((x.start + x.stop) / 2 + left - margin, (y.start + y.stop) / 2 + top - margin)
            for y, x in ndimage.find_objects(ndimage.label(window)[0]) if 5 <= y.stop - y.start <= 16 and 5 <= x.stop - x.start <= 16]
    middle = (left + right) / 2
    return sorted(d for d in dots if d[0] < middle), sorted(d for d in dots if d[0] >= middle)


# --- Evaluate from the interface (tests/evaluate_window_session.py) ---------------------------------------------------


def test_evaluate_runs_with_the_window_responsive_and_its_progress_in_the_status_bar(evaluating):
    assert evaluating["problems"] == [] and evaluating["steps"][-1] == "done" and evaluating["tracebacks"] == 0, evaluating["log"][-3000:]
    assert evaluating["click"] == ["RUNNING_MODAL"]
    assert evaluating["result_written"] and evaluating["error"] == ""
    assert evaluating["nodes_ran"] > evaluating["cancelled_nodes_ran"]
    assert evaluating["cancelled_ticks"] > 5  # the session's timer went on while the run did: the window was not blocked
    text = np.abs(status_bar(evaluating, "cancelled_running") - status_bar(evaluating, "idle")).max(axis=2) > 0.2
    assert text.sum() > 200, "no progress in the status bar"


def test_escape_cancels_a_running_evaluate_and_keeps_the_tree_as_it_was(evaluating):
    assert evaluating["cancelled_click"] == ["RUNNING_MODAL"] and "cancelled_escape_at" in evaluating
    assert evaluating["cancelled_nodes_ran"] < evaluating["nodes"]  # it stopped before the end
    assert evaluating["nodes_ran"] == evaluating["nodes"]  # and the next Evaluate ran only the nodes it had not finished
    assert not evaluating["cancelled_result_written"] and evaluating["cancelled_error"] == ""
    message = np.abs(status_bar(evaluating, "cancelled_done") - status_bar(evaluating, "idle")).max(axis=2) > 0.2
    assert message.sum() > 200, "no message in the status bar after Esc"


def test_ctrl_g_and_tab_pressed_over_the_editor_group_two_filters_and_go_into_the_group(evaluating):
    assert evaluating["ctrl_g_nodes"] == [13, 13]  # nothing selected: nothing grouped, and the status bar says why
    message = np.abs(status_bar(evaluating, "ctrl_g") - status_bar(evaluating, "before_keys")).max(axis=2) > 0.2
    assert message.sum() > 200, "no message in the status bar after Ctrl G"
    assert evaluating["grouped_nodes"] == 12 and evaluating["ctrl_g_groups"] == 1  # two filters -> one group node
    inside = evaluating["tab_in_path"]
    assert len(inside) == 2 and inside[0] == "evaluate" and evaluating["tab_out_path"] == ["evaluate"]


# --- a slider dragged with Auto update on (tests/drag_window_session.py) ----------------------------------------------


def test_a_dragged_slider_shows_quick_looks_and_lands_on_the_full_size_result(dragging, artefacts):
    assert dragging["problems"] == [] and dragging["steps"][-1] == "done" and dragging["tracebacks"] == 0, dragging["log"][-3000:]
    (full_before, quick_before), (full_dragged, quick_dragged), (full_settled, quick_settled) = (
        dragging[f"paintings_{when}"] for when in ("before", "dragged", "settled"))
    assert dragging["error"] == "" and quick_dragged - quick_before >= 2  # quick looks in turn while the slider moved
    assert quick_settled - quick_before <= dragging["moves"] + 1  # edits coalesced: never a run per move queued up
    assert full_settled > full_dragged  # once let go, the full size
    assert dragging["settled_against_evaluate"] < 1e-5  # of the value let go at, as Evaluate gives it
    # What the Image Editor shows: a new picture as the drag ends, and once let go the result the image holds.
    idle, dragged, settled = (image_pixels(dragging["pixels"][shot], dragging["screenshots"][shot]) for shot in
                              ("idle", "dragging", "settled"))
    seen = idle[1] & dragged[1] & settled[1]
    assert seen.mean() > 0.5
    assert (np.abs(dragged[0] - idle[0]).max(axis=2) > 0.1)[seen].mean() > 0.02
    # Where the last value's result differs from the first (seen at the screen's scale), the screen shows the last.
    first, result = (cv2.blur(engine.read(str(artefacts / name)).rgb, (5, 5)) for name in ("drag_first.png", "drag_result.png"))
    shown = cv2.blur(settled[0], (5, 5))
    differ = seen & (np.abs(result - first).sum(axis=2) > 0.1)
    to_first, to_result = (np.abs(shown - picture)[differ].mean() for picture in (first, result))
    print(f"{differ.mean():.1%} differ; the settled screen to the first result {to_first:.4f}, to the last {to_result:.4f}")
    assert differ.mean() > 0.01 and to_result < 0.7 * to_first
    # The window kept drawing while the worker ran (the frame rate itself: python bench/interactive.py --window), and
    # auto update's own calls on Blender's thread (binding, publishing) took a small share of it: the runs are elsewhere.
    assert dragging["node_editor_fps"] > 0 and dragging["moves"] > 1
    assert 0 < dragging["timers_share"] < 0.2 and dragging["timers_longest"] < 0.25
