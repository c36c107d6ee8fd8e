"""Run inside a real Blender window (by tests/test_blender_window.py): the node editor's habits on a Mixed Media tree.

    blender --python tests/habits_window_session.py -- ARTEFACTS_DIR PHOTO

Each habit through Blender's own operators in the Mixed Media editor, with the undo steps the interface pushes after
an edit: undo and redo of a parameter edit, of a level's medium and of a node deleted; copy and paste of nodes within
the file and into another file's tree; mute (M); a reroute and a frame (Ctrl J), the result unchanged; Ctrl G (make
group), refused with a message; a preset imported, its nodes drawn without overlaps; the Mixed Media menu; the add-on's
preferences. A screenshot after
each (ImageMagick's ``import``); ``habits.json`` in ARTEFACTS_DIR records what was measured.
"""

from __future__ import annotations

import sys
from pathlib import Path

import bpy
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from window_steps import Report, addon_module, editor, fresh_window, override, pixels, run, show_tree  # noqa: E402

ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ARTEFACTS, PHOTO = Path(ARGS[0]), ARGS[1]
REPORT = Report(ARTEFACTS, "habits")
TREE = "habits"


def tree():
    """The tree, looked up again: an undo reads the file's state back, and every ID is new."""
    return bpy.data.node_groups[TREE]


def evaluate() -> list[str]:
    with override():
        return sorted(bpy.ops.mixmedia.evaluate_tree())


def edited(message: str) -> None:
    """The undo step Blender's interface pushes after an edit."""
    with override():
        bpy.ops.ed.undo_push(message=message)


def undo(redo: bool = False):
    with override():
        (bpy.ops.ed.redo if redo else bpy.ops.ed.undo)()
    yield 0.5


def select(names) -> None:
    for node in tree().nodes:
        node.select = node.name in names
    tree().nodes.active = tree().nodes[names[0]] if names else None


def steps():
    yield from fresh_window()
    from mixmedia import nodes

    built = addon_module("convert").new_tree(nodes.standard_graph(["watercolor", "oil", "pencil"]), TREE)
    built.nodes["photo"].blender_image = bpy.data.images.load(PHOTO)
    yield from show_tree(built, REPORT)
    REPORT["evaluate"] = evaluate()
    first = pixels(bpy.data.images["Mixed Media"])
    edited("evaluated")
    yield 0.5
    REPORT.screenshot("start")
    yield from undo_and_redo()
    yield from copy_and_paste()
    yield from mute_reroute_and_frame(first)
    yield from make_group()
    yield from import_preset()
    yield from preferences_and_menu()
    REPORT.step("done")
    REPORT.save()
    bpy.ops.wm.quit_blender()
    yield None


def undo_and_redo():
    REPORT.step("undo and redo")
    tree().nodes["paint1"].mm_stroke_length = 9
    edited("Stroke Length")
    tree().filter_1 = "cartoon"
    edited("Level 2")
    yield 0.5
    REPORT.screenshot("medium_changed")
    yield from undo()
    REPORT["undo_medium"] = [tree().nodes["paint1"].mm_type, tree().nodes["paint1"].mm_stroke_length, tree().filter_1]
    REPORT.screenshot("medium_undone")
    yield from undo()
    REPORT["undo_param"] = [tree().nodes["paint1"].mm_type, tree().nodes["paint1"].is_property_set("mm_stroke_length")]
    yield from undo(redo=True)
    yield from undo(redo=True)
    REPORT["redo"] = [tree().nodes["paint1"].mm_type, tree().filter_1]
    REPORT.screenshot("medium_redone")
    tree().nodes.remove(tree().nodes["color"])
    edited("Delete")
    yield from undo()
    REPORT["undo_delete"] = "color" in tree().nodes and tree().nodes["output"].inputs[0].links[0].from_node.name == "color"
    REPORT["evaluate_after_undo"] = evaluate()


def copy_and_paste():
    REPORT.step("copy and paste")
    select(["paint0", "paint2"])
    tree().nodes["paint0"].mm_wash = 12.5
    with override():
        REPORT["copy"] = sorted(bpy.ops.node.clipboard_copy())
        REPORT["paste"] = sorted(bpy.ops.node.clipboard_paste())
    pasted = [n for n in tree().nodes if n.select]
    REPORT["pasted"] = sorted((n.name, n.mm_type) for n in pasted)
    REPORT["pasted_settings"] = [n.mm_wash for n in pasted if n.mm_type == "filter.watercolor"]
    REPORT["evaluate_with_pasted"] = evaluate()
    keys = addon_module("state").node_keys(tree())
    REPORT["keys_distinct"] = len(set(keys.values())) == len(keys)
    yield 0.5
    REPORT.screenshot("pasted")
    for node in pasted:
        tree().nodes.remove(node)
    bpy.ops.wm.save_as_mainfile(filepath=str(ARTEFACTS / "habits.blend"))  # then another file: the clipboard outlives a file read
    bpy.ops.wm.read_homefile()
    yield 0.5
    other = bpy.data.node_groups.new("other file", "MixmediaNodeTree")
    yield from show_tree(other, REPORT)
    with override():
        REPORT["paste_other_file"] = sorted(bpy.ops.node.clipboard_paste())
    REPORT["pasted_other_file"] = sorted(n.mm_type for n in other.nodes)
    yield 0.5
    REPORT.screenshot("pasted_other_file")
    bpy.ops.wm.open_mainfile(filepath=str(ARTEFACTS / "habits.blend"))
    yield 0.5
    bpy.context.scene.view_settings.view_transform = "Standard"
    yield from show_tree(tree(), REPORT)


def mute_reroute_and_frame(first: np.ndarray):
    REPORT.step("mute, reroute, frame")
    select(["paint2"])
    with override():
        REPORT["mute"] = sorted(bpy.ops.node.mute_toggle())
    REPORT["muted"] = tree().nodes["paint2"].mute
    evaluate()
    REPORT["muted_changes_result"] = float(np.abs(pixels(bpy.data.images["Mixed Media"]) - first).mean())
    yield 0.5
    REPORT.screenshot("muted")
    with override():
        bpy.ops.node.mute_toggle()
    evaluate()
    unmuted = pixels(bpy.data.images["Mixed Media"])
    reroute = tree().nodes.new("NodeReroute")
    reroute.location = tree().nodes["paint0"].location.x + 220, tree().nodes["paint0"].location.y + 40
    tree().links.new(tree().nodes["paint0"].outputs["image"], reroute.inputs[0])
    tree().links.new(reroute.outputs[0], tree().nodes["fuse1"].inputs["base"])
    select(["paint0", "paint1", "paint2"])
    with override():
        REPORT["join"] = sorted(bpy.ops.node.join())
    REPORT["framed"] = sorted(n.name for n in tree().nodes if n.parent is not None and n.parent.bl_idname == "NodeFrame")
    REPORT["evaluate_framed"] = evaluate()
    REPORT["framed_result_difference"] = float(np.abs(pixels(bpy.data.images["Mixed Media"]) - unmuted).max())
    select([])
    yield 0.5
    REPORT.screenshot("reroute_and_frame")


def make_group():
    REPORT.step("Ctrl G")
    select(["paint0", "paint1"])
    with override():
        REPORT["blender_group_make_poll"] = bpy.ops.node.group_make.poll()
        try:  # what Ctrl G calls here; called from Python, its error report is raised
            REPORT["make_group"] = sorted(bpy.ops.mixmedia.make_group())
        except RuntimeError as error:
            REPORT["make_group"] = str(error)
    addon_keymap = bpy.context.window_manager.keyconfigs.addon.keymaps["Node Editor"]
    REPORT["ctrl_g"] = [item.idname for item in addon_keymap.keymap_items if item.type == "G" and item.ctrl]
    REPORT["nodes_after_ctrl_g"] = len(tree().nodes)
    yield 0.3
    REPORT.screenshot("group_refused")


def import_preset():
    """Import Preset (the bundled portrait preset) in the editor: where Blender draws its nodes, none overlaps another."""
    REPORT.step("import a preset")
    from mixmedia.nodes.presets import PRESET_DIR

    with override():
        REPORT["import"] = sorted(bpy.ops.mixmedia.import_preset(filepath=str(PRESET_DIR / "portrait.json")))
    _, area, _ = editor()
    imported = area.spaces.active.node_tree
    yield 0.5
    with override():
        bpy.ops.node.view_all()
    yield 0.5
    boxes = [(n.name, n.location.x, n.location.y, n.dimensions.x, n.dimensions.y) for n in imported.nodes]
    REPORT["imported"] = {"tree": imported.name, "nodes": len(boxes), "drawn": sum(1 for box in boxes if box[4] > 0),
                          "overlaps": addon_module("layout").overlapping(boxes), "selected": sum(n.select for n in imported.nodes)}
    REPORT.screenshot("preset_imported")


def preferences_and_menu():
    REPORT.step("preferences and menu")
    preferences = addon_module("preferences")
    settings = bpy.context.preferences.addons[preferences.PACKAGE].preferences
    settings.threads = 1
    from mixmedia.nodes.host_api import two_threads

    REPORT["one_thread"] = not two_threads()
    settings.threads = 0
    REPORT["preferences"] = {"threads": settings.threads, "cache_folder": settings.cache_folder}
    _, area, _ = editor()
    area.ui_type = "PREFERENCES"
    bpy.context.preferences.active_section = "ADDONS"
    bpy.context.window_manager.addon_search = "Mixed Media"
    yield 0.5
    REPORT.screenshot("preferences_closed")
    with override():
        REPORT["expand"] = sorted(bpy.ops.preferences.addon_expand(module=preferences.PACKAGE))
    import addon_utils

    fake = addon_utils.addons_fake_modules.get(preferences.PACKAGE)
    REPORT["expanded"] = fake is not None and bool(addon_utils.module_bl_info(fake).get("show_expanded"))
    area.tag_redraw()  # the operator changes no data: nothing else redraws the list
    yield 0.8
    REPORT.screenshot("preferences")
    yield from show_tree(tree(), REPORT)
    select([])
    yield 0.5
    REPORT.screenshot("before_menu")
    with override():
        bpy.ops.wm.call_menu(name="MIXMEDIA_MT_editor")  # open until Blender quits
    yield 0.8
    REPORT.screenshot("menu")


run(steps(), REPORT)
