"""Compositor filters in: a compositor node group of the file (here Blender's anisotropic Kuwahara) as a level's medium,
rendered headless by Blender's compositor, against the compositor's own render of that group on the same photo."""

from __future__ import annotations

import json
import os
import re
import tempfile
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia import engine, nodes
from mixmedia.engine.color import linear_to_srgb
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.io.exr import read_multilayer
from mixmedia.nodes import catalog
from mixmedia.nodes.apps import cli

OpenEXR = pytest.importorskip("OpenEXR")


@pytest.fixture(scope="module")
def photo(tmp_path_factory):
    path = tmp_path_factory.mktemp("photo") / "coffee.png"
    cv2.imwrite(str(path), cv2.resize(data.coffee(), (120, 80), interpolation=cv2.INTER_AREA)[..., ::-1])
    return path


def kuwahara_graph(settings: str = "Size=4") -> nodes.Graph:
    """The standard graph whose medium level is painted by the compositor group "Kuwahara"."""
    graph = nodes.standard_graph(["oil", "watercolor", "pencil"])
    graph.nodes["paint1"].type = "compositor_filter"
    graph.nodes["paint1"].params = {"group": "Kuwahara", "settings": settings}
    return graph


def test_without_blender_the_node_says_where_it_renders(photo, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(catalog.COMPOSITOR, "host", None)
    with pytest.raises(MixmediaError, match="node 'paint1' \\(Compositor Filter\\): the compositor group 'Kuwahara' renders only in Blender"):
        nodes.Executor().run(kuwahara_graph(), engine.read(photo).rgb)
    preset = tmp_path / "kuwahara.json"
    preset.write_text(kuwahara_graph().to_json())
    assert cli.main(["render", str(photo), "-o", str(tmp_path / "out.png"), "--preset", str(preset)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "'Kuwahara' renders only in Blender" in err
    assert not (tmp_path / "out.png").exists()


#: The settings text of a Compositor Filter node whose Kuwahara group (kuwahara_group) has Size 4 and its other defaults.
SIZE_4 = "Size=4, Uniformity=4, Sharpness=1, High Precision=false"


def kuwahara_group(bpy, name: str = "Kuwahara"):
    """A user's compositor group: Image, Size (0 to 50), Uniformity, Sharpness (a factor) and High Precision in, Blender's
    anisotropic Kuwahara, Image out."""
    group = bpy.data.node_groups.new(name, "CompositorNodeTree")
    face = group.interface
    face.new_socket("Image", in_out="INPUT", socket_type="NodeSocketColor")
    size = face.new_socket("Size", in_out="INPUT", socket_type="NodeSocketFloat", description="the brush's radius in pixels")
    size.default_value, size.min_value, size.max_value = 6.0, 0.0, 50.0
    face.new_socket("Uniformity", in_out="INPUT", socket_type="NodeSocketInt").default_value = 4
    sharpness = face.new_socket("Sharpness", in_out="INPUT", socket_type="NodeSocketFloat")
    sharpness.subtype, sharpness.min_value, sharpness.max_value, sharpness.default_value = "FACTOR", 0.0, 1.0, 1.0
    face.new_socket("High Precision", in_out="INPUT", socket_type="NodeSocketBool")
    face.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    given, result, kuwahara = group.nodes.new("NodeGroupInput"), group.nodes.new("NodeGroupOutput"), group.nodes.new("CompositorNodeKuwahara")
    for socket in ("Image", "Size", "Uniformity", "Sharpness", "High Precision"):
        group.links.new(given.outputs[socket], kuwahara.inputs[socket])
    group.links.new(kuwahara.outputs["Image"], result.inputs["Image"])
    return group


def compositors_own_render(bpy, group, photo, size: float) -> np.ndarray:
    """The group on the photo as a compositing artist renders it: the photo file in an Image node, the group, a 32-bit EXR
    (Standard view); sRGB, top row first. Written here, apart from the add-on's code."""
    scene = bpy.data.scenes.new("reference")
    tree = bpy.data.node_groups.new("reference", "CompositorNodeTree")
    tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    source, painter, out = tree.nodes.new("CompositorNodeImage"), tree.nodes.new("CompositorNodeGroup"), tree.nodes.new("NodeGroupOutput")
    source.image = bpy.data.images.load(str(photo), check_existing=True)
    painter.node_tree = group
    painter.inputs["Size"].default_value = size
    tree.links.new(source.outputs["Image"], painter.inputs["Image"])
    tree.links.new(painter.outputs["Image"], out.inputs["Image"])
    if hasattr(scene, "compositor_effects"):  # Blender 5.3
        scene.compositor_effects.new(name="reference").node_group = tree
    else:
        scene.compositing_node_group = tree
    scene.render.engine, scene.cycles.device, scene.cycles.samples = "CYCLES", "CPU", 1  # no GPU context (none here)
    if hasattr(scene.render, "compositor_device"):
        scene.render.compositor_device = "CPU"
    scene.render.resolution_x, scene.render.resolution_y = source.image.size
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format, scene.render.image_settings.color_depth = "OPEN_EXR", "32"
    scene.view_settings.view_transform = "Standard"
    with tempfile.TemporaryDirectory() as folder:
        scene.render.filepath = os.path.join(folder, "reference.exr")
        bpy.ops.render.render(write_still=True, scene=scene.name)
        channels = OpenEXR.File(scene.render.filepath, separate_channels=True).channels()
    return linear_to_srgb(np.dstack([channels[c].pixels for c in "RGB"]))


def kuwahara_tree(bpy, photo, settings: str = "Size=4"):
    from mixmedia.addon.convert import new_tree

    tree = new_tree(kuwahara_graph(settings), "kuwahara")
    tree.nodes["photo"].blender_image = bpy.data.images.load(str(photo), check_existing=True)
    return tree


def test_a_kuwahara_group_paints_a_level_as_the_compositor_does(blender5, photo, tmp_path):
    from mixmedia.addon import evaluate
    from mixmedia.addon.render import render_tree

    group = kuwahara_group(blender5)
    tree = kuwahara_tree(blender5, photo)
    result = evaluate.evaluate(tree)
    painted = result.results["paint1"]["image"]
    reference = compositors_own_render(blender5, group, photo, size=4.0)
    assert painted.shape == reference.shape
    assert np.abs(painted - reference).max() <= 1 / 255
    rgb = engine.read(photo).rgb
    assert np.abs(painted - rgb).mean() > 0.01  # the Kuwahara painted it
    assert np.abs(painted - compositors_own_render(blender5, group, photo, size=10.0)).mean() > 0.003  # Size=4 was used
    level1 = result.results["close"]["levels"].labels == 1
    assert np.abs(result.results["fuse2"]["image"][level1] - painted[level1]).mean() < np.abs(rgb[level1] - painted[level1]).mean()
    render_tree(tree, str(photo), str(tmp_path / "out.png"))  # `python -m mixmedia.addon.render` renders it too
    assert np.abs(engine.read(tmp_path / "out.png").rgb - result.output).max() <= 1 / 255
    render_tree(tree, str(photo), str(tmp_path / "out.exr"))  # and its layers
    assert np.abs(linear_to_srgb(read_multilayer(tmp_path / "out.exr")["paint1"]) - painted).max() <= 1e-4


def test_the_groups_inputs_are_set_by_name_and_checked(blender5, photo):
    from mixmedia.addon import compositor

    kuwahara_group(blender5)
    rgb = engine.read(photo).rgb
    assert np.abs(compositor.render_group("Kuwahara", rgb, "Size=2") - compositor.render_group("Kuwahara", rgb, "Size = 9")).mean() > 0.003
    inputs = "its inputs: Size, Uniformity, Sharpness, High Precision"
    for settings, message in (("Radius=3", f"compositor group 'Kuwahara' has no input 'Radius' \\({inputs}\\)"),
                              ("Size=big", "compositor group 'Kuwahara': parameter 'Size' must be a number, got 'big'"),
                              ("Size=500", "compositor group 'Kuwahara': parameter 'Size' = 500.0 is out of range \\[0.0, 50.0\\]"),
                              ("Uniformity=2.5", "parameter 'Uniformity' must be a whole number, got 2.5"),
                              ("High Precision=maybe", "parameter 'High Precision' must be true or false, got 'maybe'")):
        with pytest.raises(MixmediaError, match=message):
            compositor.render_group("Kuwahara", rgb, settings)
    flat = blender5.data.node_groups.new("Flat", "CompositorNodeTree")
    flat.interface.new_socket("Amount", in_out="INPUT", socket_type="NodeSocketFloat")
    with pytest.raises(MixmediaError, match="compositor group 'Flat' needs a colour input and a colour output"):
        compositor.render_group("Flat", rgb)


def test_the_groups_interface_declares_the_nodes_parameters(blender5):
    from mixmedia.addon import compositor

    group = kuwahara_group(blender5)
    size, uniformity, sharpness, precise = compositor.group_params(group)
    assert (size.name, size.kind, size.default, size.min, size.max, size.help) == ("Size", "float", 6.0, 0.0, 50.0, "the brush's radius in pixels")
    assert (uniformity.kind, uniformity.default, uniformity.min, uniformity.max) == ("int", 4, None, None)  # Blender's ±2³¹: no range
    assert (sharpness.kind, sharpness.default, sharpness.min, sharpness.max) == ("float", 1.0, 0.0, 1.0)
    assert (precise.kind, precise.default, precise.title) == ("bool", False, "High Precision")
    group.interface.new_socket("Offset", in_out="INPUT", socket_type="NodeSocketVector")  # no parameter kind: the group's value
    assert [p.name for p in compositor.group_params(group)] == ["Size", "Uniformity", "Sharpness", "High Precision"]
    group.interface.new_socket("Size", in_out="INPUT", socket_type="NodeSocketFloat")
    with pytest.raises(MixmediaError, match="compositor group 'Kuwahara' has two inputs named 'Size': rename one"):
        compositor.group_params(group)


def test_the_node_has_the_groups_inputs_as_its_own_sockets(blender5, photo):
    from mixmedia.addon import compositor, evaluate
    from mixmedia.addon.convert import tree_to_graph

    kuwahara_group(blender5)
    tree = kuwahara_tree(blender5, photo)
    node = tree.nodes["paint1"]
    sockets = compositor.input_sockets(node)
    assert [(s.name, s.bl_idname) for s in sockets] == [("Size", "NodeSocketFloat"), ("Uniformity", "NodeSocketInt"),
                                                       ("Sharpness", "NodeSocketFloatFactor"), ("High Precision", "NodeSocketBool")]
    assert [s.default_value for s in sockets] == [4.0, 4, 1.0, False]  # the preset's Size, the group's defaults
    assert sockets[0].description == "the brush's radius in pixels (float in [0, 50])"
    assert node.mm_settings == SIZE_4
    first = evaluate.evaluate(tree)
    node.inputs["Uniformity"].default_value = 12
    node.inputs["Sharpness"].default_value = 0.3
    assert node.mm_settings == "Size=4, Uniformity=12, Sharpness=0.3, High Precision=false"
    entry = json.loads(tree_to_graph(tree)[0].to_json())["nodes"]
    assert next(n for n in entry if n["id"] == "paint1")["params"]["settings"] == node.mm_settings
    again = evaluate.evaluate(tree)
    assert "paint1" in again.ran and "paint0" not in again.ran
    assert np.abs(again.results["paint1"]["image"] - first.results["paint1"]["image"]).mean() > 1e-3
    other = kuwahara_group(blender5, "Soft")
    other.interface.remove(other.interface.items_tree["Uniformity"])
    node.mm_group = "Soft"  # the sockets follow the group; same-named ones keep this node's values
    assert [(s.name, s.default_value) for s in compositor.input_sockets(node)] == [("Size", 4.0), ("Sharpness", pytest.approx(0.3)),
                                                                                  ("High Precision", False)]
    node.mm_group = "Gone"  # a missing (or renamed) group leaves them alone
    assert len(compositor.input_sockets(node)) == 3 and compositor.filter_problem(node) == ("No compositor group 'Gone'", False)


def test_an_edited_interface_is_flagged_and_updated_on_the_node(blender5, photo):
    from mixmedia.addon import compositor

    group = kuwahara_group(blender5)
    node = kuwahara_tree(blender5, photo).nodes["paint1"]
    assert compositor.filter_problem(node) == ("", False)
    extra = group.interface.new_socket("Extra", in_out="INPUT", socket_type="NodeSocketFloat")
    extra.default_value = 2.5
    assert compositor.filter_problem(node) == ("The group's inputs changed", True)
    layout = DrawnLayout()
    node.draw_buttons(SimpleNamespace(), layout)
    assert ("operator", "mixmedia.update_group_inputs") in layout.drawn
    with blender5.context.temp_override(node=node):
        assert blender5.ops.mixmedia.update_group_inputs() == {"FINISHED"}
    assert compositor.filter_problem(node) == ("", False)
    assert node.mm_settings == SIZE_4 + ", Extra=2.5"


def test_an_edit_of_the_group_renders_again_and_nothing_else_does(blender5, photo):
    from mixmedia.addon import evaluate

    group = kuwahara_group(blender5)
    tree = kuwahara_tree(blender5, photo)
    first = evaluate.evaluate(tree)
    assert "paint1" in evaluate.evaluate(tree).results and evaluate.evaluate(tree).ran == []
    group.nodes["Kuwahara"].inputs["Eccentricity"].default_value = 0.2  # not an input of the group: its own value
    again = evaluate.evaluate(tree)
    assert "paint1" in again.ran and "paint0" not in again.ran
    assert np.abs(again.results["paint1"]["image"] - first.results["paint1"]["image"]).max() > 0


def test_the_preset_stores_the_group_by_name_and_a_file_without_it_names_it(blender5, photo):
    from mixmedia.addon import compositor, evaluate
    from mixmedia.addon.convert import new_tree, tree_to_graph

    kuwahara_group(blender5)
    preset = tree_to_graph(kuwahara_tree(blender5, photo))[0].to_json()
    entry = next(n for n in json.loads(preset)["nodes"] if n["id"] == "paint1")
    assert entry["type"] == "compositor_filter" and entry["params"] == {"group": "Kuwahara", "settings": SIZE_4}
    blender5.ops.wm.read_factory_settings(use_empty=True)
    kuwahara_group(blender5, "Blur")
    tree = new_tree(nodes.loads(preset), "imported")
    tree.nodes["photo"].blender_image = blender5.data.images.load(str(photo))
    with pytest.raises(MixmediaError, match="node 'paint1' \\(Compositor Filter\\): no compositor node group named 'Kuwahara' in this "
                                            "file \\(its compositor groups: 'Blur'\\)"):
        evaluate.evaluate(tree)
    node = tree.nodes["paint1"]
    assert tree_to_graph(tree)[0].nodes["paint1"].params["settings"] == SIZE_4  # kept as it was, for when the group comes
    kuwahara_group(blender5)
    node.mm_group = "Kuwahara"
    assert [s.default_value for s in compositor.input_sockets(node)] == [4.0, 4, 1.0, False] and node.mm_settings == SIZE_4
    assert compositor.filter_problem(node) == ("", False)


def test_settings_out_of_the_groups_range_are_kept_and_named(blender5, photo):
    from mixmedia.addon import compositor, evaluate

    kuwahara_group(blender5)
    tree = kuwahara_tree(blender5, photo, "Size=500")
    node = tree.nodes["paint1"]
    assert node.mm_settings == "Size=500" and compositor.input_sockets(node)[0].default_value == 6.0  # not applied
    problem = "compositor group 'Kuwahara': parameter 'Size' = 500.0 is out of range [0.0, 50.0]"
    assert compositor.filter_problem(node) == (problem, False)
    with pytest.raises(MixmediaError, match=f"^node 'paint1' \\(Compositor Filter\\): {re.escape(problem)}$"):
        evaluate.evaluate(tree)
    node.mm_settings = "Size=7"
    assert node.mm_settings == "Size=7, Uniformity=4, Sharpness=1, High Precision=false"


def test_auto_update_on_the_worker_thread_says_to_press_evaluate(blender5, photo):
    from mixmedia.addon import evaluate, state

    kuwahara_group(blender5)
    tree = kuwahara_tree(blender5, photo)
    evaluate.start_background(tree)
    evaluate.finish_background(tree)
    assert "runs only on Blender's own thread: press Evaluate" in state.state(tree).error
    assert blender5.data.images.get("Mixed Media") is None


class DrawnLayout:
    """Stands in for a UI layout: records what a draw function shows, each a property that exists."""

    def __init__(self):
        self.drawn = []

    def prop(self, data, name, text="", **kw):
        assert name in data.bl_rna.properties, f"{data!r} has no property {name!r}"
        self.drawn.append((name, text))

    def prop_search(self, data, name, search_data, search_name, **kw):
        assert name in data.bl_rna.properties and hasattr(search_data, search_name)
        self.drawn.append((name, search_name))

    def row(self, **kw):
        return self

    column = split = row

    def label(self, text="", **kw):
        self.drawn.append(("label", text))

    def operator(self, idname, **kw):
        self.drawn.append(("operator", idname))

    def context_pointer_set(self, name, data):
        pass

    def template_icon(self, **kw):
        pass


def test_the_node_shows_the_groups_menu_and_what_is_wrong(blender5, photo):
    kuwahara_group(blender5)
    node = kuwahara_tree(blender5, photo).nodes["paint1"]
    layout = DrawnLayout()
    node.draw_buttons(SimpleNamespace(), layout)
    assert ("mm_group", "node_groups") in layout.drawn and not any(name == "mm_settings" for name, _ in layout.drawn)
    assert not any(name == "label" for name, _ in layout.drawn)  # nothing wrong, not evaluated: no line
    node.mm_group = "Gone"
    layout = DrawnLayout()
    node.draw_buttons(SimpleNamespace(), layout)
    assert ("label", "No compositor group 'Gone'") in layout.drawn


def test_the_compositor_filter_renders_or_says_which_blender_it_needs(bpy, photo):
    """Every Blender of the matrix runs this (none skips it): 5.0 and later paint the level, older ones refuse in one line."""
    from mixmedia.addon import compositor, evaluate

    bpy.ops.wm.read_factory_settings(use_empty=True)
    if bpy.app.version >= compositor.FIRST_BLENDER:
        kuwahara_group(bpy)
        result = evaluate.evaluate(kuwahara_tree(bpy, photo))
        assert np.abs(result.results["paint1"]["image"] - engine.read(photo).rgb).mean() > 0.01
        return
    tree = kuwahara_tree(bpy, photo)
    with pytest.raises(MixmediaError, match=f"'paint1' \\(Compositor Filter\\): a compositor group as a filter needs Blender 5.0 or "
                                            f"later; this is Blender {bpy.app.version_string}"):
        evaluate.evaluate(tree)
