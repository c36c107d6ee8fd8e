"""Run inside a real Blender window (by tests/test_blender_window.py): paint over the levels as a user does.

    blender --python tests/painting_window_session.py -- ARTEFACTS_DIR PHOTO

Timers drive the steps (they fire in a window): build the paper's tree (watercolour, oil, pencil) on the photo in the
Mixed Media editor; change the middle level's medium in the sidebar's Levels and Filters; Evaluate; Bake Levels;
switch the editor to the Image Editor's paint mode on the baked map; pick the high level's colour from the baked
palette and paint strokes with Blender's paint operator (``paint.image_paint`` given a stroke) across low-detail rows;
show the result, Evaluate again, show the new result. A screenshot of the window after each step (ImageMagick's
``import``), with where the image lies in it; ``painting.json`` in ARTEFACTS_DIR records what was measured.
"""

from __future__ import annotations

import faulthandler
import importlib
import json
import subprocess
import sys
import traceback
from pathlib import Path

import bpy
import numpy as np

ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ARTEFACTS, PHOTO = Path(ARGS[0]), ARGS[1]
REPORT = {"steps": [], "problems": [], "screenshots": {}}
#: The stroke's rows (fractions of the image's height from its bottom) and its ends (fractions of its width).
STROKE_ROWS, STROKE_SPAN = (0.45, 0.5, 0.55), (0.15, 0.85)
BRUSH_RADIUS = 30  # pixels of the window


def problem(text: str) -> None:
    REPORT["problems"].append(text)
    print("MIXMEDIA-WINDOW PROBLEM:", text, flush=True)


def save_report() -> None:
    (ARTEFACTS / "painting.json").write_text(json.dumps(REPORT, indent=1))


def addon_module(name: str):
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


def screenshot(name: str) -> None:
    """The window as a person sees it, and where the Image Editor shows its image (screen pixels, from the top left)."""
    path = ARTEFACTS / f"painting_{len(REPORT['screenshots']):02d}_{name}.png"
    subprocess.run(["import", "-window", "root", str(path)], check=True, timeout=60)
    window, area, region = editor()
    shot = {"file": path.name, "editor": area.ui_type}
    if area.type == "IMAGE_EDITOR":
        shot["image_size"] = list(area.spaces.active.image.size)
        (left, bottom), (right, top) = (region.view2d.view_to_region(u, v, clip=False) for u, v in ((0, 0), (1, 1)))
        shot["image"] = area.spaces.active.image.name
        shot["image_box"] = [region.x + left, window.height - region.y - top, region.x + right, window.height - region.y - bottom]
        shot["region_box"] = screen_box(window, region)
        shot["covered_boxes"] = [screen_box(window, r) for r in area.regions  # drawn over the image (the asset shelf, say)
                                 if r.type != "WINDOW" and r.width > 1 and r.height > 1]
    else:
        shot["sidebar_box"] = screen_box(window, next(r for r in area.regions if r.type == "UI"))
    REPORT["screenshots"][name] = shot


def screen_box(window, region) -> list[int]:
    """(left, top, right, bottom) of a region in screen pixels from the window's top left."""
    return [region.x, window.height - region.y - region.height, region.x + region.width, window.height - region.y]


def show_image(name: str):
    """The largest area as an Image Editor showing image ``name`` whole (``mode``: VIEW or PAINT)."""
    _, area, _ = editor()
    area.ui_type = "IMAGE_EDITOR"
    area.spaces.active.image = bpy.data.images[name]
    yield 0.5
    with override():
        bpy.ops.image.view_all(fit_view=True)
    yield 0.5


def show_tree(tree):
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
        problem("the sidebar's Mixed Media tab could not be opened")
    with override():
        bpy.ops.node.view_all()
    yield 0.5


def pixels(image) -> np.ndarray:
    flat = np.empty(len(image.pixels), np.float32)
    image.pixels.foreach_get(flat)
    return flat.reshape(image.size[1], image.size[0], image.channels)[::-1, :, :3]  # rows top-down


def steps():
    bpy.context.preferences.view.show_splash = False
    bpy.context.preferences.view.smooth_view = 0
    bpy.ops.wm.read_homefile()  # a file read closes the first start's splash, which covers the editors
    yield 0.5
    bpy.context.scene.view_settings.view_transform = "Standard"  # the screenshots show the images' own colours
    yield 0.5
    from mixmedia import nodes

    tree = addon_module("convert").new_tree(nodes.standard_graph(["watercolor", "oil", "pencil"]), "painting")
    tree.nodes["photo"].blender_image = bpy.data.images.load(PHOTO)
    yield from show_tree(tree)
    REPORT["menus_before"] = [getattr(tree, f"filter_{k}") for k in range(tree.levels)]
    screenshot("levels_shown")

    REPORT["steps"].append("change the middle level's medium")
    links = sorted((link.from_node.name, link.to_node.name) for link in tree.links if "paint1" in (link.from_node.name, link.to_node.name))
    tree.filter_1 = "cartoon"  # what choosing Cartoon in the Level 2 menu sets
    REPORT["menus_after"] = [getattr(tree, f"filter_{k}") for k in range(tree.levels)]
    REPORT["paint1_after"] = tree.nodes["paint1"].mm_type
    REPORT["paint1_links_kept"] = links == sorted((link.from_node.name, link.to_node.name) for link in tree.links
                                                  if "paint1" in (link.from_node.name, link.to_node.name))
    yield 0.8
    screenshot("level_changed")

    REPORT["steps"].append("evaluate and bake the levels")
    with override():
        REPORT["evaluate"] = sorted(bpy.ops.mixmedia.evaluate_tree())
        REPORT["bake"] = sorted(bpy.ops.mixmedia.bake_levels(node="close"))
    baked = bpy.data.images["close Levels"]
    painted_node = next(n for n in tree.nodes if getattr(n, "mm_type", "") == "painted_levels")
    for k in (1, 2):  # the user links the Painted Levels node in place of the computed levels
        tree.links.new(painted_node.outputs["Levels"], tree.nodes[f"mask{k}"].inputs["Levels"])
    before = {"baked": pixels(baked), "result": pixels(bpy.data.images["Mixed Media"]), "values": run_values(tree)}
    yield 0.5
    yield from show_image("Mixed Media")
    screenshot("result_before")
    yield from show_image(baked.name)
    _, area, _ = editor()
    area.spaces.active.mode = "PAINT"
    yield 0.5

    REPORT["steps"].append("choose the brush and the high level's colour, paint strokes")
    painting = addon_module("painting")
    with override():
        REPORT["brush"] = sorted(bpy.ops.brush.asset_activate(asset_library_type="LOCAL", relative_asset_identifier=f"Brush/{painting.BRUSH}")
                                 if hasattr(bpy.ops.brush, "asset_activate") else ["FINISHED"])
    settings = bpy.context.scene.tool_settings
    if not hasattr(bpy.ops.brush, "asset_activate"):  # Blender 4.2: brushes are chosen directly
        settings.image_paint.brush = bpy.data.brushes[painting.BRUSH]
    high = settings.image_paint.palette.colors[2].color  # a click on the high level's swatch
    settings.unified_paint_settings.color = high
    settings.image_paint.brush.color = high
    settings.unified_paint_settings.size = settings.image_paint.brush.size = BRUSH_RADIUS
    REPORT["high_color"] = list(high)
    yield 0.5
    with override():
        bpy.ops.image.view_all(fit_view=True)  # the brushes' asset shelf took room from the image
    yield 0.5
    screenshot("baked")
    stroke_all()
    after = pixels(baked)
    REPORT["painted_pixels"] = int((np.abs(after - before["baked"]).max(axis=2) > 0.02).sum())
    yield 0.5
    screenshot("painted")

    REPORT["steps"].append("evaluate the painted levels")
    yield from show_tree(tree)
    with override():
        REPORT["evaluate_painted"] = sorted(bpy.ops.mixmedia.evaluate_tree())
    measure(before, after, pixels(bpy.data.images["Mixed Media"]), run_values(tree))
    yield 0.5
    screenshot("evaluated")
    yield from show_image("Mixed Media")
    screenshot("result_after")
    REPORT["steps"].append("done")
    save_report()
    bpy.ops.wm.quit_blender()
    yield None


def stroke_all() -> None:
    """One stroke of Blender's paint operator along each of STROKE_ROWS, from one end of STROKE_SPAN to the other."""
    _, _, region = editor()
    for row in STROKE_ROWS:
        (x0, y), (x1, _) = (region.view2d.view_to_region(u, row, clip=False) for u in STROKE_SPAN)
        points = [{"name": "", "location": (0.0, 0.0, 0.0), "mouse": (x0 + t * (x1 - x0), y), "mouse_event": (x0 + t * (x1 - x0), y),
                   "pen_flip": False, "is_start": t == 0, "pressure": 1.0, "size": float(BRUSH_RADIUS), "time": float(k),
                   "x_tilt": 0.0, "y_tilt": 0.0} for k, t in enumerate(np.linspace(0.0, 1.0, 40))]
        with override():
            REPORT.setdefault("strokes", []).append(sorted(bpy.ops.paint.image_paint(stroke=points, mode="NORMAL")))


def run_values(tree) -> dict:
    """The last Evaluate's values (the tree's executor gives them again from its cache: nothing runs)."""
    result = addon_module("evaluate").evaluate(tree)
    return {"fused": result.value("fuse2", "image"), "pencil": result.value("paint2", "image"),
            "mask": result.value("mask2", "mask"), "ran": len(result.ran)}


def gradient_gap(a: np.ndarray, b: np.ndarray, where: np.ndarray) -> float:
    """Mean difference of two images' horizontal gradients over ``where``: small where ``a`` carries ``b``'s strokes."""
    gap = np.abs(np.diff(a, axis=1) - np.diff(b, axis=1)).mean(axis=2)
    return float(gap[where[:, 1:]].mean())


def measure(before: dict, painted: np.ndarray, result: np.ndarray, values: dict) -> None:
    """What the painting changed: the pixels now of the high level, its mask, the fused painting and the result there."""
    from mixmedia.nodes.pictures import level_palette

    palette = level_palette(3)
    was = ((before["baked"][:, :, None, :] - palette) ** 2).sum(axis=3).argmin(axis=2)
    now = ((painted[:, :, None, :] - palette) ** 2).sum(axis=3).argmin(axis=2)
    became_high = (now == 2) & (was < 2)
    REPORT["became_high"] = int(became_high.sum())
    rows = np.flatnonzero(became_high.any(axis=1)) / became_high.shape[0]
    REPORT["became_high_rows"] = [float(rows.min()), float(rows.max())] if rows.size else []
    REPORT["mask_covers_painted"] = float(values["mask"][became_high].mean()) if became_high.any() else 0.0
    REPORT["mask_before_covered_painted"] = float(before["values"]["mask"][became_high].mean()) if became_high.any() else 0.0
    REPORT["pencil_gap_before"] = gradient_gap(before["values"]["fused"], before["values"]["pencil"], became_high)
    REPORT["pencil_gap_after"] = gradient_gap(values["fused"], values["pencil"], became_high)
    difference = np.abs(result - before["result"]).mean(axis=2)
    REPORT["result_change_inside"] = float(difference[became_high].mean()) if became_high.any() else 0.0
    REPORT["result_change_outside"] = float(difference[now == was].mean())
    REPORT["ran_when_asked_again"] = values["ran"]


class Driver:
    def __init__(self):
        self.steps = steps()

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


def main() -> None:
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    faulthandler.enable()
    if bpy.types.NodeTree.bl_rna_get_subclass_py("MixmediaNodeTree") is None:
        problem("the Mixed Media node tree is not registered: is the extension installed and enabled?")
        save_report()
        bpy.ops.wm.quit_blender()
        return
    bpy.app.timers.register(Driver(), first_interval=1.0, persistent=True)


main()
