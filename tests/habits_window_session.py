"""Run inside a real Blender window (by tests/test_blender_window.py): the node editor's habits on a Mixed Media tree.

    blender --python tests/habits_window_session.py -- ARTEFACTS_DIR PHOTO

Each habit through Blender's own operators in the Mixed Media editor, with the undo steps the interface pushes after
an edit: undo and redo of a parameter edit, of a level's medium and of a node deleted; copy and paste of nodes within
the file and into another file's tree; mute (M); a reroute and a frame (Ctrl J), the result unchanged; node groups
(Ctrl G, Tab in and out, the Add menu, Ctrl Alt G), the result unchanged; a preset imported, its nodes drawn without
overlaps; the Mixed Media menu; the add-on's preferences. A screenshot after each (ImageMagick's ``import``);
``habits.json`` in ARTEFACTS_DIR records what was measured.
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
    """Ctrl G (Make Group) on two framed filters, one of them feeding a reroute; the group node drawn with its sockets; Tab in
    and out; the group added again from the Add menu; Evaluate, the same result; Ctrl Alt G (Ungroup), linked as before."""
    REPORT.step("node groups")
    before = pixels(bpy.data.images["Mixed Media"])
    select(["paint0", "paint1"])
    with override():
        REPORT["blender_group_make_poll"] = bpy.ops.node.group_make.poll()
        REPORT["make_group"] = sorted(bpy.ops.mixmedia.make_group())  # what Ctrl G calls in a Mixed Media editor
    group = tree().nodes.active
    REPORT["group"] = {"node": group.name, "tree": group.node_tree.name, "inputs": [s.name for s in group.inputs],
                       "outputs": [s.name for s in group.outputs], "inner": sorted(n.name for n in group.node_tree.nodes),
                       "nodes": len(tree().nodes)}
    keymap = bpy.context.window_manager.keyconfigs.addon.keymaps["Node Editor"]
    REPORT["group_keys"] = sorted(f"{'ctrl+' * item.ctrl}{'alt+' * item.alt}{item.type}:{item.idname}" for item in keymap.keymap_items
                                  if item.idname.startswith("mixmedia.") and "group" in item.idname)
    REPORT["evaluate_grouped"] = evaluate()
    REPORT["grouped_result_difference"] = float(np.abs(pixels(bpy.data.images["Mixed Media"]) - before).max())
    yield 0.5
    select([group.name, "Reroute"])  # Frame Selected pans to a single node without zooming: the reroute beside it too
    with override():
        REPORT["view_selected"] = sorted(bpy.ops.node.view_selected())
    yield 0.8
    REPORT.screenshot("grouped")["group_box"] = node_box(group)
    window, area, _ = editor()
    with override():
        REPORT["tab_in"] = sorted(bpy.ops.mixmedia.edit_group())  # Tab
    REPORT["path_in"] = [step.node_tree.name for step in area.spaces.active.path]
    yield 0.5
    with override():
        bpy.ops.node.view_all()
    yield 0.5
    REPORT.screenshot("inside_group")
    with override():
        REPORT["tab_out"] = sorted(bpy.ops.mixmedia.edit_group())  # Tab again
    REPORT["path_out"] = [step.node_tree.name for step in area.spaces.active.path]
    yield from add_group_again(group.node_tree.name)
    select([group.name])
    with override():
        REPORT["ungroup"] = sorted(bpy.ops.mixmedia.ungroup())  # Ctrl Alt G
    REPORT["ungrouped"] = sorted(n.name for n in tree().nodes if n.name.startswith("paint"))
    evaluate()
    REPORT["ungrouped_result_difference"] = float(np.abs(pixels(bpy.data.images["Mixed Media"]) - before).max())
    select([])
    yield 0.5
    REPORT.screenshot("ungrouped")


def add_group_again(name: str):
    """The group from the Add menu's Group items, as a click on its item adds it; then deleted."""
    with override():
        REPORT["add_menu_groups"] = [item.label for item in addon_module("groups_operators").group_items(bpy.context)]
        REPORT["add_group"] = sorted(bpy.ops.node.add_node(type="MixmediaNodeGroup", use_transform=False, settings=[
            {"name": "node_tree", "value": f"bpy.data.node_groups[{name!r}]"}]))
    added = tree().nodes.active
    yield 0.3
    REPORT["added_group"] = {"tree": added.node_tree.name, "inputs": len(added.inputs), "outputs": len(added.outputs)}
    tree().nodes.remove(added)


def node_box(node) -> list[int]:
    """(left, top, right, bottom) of a node as drawn, in screen pixels from the window's top left."""
    window, _, region = editor()
    (left, top), (right, bottom) = (region.view2d.view_to_region(x, y, clip=False) for x, y in (
        (node.location.x, node.location.y), (node.location.x + node.dimensions.x, node.location.y - node.dimensions.y)))
    return [region.x + left, window.height - region.y - top, region.x + right, window.height - region.y - bottom]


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
