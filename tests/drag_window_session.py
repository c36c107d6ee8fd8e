"""Run inside a real Blender window (by tests/test_blender_window.py, or ``python bench/interactive.py --window``): a
medium's slider dragged with Auto update on, the result beside the node editor.

    blender --python tests/drag_window_session.py -- ARTEFACTS_DIR PHOTO [SECONDS]

The largest area shows the Output node's image, another the Mixed Media editor. After one evaluation, the session moves
the Oil node's Brush at every frame for SECONDS (default 4) as a drag moves it (the node's property, its editor
redrawn), and counts the frames each editor draws; then it lets go and waits for the full-size result. ``drag.json`` in
ARTEFACTS_DIR records the frames, the runs the drag started (quick looks and full-size runs) and the screenshots.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import bpy
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from window_steps import Report, addon_module, editor, fresh_window, override, run  # noqa: E402

ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ARTEFACTS, PHOTO = Path(ARGS[0]), ARGS[1]
DRAG_SECONDS = float(ARGS[2]) if len(ARGS) > 2 else 4.0
REPORT = Report(ARTEFACTS, "drag")
#: Seconds between the drag's moves: a frame of a 60 Hz display. The brush sweeps between these (px at 1 MP).
FRAME, BRUSHES = 1 / 60, (8.0, 30.0)
#: the times each editor drew, by editor type
DRAWN: dict[str, list[float]] = {"NODE_EDITOR": [], "IMAGE_EDITOR": []}
BEGUN: dict[str, list[float]] = {"NODE_EDITOR": [], "IMAGE_EDITOR": []}


def count_draws() -> list:
    """Draw handlers that note when each editor draws (and when its drawing began); returns them, to be removed."""
    handlers = []
    for space, kind in ((bpy.types.SpaceNodeEditor, "NODE_EDITOR"), (bpy.types.SpaceImageEditor, "IMAGE_EDITOR")):
        handlers.append((space, space.draw_handler_add(lambda kind=kind: BEGUN[kind].append(time.monotonic()), (), "WINDOW",
                                                       "PRE_VIEW")))
        handlers.append((space, space.draw_handler_add(lambda kind=kind: DRAWN[kind].append(time.monotonic()), (), "WINDOW",
                                                       "POST_PIXEL")))
    return handlers


def layout(tree):
    """Steps: the largest area an Image Editor showing the result, the next largest the Mixed Media editor."""
    window, area, _ = editor()
    area.ui_type = "IMAGE_EDITOR"
    area.spaces.active.image = bpy.data.images["Mixed Media"]
    nodes_area = max((a for a in window.screen.areas if a != area), key=lambda a: a.width * a.height)
    nodes_area.ui_type = "MixmediaNodeTree"
    nodes_area.spaces.active.node_tree = tree
    yield 0.5
    with override():
        bpy.ops.image.view_all(fit_view=True)
    region = next(r for r in nodes_area.regions if r.type == "WINDOW")
    with bpy.context.temp_override(window=window, area=nodes_area, region=region, screen=window.screen):
        bpy.ops.node.view_all()
    yield 0.5
    return nodes_area


def frames(kind: str, start: float, end: float) -> tuple[float, float]:
    """Frames a second an editor drew between two times, and the longest wait between two of its frames."""
    times = [t for t in DRAWN[kind] if start <= t <= end]
    gaps = [b - a for a, b in zip([start, *times], [*times, end])]
    return len(times) / (end - start), max(gaps)


def drawing(start: float, end: float) -> dict[str, float]:
    """Each editor's median seconds of drawing its picture (from before its view to after its last pixel)."""
    spans = {}
    for kind, begun in BEGUN.items():
        drawn = [t for t in DRAWN[kind] if start <= t <= end]
        each = [min((b for b in drawn if b >= a), default=a) - a for a in begun if start <= a <= end]
        spans[kind] = float(np.median(each)) if each else 0.0
    return spans


def time_timers() -> list[tuple[float, float]]:
    """Note when each of auto update's timers ran on Blender's thread (start, end): the add-on's own share of that thread.
    The timers are registered by the module's names, which are replaced here by timed ones."""
    auto_update, calls = addon_module("auto_update"), []

    def timed(timer):
        def call():
            start = time.monotonic()
            try:
                return timer()
            finally:
                calls.append((start, time.monotonic()))
        return call

    for name in ("_on_timer", "_on_poll"):
        setattr(auto_update, name, timed(getattr(auto_update, name)))
    return calls


def watch_runs(tree_state, seen: dict) -> None:
    """Note the run going on, if new: ``seen`` maps its id to (the run, kept so that its id is not reused; its kind)."""
    running = tree_state.running
    if running is not None and id(running) not in seen:
        seen[id(running)] = running, "quick" if getattr(running, "quick", False) else "full"


def idle(nodes_area, seconds: float):
    """Steps: the node editor redrawn at every frame with nothing to run: the frames the window draws by itself."""
    start = time.monotonic()
    while time.monotonic() - start < seconds:
        nodes_area.tag_redraw()
        yield FRAME
    REPORT["idle_fps"], REPORT["idle_longest_gap"] = frames("NODE_EDITOR", start, time.monotonic())
    REPORT["idle_drawing"] = drawing(start, time.monotonic())


def paintings(tree_state) -> tuple[int, int]:
    """How many times the Oil node has painted: at full size, and in quick looks."""
    proxy = getattr(tree_state, "proxy", None)
    return tree_state.executor.evaluations["paint1"], proxy.executor.evaluations["paint1"] if proxy else 0


def drag(tree, nodes_area, tree_state):
    """Steps: the Oil node's Brush moved at every frame for DRAG_SECONDS, its editor redrawn as a dragged field is."""
    node, seen, moves, moving = tree.nodes["paint1"], {}, 0, []
    REPORT["paintings_before"] = paintings(tree_state)
    timers = time_timers()
    start = time.monotonic()
    while (now := time.monotonic()) - start < DRAG_SECONDS:
        phase = (now - start) / DRAG_SECONDS
        moved = time.monotonic()
        node.mm_brush = BRUSHES[0] + (BRUSHES[1] - BRUSHES[0]) * (1 - abs(2 * phase - 1))  # up and back, ending near 8
        moving.append(time.monotonic() - moved)
        moves += 1
        nodes_area.tag_redraw()
        watch_runs(tree_state, seen)
        yield FRAME
    end = time.monotonic()
    REPORT.screenshot("dragging")  # the window as the drag ends: the latest quick look shown
    node.mm_brush = BRUSHES[0] + 2.0  # the value let go at
    REPORT["drag_seconds"], REPORT["moves"] = end - start, moves
    REPORT["node_editor_fps"], REPORT["node_editor_longest_gap"] = frames("NODE_EDITOR", start, end)
    REPORT["image_editor_fps"], REPORT["image_editor_longest_gap"] = frames("IMAGE_EDITOR", start, end)
    REPORT["dragged_drawing"] = drawing(start, end)
    spans = [b - a for a, b in timers if start <= a <= end] or [0.0]
    REPORT["timers_share"], REPORT["timers_longest"] = sum(spans) / (end - start), max(spans)
    REPORT["moves_share"] = sum(moving) / (end - start)  # the property set and the updates it calls
    REPORT["runs_during_drag"] = [kind for _, kind in seen.values()]
    REPORT["paintings_dragged"] = paintings(tree_state)
    return seen


def settle(tree_state, seen: dict):
    """Steps: until no edit waits and nothing runs or is owed; the seconds it took after the drag let go."""
    pending = addon_module("auto_update").pending
    start = time.monotonic()
    while (pending() or tree_state.running or getattr(tree_state, "owed", None)) and time.monotonic() - start < 60:
        watch_runs(tree_state, seen)
        yield FRAME
    yield 0.3  # the poll's last publish and redraw
    REPORT["settle_seconds"] = time.monotonic() - start
    REPORT["runs"] = [kind for _, kind in seen.values()]
    REPORT["paintings_settled"] = paintings(tree_state)


def save(name: str, rgb) -> None:
    from mixmedia.engine import write
    from mixmedia.engine.io.images import Picture

    write(ARTEFACTS / name, Picture(np.clip(rgb, 0, 1)))


def steps():
    yield from fresh_window()
    from mixmedia import nodes

    evaluate, state = addon_module("evaluate"), addon_module("state")
    tree = addon_module("convert").new_tree(nodes.standard_graph(["watercolor", "oil", "pencil"]), "drag")
    tree.nodes["photo"].blender_image = bpy.data.images.load(PHOTO)
    REPORT.step("evaluate once")
    started = time.monotonic()
    first = evaluate.evaluate(tree, preview=True).output
    REPORT["first_evaluate_seconds"] = time.monotonic() - started
    save("drag_first.png", first)
    nodes_area = yield from layout(tree)
    handlers = count_draws()
    REPORT.screenshot("idle")
    REPORT.step("idle")
    yield from idle(nodes_area, 1.5)
    REPORT.step("drag")
    tree.auto_update = True
    tree_state = state.state(tree)
    seen = yield from drag(tree, nodes_area, tree_state)
    REPORT.step("let go")
    yield from settle(tree_state, seen)
    REPORT.screenshot("settled")
    result = addon_module("bridge").read_image(bpy.data.images["Mixed Media"], "drag")  # sRGB, as the run gave it
    REPORT["settled_brush"] = tree.nodes["paint1"].mm_brush
    REPORT["error"] = tree_state.error
    REPORT["settled_against_evaluate"] = float(np.abs(result - evaluate.evaluate(tree, preview=True).output).max())
    save("drag_result.png", result)
    for space, handler in handlers:
        space.draw_handler_remove(handler, "WINDOW")
    REPORT.step("done")
    REPORT.save()
    bpy.ops.wm.quit_blender()
    yield None


run(steps(), REPORT)
