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

import sys
from pathlib import Path

import bpy
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from window_steps import Report, addon_module, editor, fresh_window, override, pixels, run, show_image, show_tree  # noqa: E402

ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ARTEFACTS, PHOTO = Path(ARGS[0]), ARGS[1]
REPORT = Report(ARTEFACTS, "painting")
#: The stroke's rows (fractions of the image's height from its bottom) and its ends (fractions of its width).
STROKE_ROWS, STROKE_SPAN = (0.45, 0.5, 0.55), (0.15, 0.85)
BRUSH_RADIUS = 30  # Blender's brush size


def steps():
    yield from fresh_window()
    from mixmedia import nodes

    tree = addon_module("convert").new_tree(nodes.standard_graph(["watercolor", "oil", "pencil"]), "painting")
    tree.nodes["photo"].blender_image = bpy.data.images.load(PHOTO)
    yield from show_tree(tree, REPORT)
    REPORT["menus_before"] = [getattr(tree, f"filter_{k}") for k in range(tree.levels)]
    REPORT.screenshot("levels_shown")

    REPORT.step("change the middle level's medium")
    links = sorted((link.from_node.name, link.to_node.name) for link in tree.links if "paint1" in (link.from_node.name, link.to_node.name))
    tree.filter_1 = "cartoon"  # what choosing Cartoon in the Level 2 menu sets
    REPORT["menus_after"] = [getattr(tree, f"filter_{k}") for k in range(tree.levels)]
    REPORT["paint1_after"] = tree.nodes["paint1"].mm_type
    REPORT["paint1_links_kept"] = links == sorted((link.from_node.name, link.to_node.name) for link in tree.links
                                                  if "paint1" in (link.from_node.name, link.to_node.name))
    yield 0.8
    REPORT.screenshot("level_changed")

    REPORT.step("evaluate and bake the levels")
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
    REPORT.screenshot("result_before")
    yield from show_image(baked.name)
    _, area, _ = editor()
    area.spaces.active.mode = "PAINT"
    yield 0.5

    REPORT.step("choose the brush and the high level's colour, paint strokes")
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
    REPORT.screenshot("baked")
    stroke_all()
    after = pixels(baked)
    REPORT["painted_pixels"] = int((np.abs(after - before["baked"]).max(axis=2) > 0.02).sum())
    yield 0.5
    REPORT.screenshot("painted")

    REPORT.step("evaluate the painted levels")
    yield from show_tree(tree, REPORT)
    with override():
        REPORT["evaluate_painted"] = sorted(bpy.ops.mixmedia.evaluate_tree())
    measure(before, after, pixels(bpy.data.images["Mixed Media"]), run_values(tree))
    yield 0.5
    REPORT.screenshot("evaluated")
    yield from show_image("Mixed Media")
    REPORT.screenshot("result_after")
    REPORT.step("done")
    REPORT.save()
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
            REPORT.data.setdefault("strokes", []).append(sorted(bpy.ops.paint.image_paint(stroke=points, mode="NORMAL")))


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


run(steps(), REPORT)
