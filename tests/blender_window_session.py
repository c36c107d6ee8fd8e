"""Run inside a real Blender window (by tests/test_blender_window.py): use the Mixed Media editor as a user does.

    blender --python tests/blender_window_session.py -- ARTEFACTS_DIR PHOTO [BLEND ...]

Timers drive the steps (they fire in a window): for each .blend, open it, show its tree in the
Mixed Media editor with its sidebar, add every node type through the editor, open every sidebar
panel, press Evaluate, turn Auto update on and move a slider until the worker's result arrives,
Render Gallery and Use a look; a screenshot of the window after each step (ImageMagick's
``import``: Blender's own screenshot is black under Xvfb). ``report.json`` in ARTEFACTS_DIR
records what was checked; the test also counts tracebacks in Blender's output.
"""

from __future__ import annotations

import faulthandler
import importlib
import json
import os
import subprocess
import sys
import time
import traceback
from pathlib import Path

import bpy

ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ARTEFACTS, PHOTO, BLENDS = Path(ARGS[0]), ARGS[1], ARGS[2:]
REPORT = {"steps": [], "problems": [], "sizes": {}, "screenshots": []}
#: Seconds to wait for the automatic evaluation's worker to deliver.
AUTO_UPDATE_TIMEOUT = 60.0


def problem(text: str) -> None:
    REPORT["problems"].append(text)
    print("MIXMEDIA-WINDOW PROBLEM:", text, flush=True)


def save_report() -> None:
    (ARTEFACTS / "report.json").write_text(json.dumps(REPORT, indent=1))


def shoot(name: str):
    """Steps: show the sidebar's Mixed Media tab, let the window draw, take a screenshot."""
    sidebar_tab("Mixed Media")
    yield 0.4
    screenshot(name)


def screenshot(name: str) -> None:
    path = ARTEFACTS / f"{len(REPORT['screenshots']):02d}_{name}.png"
    subprocess.run(["import", "-window", "root", str(path)], check=True, timeout=60)
    REPORT["screenshots"].append(path.name)


def editor():
    """The window, the Mixed Media editor's area (the largest) and its WINDOW region."""
    window = bpy.context.window_manager.windows[0]
    area = max(window.screen.areas, key=lambda a: a.width * a.height)
    if area.ui_type != "MixmediaNodeTree":
        area.ui_type = "MixmediaNodeTree"
    region = next(r for r in area.regions if r.type == "WINDOW")
    return window, area, region


def override():
    window, area, region = editor()
    return bpy.context.temp_override(window=window, area=area, region=region, screen=window.screen)


def addon_module(name: str):
    """A module of the add-on that registered the Mixed Media tree: the installed extension is its own package
    (``bl_ext.user_default.mixmedia``), with its own state, beside the ``mixmedia.addon`` of its wheel."""
    package = bpy.types.NodeTree.bl_rna_get_subclass_py("MixmediaNodeTree").__module__.rsplit(".", 1)[0]
    return importlib.import_module(f"{package}.{name}")


def the_tree():
    return next(t for t in bpy.data.node_groups if t.bl_idname == "MixmediaNodeTree")


def show(tree) -> None:
    """The tree in the editor, with the sidebar's Mixed Media tab."""
    _, area, _ = editor()
    space = area.spaces.active
    space.node_tree = tree
    space.show_region_ui = True


def sidebar_tab(name: str) -> None:
    """Open a tab of the sidebar (its tabs exist once it has drawn)."""
    _, area, _ = editor()
    sidebar = next(r for r in area.regions if r.type == "UI")
    try:
        sidebar.active_panel_category = name
    except TypeError:  # its tabs exist once it has drawn
        return
    sidebar.tag_redraw()


def view_all() -> None:
    with override():
        bpy.ops.node.view_all()


class Session:
    """The steps, one per timer call; each returns the seconds until the next (None: done)."""

    def __init__(self):
        self.steps = self.plan()

    def plan(self):
        yield from self.setup()
        for blend in BLENDS:
            yield from self.example(blend)
        yield from self.finish()

    def __call__(self):
        try:
            delay = next(self.steps)
        except StopIteration:
            return None
        except Exception:
            problem("session step failed:\n" + traceback.format_exc())
            save_report()
            bpy.ops.wm.quit_blender()
            return None
        save_report()
        return delay

    def setup(self):
        bpy.context.preferences.view.show_splash = False
        bpy.context.preferences.view.smooth_view = 0  # view_all at once, not animated
        editor()
        yield 0.5

    def example(self, blend: str):
        name = Path(blend).stem
        REPORT["steps"].append(f"open {name}")
        bpy.ops.wm.open_mainfile(filepath=blend, load_ui=False)
        yield 0.5
        tree = the_tree()
        photo = bpy.data.images.load(PHOTO, check_existing=True)
        for node in tree.nodes:
            if getattr(node, "mm_type", "") == "image_input":
                node.blender_image = photo
        show(tree)
        yield 0.5
        view_all()
        yield 0.5
        self.check_sizes(tree, name)
        yield from shoot(f"{name}_opened")

        REPORT["steps"].append(f"{name}: evaluate")
        with override():
            bpy.ops.mixmedia.evaluate_tree()
        thumbnails = addon_module("thumbnails")
        missing = [n.name for n in tree.nodes if hasattr(n, "mm_type") and thumbnails.icon_id(n) == 0]
        if missing:
            problem(f"{name}: no preview after Evaluate for {missing}")
        yield 1.0
        view_all()
        yield 0.5
        self.check_sizes(tree, name + " with previews")
        yield from shoot(f"{name}_evaluated")
        for node in tree.nodes:  # a close-up: the nodes around the first Poisson Fuse
            node.select = node.name in ("mask1", "fuse1", "mask2", "color")
        with override():
            bpy.ops.node.view_selected()
        for node in tree.nodes:
            node.select = False
        yield 0.5
        yield from shoot(f"{name}_evaluated_closeup")

        REPORT["steps"].append(f"{name}: every sidebar panel")
        color = next(n for n in tree.nodes if getattr(n, "mm_type", "") == "color_mix")
        tree.nodes.active = color
        color.select = True
        yield 0.5
        yield from shoot(f"{name}_node_panel")

        REPORT["steps"].append(f"{name}: auto update and a slider")
        state = addon_module("state")
        color_id = addon_module("convert").graph_ids(tree)[color.name]
        before = state.state(tree).executor.evaluations[color_id]
        tree.auto_update = True
        color.mm_alpha = 0.9 if color.mm_alpha < 0.8 else 0.2
        started = time.monotonic()
        while True:
            yield 0.2
            if state.state(tree).executor.evaluations[color_id] > before and state.progress(tree) is None:
                REPORT["steps"].append(f"{name}: auto update arrived after {time.monotonic() - started:.1f} s")
                break
            if time.monotonic() - started > AUTO_UPDATE_TIMEOUT:
                problem(f"{name}: the automatic evaluation did not arrive within {AUTO_UPDATE_TIMEOUT:.0f} s")
                break
        if state.state(tree).error:
            problem(f"{name}: auto update: {state.state(tree).error}")
        tree.auto_update = False
        yield 0.5
        yield from shoot(f"{name}_slider_moved")

        REPORT["steps"].append(f"{name}: add every node type through the editor")
        self.add_every_node(tree, name)
        yield 0.5
        view_all()
        yield 0.5
        yield from shoot(f"{name}_every_node")
        for node in [n for n in tree.nodes if n.name.startswith("added ")]:
            tree.nodes.remove(node)

        if blend == BLENDS[0]:
            yield from self.gallery(tree, name)

    def add_every_node(self, tree, name: str) -> None:
        from mixmedia.nodes import NODE_TYPES

        node_idname = addon_module("tree").node_idname

        top = max(n.location.y for n in tree.nodes) + 800
        for k, type_id in enumerate(NODE_TYPES):
            with override():
                result = bpy.ops.node.add_node(type=node_idname(type_id), use_transform=False)
            if result != {"FINISHED"}:
                problem(f"{name}: adding {type_id} through the editor: {result}")
                continue
            node = tree.nodes.active
            node.name = f"added {type_id}"
            node.location = (320.0 * (k % 10), top + 700.0 * (k // 10))

    def gallery(self, tree, name: str):
        REPORT["steps"].append(f"{name}: render gallery")
        started = time.monotonic()
        with override():
            result = bpy.ops.mixmedia.design_gallery()
        REPORT["steps"].append(f"{name}: gallery {result} in {time.monotonic() - started:.1f} s")
        if result != {"FINISHED"} or "MM Design Gallery" not in bpy.data.images:
            problem(f"{name}: Render Gallery gave {result}")
        yield 0.5
        REPORT["steps"].append(f"{name}: use a look")
        looks = [item.identifier for item in tree.bl_rna.properties["look"].enum_items]
        tree.look = looks[5]
        with override():
            result = bpy.ops.mixmedia.use_look()
        if result != {"FINISHED"}:
            problem(f"{name}: Use Look gave {result}")
        yield 0.5
        view_all()
        yield 0.5
        self.check_sizes(tree, name + " after Use")
        yield from shoot(f"{name}_look_used")

    def check_sizes(self, tree, where: str) -> None:
        """Compare what Blender drew (``node.dimensions``) with the layout's estimate, and look for overlaps."""
        from mixmedia.nodes import NODE_TYPES

        layout = addon_module("layout")

        boxes, sizes = [], {}
        for node in tree.nodes:
            if not hasattr(node, "mm_type"):
                continue
            drawn = (round(node.dimensions.x, 1), round(node.dimensions.y, 1))
            estimate = layout.node_size(NODE_TYPES[node.mm_type], node.width)
            sizes[node.name] = {"type": node.mm_type, "drawn": drawn, "estimate": estimate, "width": node.width}
            if drawn[1] > estimate[1] + 1 or drawn[0] > estimate[0] + 1:
                problem(f"{where}: node {node.name!r} is drawn {drawn}, larger than the layout's estimate {estimate}")
            boxes.append((node.name, node.location.x, node.location.y, *drawn))
        REPORT["sizes"][where] = sizes
        for pair in layout.overlapping(boxes):
            problem(f"{where}: nodes {pair} overlap as drawn")
        if any(n.select for n in tree.nodes) and "after Use" not in where and "previews" not in where:
            problem(f"{where}: nodes are selected")

    def finish(self):
        REPORT["steps"].append("done")
        save_report()
        bpy.ops.wm.quit_blender()
        yield None


def main() -> None:
    """Check the extension is there (or, with MIXMEDIA_FROM_SOURCE=1, register the source tree that the caller put on
    Python's path), then start the steps."""
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    faulthandler.enable()  # a crash in Blender prints the Python line that led to it
    if bpy.types.NodeTree.bl_rna_get_subclass_py("MixmediaNodeTree") is not None:
        REPORT["registered_by"] = "extension"
    elif os.environ.get("MIXMEDIA_FROM_SOURCE") == "1":
        from mixmedia import addon

        addon.register()
        REPORT["registered_by"] = "source"
    else:
        problem("the Mixed Media node tree is not registered: is the extension installed and enabled?")
        save_report()
        bpy.ops.wm.quit_blender()
        return
    bpy.app.timers.register(Session(), first_interval=1.0, persistent=True)

main()
