"""Run inside a real Blender window (by tests/test_blender_window.py), started with ``--enable-event-simulate``: Evaluate
as the sidebar's button runs it, its progress in the status bar, and Esc pressed while it runs.

    blender --enable-event-simulate --python tests/evaluate_window_session.py -- ARTEFACTS_DIR PHOTO

Evaluate is invoked as a click invokes it; the session's own timer keeps ticking while the run goes on (the window is
not blocked) and takes screenshots of the status bar; a simulated Esc cancels a run before its end. Then Ctrl G and Tab, pressed
over the editor as a person presses them: refused with nothing selected, a group of two filters, into it and out.
``evaluate.json`` in ARTEFACTS_DIR records what was measured.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import bpy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from window_steps import Report, addon_module, editor, fresh_window, override, run, show_tree  # noqa: E402

ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ARTEFACTS, PHOTO = Path(ARGS[0]), ARGS[1]
REPORT = Report(ARTEFACTS, "evaluate")
#: Seconds between the session's looks while a run goes on, and the longest a run may take here.
TICK, LONGEST = 0.1, 120.0


def running(tree) -> bool:
    return addon_module("state").progress(tree) is not None


def click_evaluate() -> set:
    with override():
        return bpy.ops.mixmedia.evaluate_tree("INVOKE_DEFAULT")


def watch(tree, name: str, press_escape_after: float | None = None):
    """Steps while ``tree`` runs: the gaps between ticks, a screenshot of the status bar, Esc if asked."""
    started, last, gaps, shot = time.monotonic(), time.monotonic(), [], False
    while running(tree) and time.monotonic() - started < LONGEST:
        yield TICK
        now = time.monotonic()
        gaps.append(now - last)
        last = now
        if not shot and now - started > 0.3:
            REPORT.screenshot(f"{name}_running")
            REPORT[f"{name}_status_during"] = addon_module("state").progress(tree)
            shot = True
        if press_escape_after is not None and now - started > press_escape_after:
            bpy.context.window_manager.windows[0].event_simulate(type="ESC", value="PRESS")
            bpy.context.window_manager.windows[0].event_simulate(type="ESC", value="RELEASE")
            press_escape_after = None
            REPORT[f"{name}_escape_at"] = now - started
    REPORT[f"{name}_seconds"] = time.monotonic() - started
    REPORT[f"{name}_longest_gap"] = max(gaps) if gaps else 0.0
    REPORT[f"{name}_ticks"] = len(gaps)
    yield 0.5  # the modal operator's last timer: it publishes and clears the status bar
    REPORT.screenshot(f"{name}_done")


def press(window, key: str, x: int, y: int, **modifiers) -> None:
    """A key pressed and released over the point (x, y) of the window, as a person's keyboard gives it."""
    for value in ("PRESS", "RELEASE"):
        window.event_simulate(type=key, value=value, unicode=key.lower() if len(key) == 1 and value == "PRESS" else None,
                              x=x, y=y, **modifiers)


def keys(tree):
    """Steps, pressed over the editor as a person presses them: Ctrl G with nothing selected (refused, with the reason
    in the status bar); two filters selected and Ctrl G (one group node in their place); Tab (into the group) and Tab
    again (back out)."""
    REPORT.step("Ctrl G by keys")
    window, area, region = editor()
    space = area.spaces.active
    x, y = region.x + region.width // 2, region.y + region.height // 2
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    for node in tree.nodes:
        node.select = False
    yield 0.5
    REPORT.screenshot("before_keys")
    before = len(tree.nodes)
    press(window, "G", x, y, ctrl=True)
    yield 0.5
    REPORT.screenshot("ctrl_g")
    REPORT["ctrl_g_nodes"] = [before, len(tree.nodes)]
    REPORT.step("Ctrl G on two selected filters, Tab in and out")
    x, y = x + region.width // 4, y - region.height // 4  # the mouse moved away: the refusal's popup closes
    for _ in range(3):
        window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
        yield 0.2
    for node in tree.nodes:
        node.select = node.name in ("paint0", "paint1")
    press(window, "G", x, y, ctrl=True)
    yield 0.5
    REPORT["grouped_nodes"] = len(tree.nodes)
    REPORT["ctrl_g_groups"] = sum(1 for n in tree.nodes if n.bl_idname.endswith("Group"))
    press(window, "TAB", x, y)
    yield 0.5
    REPORT["tab_in_path"] = [entry.node_tree.name for entry in space.path]
    press(window, "TAB", x, y)
    yield 0.5
    REPORT["tab_out_path"] = [entry.node_tree.name for entry in space.path]


def steps():
    yield from fresh_window()
    from mixmedia import nodes

    tree = addon_module("convert").new_tree(nodes.standard_graph(["watercolor", "oil", "pencil"]), "evaluate")
    tree.nodes["photo"].blender_image = bpy.data.images.load(PHOTO)
    yield from show_tree(tree, REPORT)
    REPORT.screenshot("idle")
    evaluations = addon_module("state").state(tree).executor.evaluations

    REPORT.step("evaluate, cancelled by Esc")
    REPORT["cancelled_click"] = sorted(click_evaluate())
    yield from watch(tree, "cancelled", press_escape_after=0.5)
    REPORT["cancelled_nodes_ran"] = sum(evaluations.values())
    REPORT["cancelled_result_written"] = "Mixed Media" in bpy.data.images
    REPORT["cancelled_error"] = addon_module("state").state(tree).error

    REPORT.step("evaluate to the end")
    REPORT["click"] = sorted(click_evaluate())
    yield from watch(tree, "evaluated")
    REPORT["nodes_ran"] = sum(evaluations.values())
    REPORT["result_written"] = "Mixed Media" in bpy.data.images
    REPORT["error"] = addon_module("state").state(tree).error
    REPORT["nodes"] = sum(1 for n in tree.nodes if hasattr(n, "mm_type"))
    yield from keys(tree)
    REPORT.step("done")
    REPORT.save()
    bpy.ops.wm.quit_blender()
    yield None


run(steps(), REPORT)
