"""What the window sessions (tests/*_window_session.py, run inside a real Blender window) share: the report, screenshots
with the boxes of what they show, the editor they drive, and the timer that takes their steps.

A session is a generator of steps: each yields the seconds until the next, so that Blender's event loop draws in
between. Screenshots are ImageMagick's ``import`` of the whole screen (Blender's own screenshot is black under Xvfb).
"""

from __future__ import annotations

import faulthandler
import importlib
import json
import subprocess
import traceback
from pathlib import Path

import bpy
import numpy as np


class Report:
    """What a session records, written to ``<artefacts>/<name>.json`` after every step; screenshots named after it."""

    def __init__(self, artefacts: Path, name: str):
        self.artefacts, self.name = artefacts, name
        self.data = {"steps": [], "problems": [], "screenshots": {}}

    def __setitem__(self, key, value):
        self.data[key] = value

    def step(self, text: str) -> None:
        self.data["steps"].append(text)

    def problem(self, text: str) -> None:
        self.data["problems"].append(text)
        print("MIXMEDIA-WINDOW PROBLEM:", text, flush=True)

    def save(self) -> None:
        (self.artefacts / f"{self.name}.json").write_text(json.dumps(self.data, indent=1))

    def screenshot(self, name: str) -> dict:
        """The window as a person sees it, and the screen boxes (left, top, right, bottom from the top left) of what the
        largest area shows: an Image Editor's image and the regions drawn over it, or a node editor's sidebar."""
        path = self.artefacts / f"{self.name}_{len(self.data['screenshots']):02d}_{name}.png"
        subprocess.run(["import", "-window", "root", str(path)], check=True, timeout=60)
        window, area, region = editor()
        shot = {"file": path.name, "editor": area.ui_type, "region_box": screen_box(window, region)}
        if area.type == "IMAGE_EDITOR":
            image = area.spaces.active.image
            (left, bottom), (right, top) = (region.view2d.view_to_region(u, v, clip=False) for u, v in ((0, 0), (1, 1)))
            shot.update(image=image.name, image_size=list(image.size),
                        image_box=[region.x + left, window.height - region.y - top, region.x + right, window.height - region.y - bottom],
                        covered_boxes=[screen_box(window, r) for r in area.regions  # drawn over the image (the asset shelf, say)
                                       if r.type != "WINDOW" and r.width > 1 and r.height > 1])
        elif area.type == "NODE_EDITOR":
            shot["sidebar_box"] = screen_box(window, next(r for r in area.regions if r.type == "UI"))
        shot["window_size"] = [window.width, window.height]
        self.data["screenshots"][name] = shot
        return shot


def screen_box(window, region) -> list[int]:
    """(left, top, right, bottom) of a region or area in screen pixels from the window's top left."""
    return [region.x, window.height - region.y - region.height, region.x + region.width, window.height - region.y]


def addon_module(name: str):
    """A module of the add-on that registered the Mixed Media tree (the installed extension is its own package)."""
    package = bpy.types.NodeTree.bl_rna_get_subclass_py("MixmediaNodeTree").__module__.rsplit(".", 1)[0]
    return importlib.import_module(f"{package}.{name}")


def editor():
    """The window, its largest area and that area's WINDOW region."""
    window = bpy.context.window_manager.windows[0]
    area = max(window.screen.areas, key=lambda a: a.width * a.height)
    return window, area, next(r for r in area.regions if r.type == "WINDOW")


def override():
    window, area, region = editor()
    return bpy.context.temp_override(window=window, area=area, region=region, screen=window.screen)


def fresh_window():
    """Steps: the first start's splash closed (a file read closes it), the scene's images shown in their own colours."""
    bpy.context.preferences.view.show_splash = False
    bpy.context.preferences.view.smooth_view = 0
    bpy.ops.wm.read_homefile()
    yield 0.5
    bpy.context.scene.view_settings.view_transform = "Standard"
    yield 0.5


def show_image(name: str):
    """Steps: the largest area as an Image Editor showing image ``name`` whole."""
    _, area, _ = editor()
    area.ui_type = "IMAGE_EDITOR"
    area.spaces.active.image = bpy.data.images[name]
    yield 0.5
    with override():
        bpy.ops.image.view_all(fit_view=True)
    yield 0.5


def show_tree(tree, report: Report):
    """Steps: the largest area as the Mixed Media editor showing ``tree`` whole, with the sidebar's Mixed Media tab."""
    _, area, _ = editor()
    area.ui_type = "MixmediaNodeTree"
    area.spaces.active.node_tree = tree
    area.spaces.active.show_region_ui = True
    sidebar = next(r for r in area.regions if r.type == "UI")
    for _ in range(20):  # its tabs exist once it has drawn, and a tab is taken at a redraw
        yield 0.25
        if getattr(sidebar, "active_panel_category", "") == "Mixed Media":
            break
        try:
            sidebar.active_panel_category = "Mixed Media"
        except TypeError:
            pass
        sidebar.tag_redraw()
    else:
        report.problem("the sidebar's Mixed Media tab could not be opened")
    with override():
        bpy.ops.node.view_all()
    yield 0.5


def pixels(image) -> np.ndarray:
    """A Blender image's RGB, rows top-down."""
    flat = np.empty(len(image.pixels), np.float32)
    image.pixels.foreach_get(flat)
    return flat.reshape(image.size[1], image.size[0], image.channels)[::-1, :, :3]


def run(steps, report: Report) -> None:
    """Take ``steps`` on a timer once the extension is found registered; a failed step ends the session, reported."""
    report.artefacts.mkdir(parents=True, exist_ok=True)
    faulthandler.enable()
    if bpy.types.NodeTree.bl_rna_get_subclass_py("MixmediaNodeTree") is None:
        report.problem("the Mixed Media node tree is not registered: is the extension installed and enabled?")
        report.save()
        bpy.ops.wm.quit_blender()
        return

    def take():
        try:
            delay = next(steps)
        except StopIteration:
            return None
        except Exception:
            report.problem("session step failed:\n" + traceback.format_exc())
            report.save()
            bpy.ops.wm.quit_blender()
            return None
        report.save()
        return delay

    bpy.app.timers.register(take, first_interval=1.0, persistent=True)
