"""The Blender add-on in real Blender (the bpy module): node classes, evaluation, presets, errors, files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from mixmedia import engine, nodes
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.params import Param
from mixmedia.nodes.pictures import to_picture
from mixmedia.nodes.sockets import IMAGE, LEVELS

FILTERS = ["oil", "watercolor", "pencil"]


def photo_tree(bpy, photo_path, filters=FILTERS, name="painting"):
    """The standard tree with its Image node showing ``photo_path`` as a Blender image."""
    from mixmedia.addon.convert import new_tree

    tree = new_tree(nodes.standard_graph(filters), name)
    tree.nodes["photo"].blender_image = bpy.data.images.load(str(photo_path))
    return tree


def output_pixels(bpy, name="Mixed Media"):
    from mixmedia.addon.bridge import read_image

    return read_image(bpy.data.images[name], "test")


def headless(tree, photo_path):
    """What the engine gives without Blender for the exported graph."""
    from mixmedia.addon.convert import tree_to_graph

    graph = nodes.loads(tree_to_graph(tree)[0].to_json())
    return nodes.Executor().run(graph, engine.read(photo_path).rgb).output


def test_register_and_unregister_twice(bpy):
    from mixmedia import addon
    from mixmedia.addon.tree import node_class

    for _ in range(2):
        addon.unregister()
        assert bpy.types.NodeTree.bl_rna_get_subclass_py("MixmediaNodeTree") is None
        addon.register()
    assert bpy.types.NodeTree.bl_rna_get_subclass_py("MixmediaNodeTree").bl_icon
    assert all(node_class(t) is not None for t in nodes.NODE_TYPES)
    assert hasattr(bpy.ops.mixmedia, "evaluate_tree") and hasattr(bpy.ops.mixmedia, "render")


def test_node_classes_follow_the_declarations(blank):
    from mixmedia.addon.tree import PARAM_PREFIX, node_class, socket_idname

    tree = blank.data.node_groups.new("t", "MixmediaNodeTree")
    for node_type in nodes.NODE_TYPES.values():
        properties = node_class(node_type.id).bl_rna.properties
        for param in node_type.params:
            prop = properties[PARAM_PREFIX + param.name]
            assert prop.description == param.help
            if param.kind in ("float", "int") and param.min is not None:
                assert prop.hard_min == pytest.approx(param.min)
            if param.kind == "choice":
                assert [item.identifier for item in prop.enum_items] == list(param.choices)
        node = tree.nodes.new(node_class(node_type.id).bl_idname)
        assert [(s.identifier, s.bl_idname) for s in node.inputs] == [(s.name, socket_idname(s.type)) for s in node_type.inputs]
        assert [s.identifier for s in node.outputs] == [s.name for s in node_type.outputs]
        for socket, declared in zip(node.outputs, node_type.outputs):
            assert tuple(socket.draw_color(blank.context, node)) == pytest.approx(declared.type.color)
    assert {n.bl_idname for n in tree.nodes} == {node_class(t).bl_idname for t in nodes.NODE_TYPES}


def test_a_node_type_registered_in_the_node_layer_appears_in_blender(blank, photo_path):
    import nodeitems_utils

    from mixmedia import addon
    from mixmedia.addon import evaluate
    from mixmedia.addon.tree import PARAM_PREFIX, node_class, node_idname

    invert = nodes.NodeType(id="test_invert", label="Invert", category="Color", help="1 − image, blended by amount",
                            run=lambda i, c, amount: {"image": (1 - amount) * i["image"] + amount * (1 - i["image"])},
                            inputs=(nodes.Socket("image", IMAGE),), outputs=(nodes.Socket("image", IMAGE),),
                            params=(Param("amount", "float", 1.0, "how much to invert", min=0.0, max=1.0),))
    nodes.register(invert)
    addon.unregister()
    addon.register()
    try:
        cls = node_class("test_invert")
        assert cls.bl_label == "Invert" and cls.bl_rna.properties[PARAM_PREFIX + "amount"].description == "how much to invert"
        menu = [item.nodetype for cat in nodeitems_utils.node_categories_iter(None) if cat.name == "Color" for item in cat.items(None)]
        assert node_idname("test_invert") in menu
        tree = photo_tree(blank, photo_path, ["none", "none"])
        node = tree.nodes.new(cls.bl_idname)
        node.mm_amount = 0.75
        tree.links.new(tree.nodes["color"].outputs["Image"], node.inputs["Image"])
        tree.links.new(node.outputs["Image"], tree.nodes["output"].inputs["Image"])
        result = evaluate.evaluate(tree)
        colour = result.results["color"]["image"]
        assert np.allclose(result.output, 0.25 * colour + 0.75 * (1 - colour), atol=1e-6)
    finally:
        nodes.unregister("test_invert")
        addon.unregister()
        addon.register()
    assert node_class("test_invert") is None


def test_a_link_between_wrong_socket_types_is_invalid(blank):
    tree = blank.data.node_groups.new("t", "MixmediaNodeTree")
    mask, fuse, photo = (tree.nodes.new(f"MixmediaNode_{n}") for n in ("level_mask", "poisson_fuse", "image_input"))
    wrong = tree.links.new(mask.outputs["Mask"], fuse.inputs["Base"])
    right = tree.links.new(photo.outputs["Image"], fuse.inputs["Source"])
    tree.update()
    assert not wrong.is_valid and right.is_valid
    assert tree.use_fake_user  # so that the file keeps it


def test_evaluate_matches_the_engine_and_survives_save_and_reopen(blank, photo_path, tmp_path):
    tree = photo_tree(blank, photo_path)
    assert blank.ops.mixmedia.evaluate_tree(tree="painting") == {"FINISHED"}
    image = blank.data.images["Mixed Media"]
    assert image.is_float and tuple(image.size) == (96, 64)
    first = output_pixels(blank)
    expected = headless(tree, photo_path)
    assert np.abs(first - expected).max() < 1e-4
    assert np.abs(first - engine.read(photo_path).rgb).mean() > 0.01  # the filters did something

    blend = tmp_path / "painting.blend"
    blank.ops.wm.save_as_mainfile(filepath=str(blend))
    blank.ops.wm.read_factory_settings(use_empty=True)
    blank.ops.wm.open_mainfile(filepath=str(blend))
    assert "Mixed Media" not in blank.data.images  # a result nobody shows is not saved: the file stays small
    assert blank.ops.mixmedia.evaluate_tree(tree="painting") == {"FINISHED"}
    assert np.array_equal(output_pixels(blank), first)


def test_muting_follows_blender_and_survives_save_and_reopen(blank, photo_path, tmp_path):
    from mixmedia.addon import evaluate
    from mixmedia.addon.tree import node_idname

    # Blender draws a muted node's pass-through links; the graph passes on exactly those, with
    # no input linked and with only the last input linked (a linked input goes first).
    tree = blank.data.node_groups.new("kinds", "MixmediaNodeTree")
    photo = tree.nodes.new(node_idname("image_input"))
    for node_type in nodes.NODE_TYPES.values():
        for linked in ((), tuple(s.name for s in node_type.inputs if s.type == IMAGE)[-1:]):
            node = tree.nodes.new(node_idname(node_type.id))
            for name in linked:
                tree.links.new(photo.outputs[0], next(s for s in node.inputs if s.identifier == name))
            node.mute = True
            drawn = {link.to_socket.identifier: link.from_socket.identifier for link in node.internal_links}
            ours = {s.name: node_type.pass_through(s.name, linked) for s in node_type.outputs if node_type.pass_through(s.name)}
            # Blender 4.2 and 4.3 give Python nodes no internal links (measured): a muted node draws no pass-through there.
            assert drawn == (ours if blank.app.version >= (4, 5) else {}), (node_type.id, linked)

    painting = photo_tree(blank, photo_path)
    unmuted = evaluate.evaluate(painting).output
    painting.nodes["paint1"].mute = True
    muted = evaluate.evaluate(painting)
    assert "paint1" not in muted.ran and muted.results["paint1"]["image"] is muted.results["photo"]["image"]
    assert np.abs(muted.output - unmuted).max() > 0.05
    assert np.abs(muted.output - headless(painting, photo_path)).max() < 1e-4  # Blender reads the photo, not cv2
    blend = tmp_path / "muted.blend"
    blank.ops.wm.save_as_mainfile(filepath=str(blend))
    blank.ops.wm.open_mainfile(filepath=str(blend))
    assert blank.data.node_groups["painting"].nodes["paint1"].mute
    assert np.abs(evaluate.evaluate(blank.data.node_groups["painting"]).output - muted.output).max() < 1e-6


def test_the_image_node_reads_a_file_path_as_well_as_a_blender_image(blank, photo_path):
    from mixmedia.addon import evaluate

    tree = photo_tree(blank, photo_path)
    from_image = evaluate.evaluate(tree).output
    tree.nodes["photo"].mm_path = "/nowhere/else.png"
    assert np.array_equal(evaluate.evaluate(tree).output, from_image)  # the Blender image comes first
    tree.nodes["photo"].blender_image = None
    tree.nodes["photo"].mm_path = str(photo_path)
    result = evaluate.evaluate(tree)
    assert "photo" in result.ran and np.abs(result.output - from_image).max() < 1e-4


def test_a_parameter_change_reruns_only_what_lies_downstream(blank, photo_path):
    from mixmedia.addon import evaluate, state

    tree = photo_tree(blank, photo_path)
    evaluate.evaluate(tree)
    before = output_pixels(blank)
    executor = state.state(tree).executor
    tree.nodes["color"].mm_alpha = 0.9
    result = evaluate.evaluate(tree)
    assert sorted(result.ran) == ["color", "output"]
    assert executor.evaluations["detail"] == 1 and executor.evaluations["color"] == 2
    assert np.abs(output_pixels(blank) - before).max() > 0.01


def test_auto_update_coalesces_changes_and_never_evaluates_inside_update(blank, photo_path):
    from mixmedia.addon import auto_update, evaluate, state

    tree = photo_tree(blank, photo_path, ["none", "oil"])
    tree.nodes["color"].mm_alpha = 0.2
    assert auto_update.pending() == frozenset()  # auto update is off
    tree.auto_update = True
    tree.nodes["color"].mm_alpha = 0.3
    tree.nodes["paint1"].location.x += 10
    tree.update()
    assert auto_update.pending() == {"painting"} and "Mixed Media" not in blank.data.images
    assert auto_update.flush_pending() == ["painting"]
    executor = state.state(tree).executor
    assert executor.evaluations["color"] == 1 and "Mixed Media" in blank.data.images
    evaluate.evaluate(tree)  # the final evaluation solves again, exactly: auto update fused in the fast preview mode
    assert executor.preparations["fuse1"] == 2 and executor.evaluations["detail"] == 1


def test_auto_update_runs_on_a_worker_thread_and_writes_on_blenders(blank, photo_path):
    from mixmedia.addon import auto_update, evaluate, state

    tree = photo_tree(blank, photo_path, ["none", "oil"])
    tree.auto_update = True
    tree.nodes["color"].mm_alpha = 0.3
    usual_interval = sys.getswitchinterval()
    assert auto_update.flush_pending(background=True) == ["painting"]
    running = state.state(tree).running
    assert running is not None and running.thread is not threading.main_thread()
    assert sys.getswitchinterval() == evaluate.SWITCH_INTERVAL < usual_interval  # Blender's thread gets Python sooner
    tree.nodes["color"].mm_alpha = 0.4  # edited meanwhile: marked again, not started twice
    assert auto_update.flush_pending(background=True) == [] and auto_update.pending() == {"painting"}
    assert evaluate.finish_background() == ["painting"] and state.state(tree).running is None
    assert sys.getswitchinterval() == usual_interval  # nothing runs: as it was
    assert "Mixed Media" in blank.data.images and state.state(tree).error == ""
    assert auto_update.flush_pending(background=True) == ["painting"]
    evaluate.finish_background()
    background = output_pixels(blank)
    np.testing.assert_allclose(background, evaluate.evaluate(tree, preview=True).output, atol=1e-6)
    # A failure on the worker (a flat photo has no detail to split) reaches the panel, naming the
    # node as Blender shows it, and writes nothing.
    flat = blank.data.images.new("flat", 96, 64)
    flat.pixels.foreach_set(np.full(96 * 64 * 4, 0.5, np.float32))
    tree.nodes["photo"].blender_image = flat
    tree.nodes["cluster"].name = "Level split"
    evaluate.start_background(tree)
    evaluate.finish_background()
    error = state.state(tree).error
    assert "'Level split'" in error and "uniform" in error
    assert np.array_equal(output_pixels(blank), background)
    # Renamed during a run, and a View switched on: the result goes to the tree it was run for, and
    # the preview shows what was viewed when the run began.
    tree.nodes["photo"].blender_image = blank.data.images.load(str(photo_path))
    evaluate.start_background(tree)
    tree.name = "renamed"
    tree.nodes["paint1"].mm_view = True
    assert evaluate.finish_background() == ["renamed"] and state.state(tree).error == ""
    assert "MM Preview" not in blank.data.images
    # Another file: the worker is waited for and every tree's state forgotten.
    tree.nodes["photo"].blender_image = blank.data.images.load(str(photo_path))
    evaluate.start_background(tree)
    blank.ops.wm.read_factory_settings(use_empty=True)
    assert state.STATES == {} and auto_update.pending() == frozenset()


@pytest.fixture(scope="module")
def larger_photo_path(tmp_path_factory):
    """scikit-image's coffee at 384×256: large enough for a quarter-size quick look to show its strokes."""
    from skimage import data

    from mixmedia.engine.io.images import Picture

    rgb = cv2.resize(data.coffee(), (384, 256), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    return engine.write(tmp_path_factory.mktemp("larger") / "coffee.png", Picture(rgb))


def test_auto_update_shows_a_quick_look_at_a_slow_edit_then_the_full_size(blank, larger_photo_path, monkeypatch):
    """A medium's edit is first run at a reduced size on the last run's segmentation and other media, grown to the
    photo's size; the full-size run of the same edit follows and gives what an evaluation gives."""
    from mixmedia.addon import auto_update, evaluate, state
    from mixmedia.nodes import proxy

    monkeypatch.setattr(proxy, "PROXY_PIXELS", 192 * 128)  # the photo's quick look: 192×128
    monkeypatch.setattr(proxy, "WORTH_A_PROXY", 0.0)  # a photo this small may paint faster than the floor
    tree = photo_tree(blank, larger_photo_path, ["watercolor", "oil", "pencil"])
    first = evaluate.evaluate(tree, preview=True).output
    tree.auto_update = True
    tree.nodes["paint1"].mm_brush = 40.0
    assert auto_update.flush_pending(background=True) == ["painting"] and state.state(tree).running.quick
    assert evaluate.finish_background() == ["painting"]
    quick = output_pixels(blank)
    assert quick.shape == first.shape and np.abs(quick - first).mean() > 1e-3
    tree_state = state.state(tree)
    assert set(tree_state.proxy.executor.evaluations) == {"paint1", "fuse1", "fuse2", "color", "output"}
    assert tree_state.owed is not None and tree_state.executor.evaluations["paint1"] == 1
    assert auto_update.flush_pending(background=True) == ["painting"] and not tree_state.running.quick
    assert evaluate.finish_background() == ["painting"] and tree_state.owed is None
    full = output_pixels(blank)
    np.testing.assert_allclose(full, evaluate.evaluate(tree, preview=True).output, atol=1e-6)
    # Where the edit changed the picture (seen in small), the quick look shows the new result, not the last.
    small = [proxy.grow(proxy.shrink(image, (128, 192)), full.shape) for image in (first, full)]
    changed = np.abs(small[1] - small[0]).sum(axis=2) > 0.1
    to_last, to_new = (np.abs(quick - picture)[changed].mean() for picture in small)
    assert changed.mean() > 0.05 and to_new < 0.85 * to_last  # 0.040 against 0.055 (its own strokes differ from those)
    # An edit the last run found cheap (the colour slider) runs at full size at once.
    monkeypatch.setattr(proxy, "WORTH_A_PROXY", 1.0)
    tree.nodes["color"].mm_alpha = 0.2
    assert auto_update.flush_pending(background=True) == ["painting"] and not tree_state.running.quick
    evaluate.finish_background()


def test_a_drag_runs_only_its_latest_edit_and_stops_a_full_size_run_for_it(blank, photo_path, monkeypatch):
    from mixmedia.addon import auto_update, evaluate, state
    from mixmedia.nodes import proxy

    monkeypatch.setattr(proxy, "PROXY_PIXELS", 48 * 32)
    monkeypatch.setattr(proxy, "WORTH_A_PROXY", 0.0)
    tree = photo_tree(blank, photo_path, ["watercolor", "oil", "pencil"])
    evaluate.evaluate(tree, preview=True)
    tree.auto_update = True
    tree.nodes["paint1"].mm_brush = 10.0
    auto_update.flush_pending(background=True)
    quick = state.state(tree).running
    for brush in (12.0, 16.0, 20.0):  # the slider moves on while the quick look runs: it is not stopped
        tree.nodes["paint1"].mm_brush = brush
    assert not quick.cancelled and auto_update.pending() == {"painting"}
    evaluate.finish_background()
    assert auto_update.flush_pending(background=True) == ["painting"]  # the latest edit, not the full size of the first
    latest = state.state(tree).running
    assert latest.quick and latest.binding.graph.nodes["paint1"].params["brush"] == 20.0
    evaluate.finish_background()
    assert auto_update.flush_pending(background=True) == ["painting"]
    full = state.state(tree).running
    assert not full.quick
    tree.nodes["paint1"].mm_brush = 22.0  # moved again during the full-size run: told to stop before its next node
    assert full.cancelled
    evaluate.finish_background()
    assert auto_update.flush_pending(background=True) == ["painting"] and state.state(tree).running.quick
    evaluate.finish_background()


def test_a_trees_state_is_keyed_by_its_identifier_through_renames_saves_and_copies(blank, photo_path, tmp_path):
    """One key per tree, the persistent ``mm_identifier``: a rename keeps the tree's executor, a saved and reopened
    file keeps the key, and a copy of the tree (which carries its original's identifier) gets a state of its own."""
    from mixmedia.addon import evaluate, state

    tree = photo_tree(blank, photo_path, ["none", "oil"])
    evaluate.evaluate(tree)
    executor, key = state.state(tree).executor, tree.mm_identifier
    assert key and state.lookup(tree).executor is executor
    tree.name = "renamed"
    assert state.state(tree).executor is executor and tree.mm_identifier == key
    copy = tree.copy()
    assert copy.mm_identifier == key  # Blender copies the property with the tree
    assert state.state(copy).executor is not executor and copy.mm_identifier != key
    assert state.state(tree).executor is executor and tree.mm_identifier == key
    path = tmp_path / "keyed.blend"
    blank.ops.wm.save_as_mainfile(filepath=str(path))
    blank.ops.wm.open_mainfile(filepath=str(path))
    assert state.STATES == {}  # volatile: nothing of it is in the file
    assert blank.data.node_groups["renamed"].mm_identifier == key


def test_the_view_toggle_shows_one_node_in_the_preview_image(blank, photo_path):
    from mixmedia.addon import evaluate, publish

    tree = photo_tree(blank, photo_path)
    tree.nodes["detail"].mm_view = True
    tree.nodes["close"].mm_view = True
    assert not tree.nodes["detail"].mm_view
    result = evaluate.evaluate(tree)
    shown = output_pixels(blank, publish.PREVIEW_IMAGE)
    assert np.abs(shown - to_picture(LEVELS, result.results["close"]["levels"])).max() < 1e-4


def test_the_simple_interface_builds_the_standard_tree(blank):
    from mixmedia.addon.convert import tree_to_graph

    tree = blank.data.node_groups.new("simple", "MixmediaNodeTree")
    tree.levels = 4
    for k, name in enumerate(["oil", "none", "watercolor", "pencil"]):
        setattr(tree, f"filter_{k}", name)
    assert blank.ops.mixmedia.build(tree="simple") == {"FINISHED"}
    built = tree_to_graph(tree)[0].to_dict()
    expected = nodes.standard_graph(["oil", "none", "watercolor", "pencil"]).to_dict()
    assert without_locations(built["nodes"]) == without_locations(expected["nodes"]) and built["description"] == expected["description"]


def without_locations(entries: list[dict]) -> list[dict]:
    return [{k: v for k, v in entry.items() if k != "location"} for entry in entries]


def test_the_design_gallery_renders_every_look_and_builds_the_chosen_one(blank, photo_path):
    from mixmedia.addon import evaluate
    from mixmedia.nodes.apps.gallery import COMBOS

    tree = photo_tree(blank, photo_path)
    photo_image = tree.nodes["photo"].blender_image
    assert blank.ops.mixmedia.design_gallery(tree="painting") == {"FINISHED"}
    sheet = output_pixels(blank, "MM Design Gallery")
    rows, columns = -(-len(COMBOS) // 4), 4
    cell_h, cell_w = (sheet.shape[0] - 6) // rows - 6, (sheet.shape[1] - 6) // columns - 6
    assert (cell_w, cell_h - 22) == (96, 64)  # the photo's size under a label strip
    cells = [sheet[6 + r * (cell_h + 6): 6 + r * (cell_h + 6) + cell_h - 22, 6 + c * (cell_w + 6): 6 + c * (cell_w + 6) + cell_w]
             for r in range(rows) for c in range(columns)][: len(COMBOS)]
    assert min(np.abs(a - b).mean() for i, a in enumerate(cells) for b in cells[i + 1:]) > 0.003  # every look differs
    tree.look = ",".join(COMBOS[3])
    users = photo_image.users
    assert blank.ops.mixmedia.use_look(tree="painting") == {"FINISHED"}
    assert photo_image.users == users  # rebuilt, not leaked
    assert tree.levels == 3 and [getattr(tree, f"filter_{k}") for k in range(3)] == list(COMBOS[3])
    assert tree.nodes["photo"].blender_image == photo_image  # the photo is kept
    assert [tree.nodes[f"paint{k}"].mm_type for k in range(3)] == [f"filter.{name}" for name in COMBOS[3]]
    assert evaluate.evaluate(tree).output.shape == (64, 96, 3)


def test_baked_levels_painted_over_are_read_back_as_levels(blank, photo_path):
    from mixmedia.addon import evaluate
    from mixmedia.addon.bridge import read_image, write_image
    from mixmedia.addon.convert import graph_ids

    tree = photo_tree(blank, photo_path)
    assert blank.ops.mixmedia.bake_levels(tree="painting", node="close") == {"FINISHED"}
    baked = blank.data.images["close Levels"]
    assert not baked.is_float
    levels = evaluate.evaluate(tree).results["close"]["levels"]
    (painted_node,) = [n for n in tree.nodes if n.mm_type == "painted_levels"]
    assert painted_node.mm_image == "close Levels" and painted_node.mm_count == 3
    from mixmedia.addon import layout

    assert layout.overlapping(drawn_boxes(tree)) == [] and painted_node.location.y < tree.nodes["close"].location.y
    painting = read_image(baked, "test")
    painting[10:30, 20:60] = nodes.pictures.level_palette(3)[2]  # the user paints a high-detail patch
    write_image(baked.name, painting)
    for k in (1, 2):
        tree.links.new(painted_node.outputs["Levels"], tree.nodes[f"mask{k}"].inputs["Levels"])
    result = evaluate.evaluate(tree)
    read_back = result.results[graph_ids(tree)[painted_node.name]]["levels"].labels
    expected = levels.labels.copy()
    expected[10:30, 20:60] = 2
    assert np.array_equal(read_back, expected)
    assert np.array_equal(result.results["mask2"]["mask"], expected >= 2)


def test_bad_input_cancels_with_an_error_naming_the_node_and_touches_no_other_image(blank, photo_path):
    from mixmedia.addon.operators import MIXMEDIA_OT_evaluate_tree

    tiny = blank.data.images.new("tiny", 1, 1)
    cases = {}
    tree = photo_tree(blank, photo_path, ["none", "none"], "unlinked")
    tree.links.remove(tree.nodes["detail"].inputs["Image"].links[0])
    cases["unlinked"] = "'detail'"
    tree = photo_tree(blank, photo_path, ["none", "none"], "no image")
    tree.nodes["photo"].blender_image = None
    cases["no image"] = "'photo'"
    tree = photo_tree(blank, photo_path, ["none", "none"], "tiny image")
    tree.nodes["photo"].blender_image = tiny
    cases["tiny image"] = "'photo'"
    tree = photo_tree(blank, photo_path, ["none", "none"], "cycle")
    tree.links.new(tree.nodes["color"].outputs["Image"], tree.nodes["fuse1"].inputs["Base"])
    cases["cycle"] = "fuse1 → color → fuse1"
    blank.data.images.new("Mixed Media", 96, 64, float_buffer=True)
    before = {image.name: bytes(np.array(image.pixels[:], np.float32)) for image in blank.data.images}
    for name, culprit in cases.items():
        fake = SimpleNamespace(tree=name, reports=[], run=lambda context: MIXMEDIA_OT_evaluate_tree.run(fake, context))
        fake.report = lambda kind, message: fake.reports.append((kind, message))
        assert MIXMEDIA_OT_evaluate_tree.execute(fake, blank.context) == {"CANCELLED"}
        ((kind, message),) = fake.reports
        assert kind == {"ERROR"} and culprit in message and "\n" not in message, (name, message)
        with pytest.raises(RuntimeError, match=culprit):  # through Blender's own operator call
            blank.ops.mixmedia.evaluate_tree(tree=name)
    after = {image.name: bytes(np.array(image.pixels[:], np.float32)) for image in blank.data.images}
    assert after == before


@pytest.mark.parametrize("name", nodes.preset_names())
def test_presets_round_trip_through_a_tree(blank, tmp_path, name):
    preset = nodes.presets.PRESET_DIR / f"{name}.json"
    assert blank.ops.mixmedia.import_preset(filepath=str(preset)) == {"FINISHED"}
    assert name in blank.data.node_groups
    exported = tmp_path / "again.json"
    assert blank.ops.mixmedia.export_preset(tree=name, filepath=str(exported)) == {"FINISHED"}
    original, again = json.loads(preset.read_text()), json.loads(exported.read_text())
    assert without_locations(again.pop("nodes")) == without_locations(original.pop("nodes")) and again == original
    # where the preset's nodes overlap at their drawn sizes the import moved them; from then on the round trip is exact
    assert blank.ops.mixmedia.import_preset(filepath=str(exported)) == {"FINISHED"}
    assert blank.ops.mixmedia.export_preset(tree=f"{name}.001", filepath=str(tmp_path / "third.json")) == {"FINISHED"}
    assert json.loads((tmp_path / "third.json").read_text())["nodes"] == json.loads(exported.read_text())["nodes"]


def test_a_float_parameter_keeps_its_decimal_value_through_a_tree(blank):
    from mixmedia.addon.convert import new_tree, tree_to_graph

    graph = nodes.standard_graph(["none", "none"], alpha=0.3)
    expected = graph.to_dict()
    again = tree_to_graph(new_tree(graph, graph.name))[0].to_dict()
    assert without_locations(again.pop("nodes")) == without_locations(expected.pop("nodes")) and again == expected


def test_a_file_opened_without_the_addon_loses_nothing(blank, photo_path, tmp_path):
    from mixmedia import addon
    from mixmedia.addon.convert import tree_to_graph

    tree = photo_tree(blank, photo_path)
    tree.nodes["close"].mm_radius = 7
    tree.nodes["mask2"].mm_mode = "equal"
    original = tree_to_graph(tree)[0].to_dict()
    first, second = tmp_path / "with.blend", tmp_path / "without.blend"
    blank.ops.wm.save_as_mainfile(filepath=str(first))
    addon.unregister()
    try:
        blank.ops.wm.open_mainfile(filepath=str(first))
        undefined = blank.data.node_groups["painting"]
        assert undefined.bl_rna.identifier != "MixmediaNodeTree" and len(undefined.nodes) == len(original["nodes"])
        blank.ops.wm.save_as_mainfile(filepath=str(second))  # saved while the add-on is off
    finally:
        addon.register()
    blank.ops.wm.open_mainfile(filepath=str(second))
    restored = blank.data.node_groups["painting"]
    assert restored.bl_idname == "MixmediaNodeTree"
    assert tree_to_graph(restored)[0].to_dict() == original
    assert restored.nodes["photo"].blender_image.filepath


def test_render_from_a_blend_file_gives_the_pixels_of_mixmedia_render(blank, photo_path, tmp_path):
    from mixmedia.addon.convert import tree_to_graph

    tree = photo_tree(blank, photo_path)
    tree.nodes["color"].mm_alpha = 0.7
    preset = tmp_path / "painting.json"
    preset.write_text(tree_to_graph(tree)[0].to_json())
    blend = tmp_path / "painting.blend"
    blank.ops.wm.save_as_mainfile(filepath=str(blend))
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(tmp_path / "user")}
    script = subprocess.run([sys.executable, "-m", "mixmedia.addon.render", str(blend), "-i", str(photo_path), "-o", str(tmp_path / "blend.png")],
                            env=env, capture_output=True, text=True, timeout=120)
    assert script.returncode == 0, script.stderr
    from mixmedia.nodes.apps import cli

    assert cli.main(["render", str(photo_path), "-o", str(tmp_path / "cli.png"), "--preset", str(preset)]) == 0
    assert blank.ops.mixmedia.render(input=str(photo_path), output=str(tmp_path / "operator.png")) == {"FINISHED"}
    reference = cv2.imread(str(tmp_path / "cli.png"))
    assert np.array_equal(cv2.imread(str(tmp_path / "blend.png")), reference)
    assert np.array_equal(cv2.imread(str(tmp_path / "operator.png")), reference)
    with pytest.raises(RuntimeError, match="overwrite the input"):
        blank.ops.mixmedia.render(input=str(photo_path), output=str(photo_path))
    assert engine.read(photo_path).rgb.shape == (64, 96, 3)


def test_a_painted_levels_node_without_an_image_names_itself(blank, photo_path):
    from mixmedia.addon import evaluate

    tree = photo_tree(blank, photo_path, ["none", "none"])
    node = tree.nodes.new("MixmediaNode_painted_levels")
    node.name = "my paint"
    node.mm_image = "nowhere"
    tree.links.new(node.outputs["Levels"], tree.nodes["mask1"].inputs["Levels"])
    with pytest.raises(MixmediaError, match="'my paint'.*'nowhere'"):
        evaluate.evaluate(tree)


class CheckingLayout:
    """Stands in for a UI layout: every property and operator a draw function names must exist."""

    def __init__(self, bpy):
        self.bpy, self.drawn = bpy, []

    def _check(self, data, name):
        assert name in data.bl_rna.properties, f"{data!r} has no property {name!r}"
        self.drawn.append(name)

    def prop(self, data, name, **kw):
        self._check(data, name)

    def prop_search(self, data, name, search_data, search_name, **kw):
        self._check(data, name)
        assert hasattr(search_data, search_name)

    def template_ID(self, data, name, **kw):
        self._check(data, name)

    def operator(self, idname, **kw):
        category, name = idname.split(".")
        assert hasattr(getattr(self.bpy.ops, category), name), idname
        self.drawn.append(idname)
        return SimpleNamespace()

    def row(self, **kw):
        return self

    column = box = split = row

    def template_icon(self, icon_value, scale=1.0):
        assert isinstance(icon_value, int) and icon_value > 0
        self.drawn.append("template_icon")

    def label(self, **kw):
        pass


def test_panels_and_nodes_draw_only_what_exists(blank, photo_path):
    from mixmedia.addon import evaluate, panels

    tree = photo_tree(blank, photo_path)
    evaluate.evaluate(tree)
    tree.nodes.active = tree.nodes["cluster"]
    context = SimpleNamespace(space_data=SimpleNamespace(edit_tree=tree, tree_type="MixmediaNodeTree"), region=SimpleNamespace(width=300))
    layout = CheckingLayout(blank)
    for panel in panels.CLASSES:
        assert panel.poll(context)
        panel.draw(SimpleNamespace(layout=layout), context)
    assert {"mixmedia.evaluate_tree", "mixmedia.build", "mixmedia.bake_levels", "mixmedia.design_gallery", "mixmedia.use_look", "look",
            "filter_2", "mm_count"} <= set(layout.drawn)
    for node in tree.nodes:
        node.draw_buttons_ext(context, layout)
    assert "blender_image" in layout.drawn


def test_a_saved_choice_survives_new_and_reordered_choices(blank, tmp_path):
    from mixmedia import addon
    from mixmedia.addon.tree import node_idname

    def declare(choices):
        nodes.unregister("test_choice")
        nodes.register(nodes.NodeType(id="test_choice", label="Choice", category="Color", help="a choice", run=lambda i, c, look: {},
                                      params=(Param("look", "choice", "dry", "the look", choices=choices),)))
        addon.unregister()
        addon.register()

    declare(("dry", "wet"))
    try:
        tree = blank.data.node_groups.new("t", "MixmediaNodeTree")
        tree.nodes.new(node_idname("test_choice")).mm_look = "wet"
        blank.ops.wm.save_as_mainfile(filepath=str(tmp_path / "choice.blend"))
        declare(("glossy", "dry", "wet"))  # by position, "wet" (1) would now read back as "dry"
        blank.ops.wm.open_mainfile(filepath=str(tmp_path / "choice.blend"))
        assert blank.data.node_groups["t"].nodes[0].mm_look == "wet"
    finally:
        nodes.unregister("test_choice")
        addon.unregister()
        addon.register()


def drawn_boxes(tree):
    """(name, x, y, width, height) of each Mixed Media node as the layout estimates Blender draws it."""
    from mixmedia.addon import layout

    return [(n.name, n.location.x, n.location.y, *layout.node_size(nodes.NODE_TYPES[n.mm_type], n.width)) for n in tree.nodes]


def built_trees(bpy):
    """Trees as a user gets them: every bundled preset imported, Build at 2 to 8 levels, every look of the gallery used."""
    from mixmedia.addon.operators import build_levels

    for name in nodes.preset_names():
        assert bpy.ops.mixmedia.import_preset(filepath=str(nodes.presets.PRESET_DIR / f"{name}.json")) == {"FINISHED"}
        yield f"preset {name}", bpy.data.node_groups[name]
    tree = bpy.data.node_groups.new("built", "MixmediaNodeTree")
    for levels in range(2, 9):  # the tallest filters, so that a column of them is as long as it gets
        build_levels(tree, ["pencil", "pencil_sketch", "watercolor", "oil", "cartoon", "impressionist", "photocopy", "none"][:levels])
        yield f"Build {levels} levels", tree
    for item in tree.bl_rna.properties["look"].enum_items:
        tree.look = item.identifier
        assert bpy.ops.mixmedia.use_look(tree="built") == {"FINISHED"}
        yield f"Use {item.identifier}", tree


def test_imported_and_built_trees_have_no_overlapping_nodes_and_none_selected(blank):
    from mixmedia.addon import layout

    seen = 0
    for where, tree in built_trees(blank):
        assert layout.overlapping(drawn_boxes(tree)) == [], where
        assert not any(node.select for node in tree.nodes), where
        seen += 1
    from mixmedia.nodes.apps import gallery

    assert seen == len(nodes.preset_names()) + 7 + len(gallery.COMBOS)


def test_the_layout_moves_only_nodes_that_overlap(blank):
    from mixmedia.addon import layout
    from mixmedia.addon.convert import new_tree

    graph = nodes.standard_graph(["oil", "pencil"])
    for k, node in enumerate(graph.nodes.values()):  # far apart: nothing to move
        node.location = (1000.0 * k, -2000.0 * (k % 3))
    tree = new_tree(graph, "apart")
    assert [tuple(n.location) for n in tree.nodes] == [n.location for n in graph.nodes.values()]
    graph.nodes["paint1"].location = graph.nodes["paint0"].location  # one node on top of another: only it moves, down
    tree = new_tree(graph, "stacked")
    moved = {n.name for n, node in zip(tree.nodes, graph.nodes.values()) if tuple(n.location) != node.location}
    assert moved == {"paint1"} and tree.nodes["paint1"].location.y < tree.nodes["paint0"].location.y
    assert layout.overlapping(drawn_boxes(tree)) == []


def test_nodes_are_wide_enough_for_their_labels(blank):
    """Measured with Blender's own UI font: every field's "Title: value" and every header fits the node's width."""
    import blf

    from mixmedia.addon import layout
    from mixmedia.addon.tree import node_class

    blf.size(0, 11)
    for node_type in nodes.NODE_TYPES.values():
        width = node_class(node_type.id).bl_width_default
        texts = [f"{p.title} {layout.value_text(p)}" for p in node_type.params if p.kind not in ("string", "choice")]
        halves = [t for p in node_type.params if p.kind == "choice" for t in (p.title, layout.value_text(p) + "  ")]
        assert all(blf.dimensions(0, text)[0] + 30 <= width for text in texts + [node_type.label]), node_type.id
        assert all(blf.dimensions(0, text)[0] + 16 <= width / 2 for text in halves), node_type.id


def test_node_bodies_are_coloured_by_category(blank):
    from mixmedia.addon.convert import new_tree

    tree = new_tree(nodes.standard_graph(["oil", "watercolor"]), "colours")
    for node_type in nodes.NODE_TYPES.values():  # and a node added one by one, as the editor's Add menu does
        tree.nodes.new(f"MixmediaNode_{node_type.id.replace('.', '_')}")
    colours: dict[str, set] = {}
    for node in tree.nodes:
        assert node.use_custom_color, node.name
        colours.setdefault(node.node_type.category, set()).add(tuple(round(c, 4) for c in node.color))
    assert set(colours) == set(nodes.CATEGORIES)
    assert all(len(shades) == 1 for shades in colours.values())  # one colour per category
    assert len({next(iter(shades)) for shades in colours.values()}) == len(colours)  # and a different one for each


def test_the_tree_shows_no_group_interface_settings(blank):
    tree = blank.data.node_groups.new("plain", "MixmediaNodeTree")
    assert tree.bl_use_group_interface is False


def test_each_node_shows_a_preview_of_its_result_without_adding_images(blank, photo_path):
    from mixmedia.addon import evaluate, thumbnails
    from mixmedia.nodes.pictures import thumbnail

    tree = photo_tree(blank, photo_path)
    images = set(blank.data.images.keys())
    result = evaluate.evaluate(tree)
    assert set(blank.data.images.keys()) - images == {tree.nodes["output"].mm_name}  # only the Output node's image
    photo_height, photo_width = 64, 96
    for node in tree.nodes:
        preview = thumbnails.get(node)
        assert preview is not None, node.name
        width, height = preview.image_size
        assert max(width, height) <= thumbnails.PREVIEW_SIZE and abs(width / height - photo_width / photo_height) < 0.05
    shown = np.array(thumbnails.get(tree.nodes["paint0"]).image_pixels_float[:], np.float32).reshape(64, 96, 4)[::-1, :, :3]
    byte = 1 / 255 + 1e-6  # Blender keeps a preview's pixels in 8 bits
    assert np.abs(shown - thumbnail(IMAGE, result.results["paint0"]["image"], thumbnails.PREVIEW_SIZE)).max() < byte
    shown = np.array(thumbnails.get(tree.nodes["close"]).image_pixels_float[:], np.float32).reshape(64, 96, 4)[::-1, :, :3]
    assert np.abs(shown - to_picture(LEVELS, result.results["close"]["levels"])).max() < byte  # a level map in its colours

    def pixels(name):
        return np.array(thumbnails.get(tree.nodes[name]).image_pixels_float[:], np.float32)

    before = {name: pixels(name) for name in ("paint0", "color", "output")}
    tree.nodes["color"].mm_alpha = 0.9  # a live slider: only what it changes gets a new picture
    evaluate.evaluate(tree)
    assert np.array_equal(pixels("paint0"), before["paint0"])
    assert not np.array_equal(pixels("color"), before["color"]) and not np.array_equal(pixels("output"), before["output"])
    tree.show_previews = False  # the toggle: previews forgotten, and none made while off
    assert thumbnails.get(tree.nodes["paint0"]) is None
    tree.nodes["color"].mm_alpha = 0.2
    evaluate.evaluate(tree)
    assert all(thumbnails.get(node) is None for node in tree.nodes)
    tree.show_previews = True  # on again: the next run pictures every node, even those it takes from the cache
    evaluate.evaluate(tree)
    assert all(thumbnails.get(node) is not None for node in tree.nodes)


def test_a_renamed_node_keeps_its_preview_and_timing(blank, photo_path):
    """Previews and timings are keyed by the node's persistent identifier, not its name: two nodes that swap names each
    keep their own, and a copy of a node (which copies its identifier) is given one of its own."""
    from mixmedia.addon import evaluate, thumbnails, state

    tree = photo_tree(blank, photo_path)
    evaluate.evaluate(tree)
    paint, close = tree.nodes["paint0"], tree.nodes["close"]

    def pixels(node):
        return np.array(thumbnails.get(node).image_pixels_float[:], np.float32)

    before = {node.name: (pixels(node), state.node_seconds(node)) for node in (paint, close)}
    assert not np.array_equal(before["paint0"][0], before["close"][0]) and None not in (before["paint0"][1], before["close"][1])
    paint.name, close.name = "swap", "paint0"
    paint.name = "close"
    assert (paint.name, close.name) == ("close", "paint0")
    for node, old_name in ((paint, "paint0"), (close, "close")):
        assert np.array_equal(pixels(node), before[old_name][0]) and state.node_seconds(node) == before[old_name][1]
    copy = tree.nodes.new(paint.bl_idname)
    setattr(copy, state.IDENTIFIER, state.identifier(paint))  # as Shift+D copies it
    tree.links.new(paint.inputs[0].links[0].from_socket, copy.inputs[0])
    evaluate.evaluate(tree)
    assert state.identifier(copy) not in ("", state.identifier(paint))
    assert np.array_equal(pixels(paint), before["paint0"][0])  # the original keeps its picture (its result is unchanged)


def test_building_a_tree_runs_its_update_once_whatever_its_size(blank, monkeypatch):
    """Blender runs the tree's update after every node, socket and link it creates; the update looks at every link,
    so building a tree that way is quadratic. A tree being built is updated once, at the end."""
    from mixmedia.addon import tree as tree_module
    from mixmedia.addon.convert import graph_to_tree

    calls = []
    real = tree_module.tree_changed
    monkeypatch.setattr(tree_module, "tree_changed", lambda tree: (calls.append(tree.name), real(tree)))
    for levels in (2, 8):
        graph = nodes.standard_graph(["oil"] * levels)
        graph.nodes["paint1"].muted = True
        tree = blank.data.node_groups.new(f"levels{levels}", "MixmediaNodeTree")
        calls.clear()
        graph_to_tree(graph, tree)
        assert calls == [tree.name]
        assert [n.mute for n in tree.nodes] == [n.muted for n in graph.nodes.values()]
        assert len(tree.links) == sum(len(n.inputs) for n in graph.nodes.values())
        assert all(link.is_valid for link in tree.links)
    tree.links.new(tree.nodes["detail"].outputs[0], tree.nodes["color"].inputs[0])  # a wrong type after the build: red
    tree.update()
    assert not tree.nodes["color"].inputs[0].links[0].is_valid


def test_viewing_a_node_not_connected_to_the_output_runs_it(blank, photo_path):
    from mixmedia.addon import binding, evaluate, publish
    from mixmedia.addon.tree import node_idname

    tree = photo_tree(blank, photo_path)
    loose = tree.nodes.new(node_idname("detail_map"))
    tree.links.new(tree.nodes["photo"].outputs["Image"], loose.inputs["Image"])
    loose.mm_view = True
    for run in (lambda: evaluate.evaluate(tree), lambda: _background_result(tree)):
        result = run()
        ids = binding.bind(tree).ids
        detail = result.results[ids[loose.name]]["detail"]
        np.testing.assert_allclose(detail, engine.detail_map(engine.read(photo_path).rgb), atol=1e-5)
        shown = output_pixels(blank, publish.PREVIEW_IMAGE)
        assert np.abs(shown - to_picture(nodes.NODE_TYPES["detail_map"].outputs[0].type, detail)).max() < 1e-4


def _background_result(tree):
    """The result of an automatic evaluation on the worker thread, its images written."""
    from mixmedia.addon import evaluate, state

    evaluate.start_background(tree)
    run = state.state(tree).running
    evaluate.finish_background(tree)
    return run.result
