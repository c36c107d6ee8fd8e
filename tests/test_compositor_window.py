"""The "Mixed Media" compositor group in a real Blender 5.x window under Xvfb, used as a user uses it (xdotool's mouse and
keys): the compositor's Add menu, searched for the group, adds it; the Asset Shelf offers it.

Blender is ``$MIXMEDIA_BLENDER`` or ``blender`` on PATH (5.0 or later: the compositor's asset shelf and node-group
assets), with ``xvfb-run``, ``xdotool`` and ImageMagick's ``import``; without them the test skips with the reason, or
fails under ``MIXMEDIA_REQUIRE_BLENDER=1``. The library is registered as the extension registers it
(:func:`mixmedia.addon.compositor.assets.register_asset_library`), by that call itself: the test needs only Blender, so it runs
on a Blender whose Python the extension's wheels do not fit (Debian's 5.2.2 runs Python 3.14). Screenshots and the
session's report go to the artefacts folder, printed by the test; the shelf's tile and its tooltip are there to look
at (a shelf's contents have no Python API).

Run by Blender (``--python`` this file ``-- OUT ASSETS``), this file is the session.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: The bundled library: mixmedia.addon.compositor's ASSET_LIBRARY and ASSETS_DIR (not imported: the test needs only Blender).
LIBRARY, ASSETS = "Mixed Media", ROOT / "addon" / "assets"
#: Seconds between the session's steps: time for Blender (software OpenGL, shared cores) to draw and take the events.
STEP = 5
#: Pixels from the Asset Shelf's left to its All tab's tenth tile, after Blender 5.2.2's nine compositing assets: the
#: group's (no preview picture); hovered, its tooltip names it.
TENTH_TILE = 513
TIMEOUT = 240


# --- the session, inside Blender -------------------------------------------------------------------------------------


def session(out: str, assets: str) -> None:
    """Register the library, show the compositor, then one timer per step: Blender's event loop runs in between."""
    import bpy

    report = {"blender": bpy.app.version_string}

    def shot(name):
        subprocess.run(["import", "-window", "root", f"{out}/{name}.png"], check=False)

    def xdo(*args):
        subprocess.run(["xdotool", *map(str, args)], check=False)

    def editor(kind="WINDOW"):
        window = bpy.context.window_manager.windows[0]
        area = max(window.screen.areas, key=lambda a: a.width * a.height)
        return window, area, next(r for r in area.regions if r.type == kind)

    def point(window, region, fx, fy):
        """A point of ``region`` (fractions from its left and bottom) in X screen coordinates (from the top left)."""
        return int(region.x + fx * region.width), int(window.height - (region.y + fy * region.height))

    def move_to(x, y):
        xdo("mousemove", x + 4, y)
        time.sleep(0.2)
        xdo("mousemove", x, y)
        time.sleep(0.2)

    def groups_in_tree():
        tree = bpy.context.scene.compositing_node_group
        return [getattr(n.node_tree, "name", None) for n in tree.nodes if n.bl_idname == "CompositorNodeGroup"]

    def log_shelf_poll():
        """Record what the compositor's Asset Shelf answers for the group (its own asset_poll, called through)."""
        shelf = bpy.types.NODE_AST_compositor
        original = shelf.asset_poll.__func__

        def asset_poll(cls, asset):
            answer = original(cls, asset)
            if asset.name == "Mixed Media":
                report["shelf accepts it"] = answer
            return answer

        shelf.asset_poll = classmethod(asset_poll)

    def setup():
        log_shelf_poll()
        libraries = bpy.context.preferences.filepaths.asset_libraries
        if LIBRARY not in libraries:
            libraries.new(name=LIBRARY, directory=assets)  # what register_asset_library does
        bpy.context.scene.compositing_node_group = bpy.data.node_groups.new("Compositing", "CompositorNodeTree")
        editor()[1].ui_type = "CompositorNodeTree"

    def dismiss_splash():
        window, _, region = editor()
        move_to(*point(window, region, 0.2, 0.8))
        xdo("click", 1)  # a click outside the first-start splash closes it

    def hover_tile():
        shot("3-added")
        window, area, shelf = editor("ASSET_SHELF")
        move_to(shelf.x + TENTH_TILE, point(window, shelf, 0, 0.5)[1])

    def settle():
        shot("0-compositor")
        dismiss_splash()  # again, if the first click came before the splash took events (a harmless click if not)
        add_menu()  # once, so that Blender starts loading the asset libraries ("Loading Asset Libraries" in the menu)

    def close_menu():
        xdo("key", "Escape")

    def add_menu():
        window, area, region = editor()
        move_to(*point(window, region, 0.65, 0.7))
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.wm.call_menu(name="NODE_MT_add")

    def search():
        shot("1-add-menu")
        xdo("type", "--delay", "80", "Mixed Media")

    def pick():
        shot("2-add-menu-search")
        xdo("key", "Return")
        time.sleep(0.5)
        xdo("click", 1)  # the new node follows the mouse until a click puts it down

    def finish():
        shot("4-asset-shelf-tooltip")
        report["added from the Add menu"] = groups_in_tree()
        group = bpy.data.node_groups.get("Mixed Media")
        report["appended"] = None if group is None else {"type": group.bl_idname, "asset": group.asset_data is not None,
                                                         "width": group.default_group_node_width}
        Path(out, "report.json").write_text(json.dumps(report, indent=1))
        bpy.ops.wm.quit_blender()

    def step(function, delay):
        def run():
            try:
                function()
            except Exception as error:  # noqa: BLE001 — the report says which step failed and how
                report.setdefault("errors", []).append(f"{function.__name__}: {error!r}")
                if function is finish:
                    bpy.ops.wm.quit_blender()
            return None

        bpy.app.timers.register(run, first_interval=delay)

    for number, function in enumerate((setup, dismiss_splash, settle, close_menu, add_menu, search, pick, hover_tile, finish)):
        step(function, STEP * (number + 1))


if __name__ == "__main__" and "bpy" in sys.modules:
    session(*sys.argv[sys.argv.index("--") + 1:])


# --- the test --------------------------------------------------------------------------------------------------------


def window_tools(blender_binary) -> dict:
    """The X tools on PATH, and a Blender of 5.0 or later; else a skip (a failure under ``MIXMEDIA_REQUIRE_BLENDER=1``)."""
    import pytest

    found = {name: shutil.which(name) for name in ("xvfb-run", "xdotool", "import")}
    if not all(found.values()):
        reason = f"no {', no '.join(name for name, path in found.items() if not path)} (a Blender window under Xvfb needs them)"
        (pytest.fail if os.environ.get("MIXMEDIA_REQUIRE_BLENDER") == "1" else pytest.skip)(reason)
    done = subprocess.run([str(blender_binary), "-b", "--factory-startup", "--python-expr",
                           "import bpy; print('VERSION', *bpy.app.version)"], capture_output=True, text=True, timeout=120)
    version = tuple(int(v) for v in done.stdout.split("VERSION", 1)[1].split()[:3])
    if version < (5, 0, 0):
        pytest.skip(f"the compositor's asset shelf and node-group assets start with Blender 5.0; this is {version}")
    return found


def test_the_group_is_added_from_the_compositors_add_menu_in_a_window(blender_binary, artefacts, tmp_path):
    window_tools(blender_binary)
    out = artefacts / "compositor-window"
    out.mkdir(exist_ok=True)
    command = ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", str(blender_binary), "--factory-startup",
               "--python", __file__, "--", str(out), str(ASSETS)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT, env={**os.environ, "HOME": str(tmp_path)})
    print(f"\nscreenshots and report of the compositor window session: {out}")
    report_path = out / "report.json"
    assert report_path.is_file(), f"the session wrote no report (exit status {done.returncode}):\n{(done.stdout + done.stderr)[-3000:]}"
    report = json.loads(report_path.read_text())
    assert "errors" not in report, report["errors"]
    assert report["shelf accepts it"] is True  # the Asset Shelf's own poll
    assert report["added from the Add menu"] == ["Mixed Media"]  # searched, chosen and put down: one Group node of it
    assert {key: report["appended"][key] for key in ("type", "asset")} == {"type": "CompositorNodeTree", "asset": True}
