"""Layers out: `mixmedia render -o out.exr` and the Output node's Layers write every stage into a multilayer OpenEXR, read back
with the OpenEXR library and with Blender itself (a compositor Image node's outputs), against the engine's own stages."""

from __future__ import annotations

import os

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia import engine, nodes
from mixmedia.engine.color import linear_to_srgb, srgb_to_linear
from mixmedia.engine.io.exr import read_multilayer
from mixmedia.nodes.apps import cli
from mixmedia.nodes.sockets import IMAGE

OpenEXR = pytest.importorskip("OpenEXR")
TOLERANCE = 1e-4
#: The default preset's passes: the result, each node's output, one mask per level of the closed level map.
DEFAULT_PASSES = {"Combined", "photo", "detail", "cluster", "close", "close_level0", "close_level1", "close_level2", "paint0", "paint1",
                  "paint2", "mask1", "mask2", "fuse1", "fuse2", "color"}


@pytest.fixture(scope="module")
def photo(tmp_path_factory):
    path = tmp_path_factory.mktemp("photo") / "coffee.png"
    cv2.imwrite(str(path), cv2.resize(data.coffee(), (120, 80), interpolation=cv2.INTER_AREA)[..., ::-1])
    return path


@pytest.fixture(scope="module")
def stages(photo):
    """The engine's own outputs of every node of the default preset, on the photo."""
    graph = nodes.load_preset("default")
    return graph, nodes.Executor().run(graph, engine.read(photo).rgb)


@pytest.fixture(scope="module")
def rendered(photo, tmp_path_factory):
    out = tmp_path_factory.mktemp("exr") / "out.exr"
    assert cli.main(["render", str(photo), "-o", str(out)]) == 0
    return out


def expected_pass(graph, result, name: str) -> np.ndarray:
    """What pass ``name`` must hold, computed here from the run's results (not by the code that wrote the file)."""
    if name == "Combined":
        return np.dstack([srgb_to_linear(result.output), np.ones(result.output.shape[:2], np.float32)])
    if name.startswith("close_level"):
        return (result.results["close"]["levels"].labels == int(name.removeprefix("close_level"))).astype(np.float32)
    (socket,) = nodes.NODE_TYPES[graph.nodes[name].type].outputs
    value = result.results[name][socket.name]
    if socket.type == IMAGE:
        return srgb_to_linear(value)
    return (value.labels if hasattr(value, "labels") else value).astype(np.float32)


def test_the_exr_holds_every_stage_as_a_32_bit_float_pass(rendered, stages):
    graph, result = stages
    passes = read_multilayer(rendered)
    assert set(passes) == DEFAULT_PASSES
    for name, pixels in passes.items():
        expected = expected_pass(graph, result, name)
        assert pixels.shape == expected.shape, name
        assert np.abs(pixels - expected).max() <= TOLERANCE, name
    channels = OpenEXR.File(str(rendered), separate_channels=True).channels()
    assert {channel.type() for channel in channels.values()} == {OpenEXR.FLOAT}
    assert {"mixmedia.Combined.A", "mixmedia.paint0.R", "mixmedia.detail.V", "mixmedia.close_level2.V"} <= set(channels)


def test_the_images_are_linear_and_come_back_to_the_engines_srgb(rendered, stages):
    graph, result = stages
    passes = read_multilayer(rendered)
    for name in ("paint0", "fuse1", "color"):
        srgb = np.clip(result.results[name]["image"], 0.0, 1.0)
        assert np.abs(linear_to_srgb(passes[name]) - srgb).max() <= TOLERANCE, name
        mid = (srgb > 0.2) & (srgb < 0.8)
        assert (passes[name][mid] < srgb[mid] - 0.02).all(), f"{name} is not linear light"  # linear is darker in the mid-tones
    assert np.array_equal(passes["detail"], result.results["detail"]["detail"])
    assert np.array_equal(passes["mask1"].astype(bool), result.results["mask1"]["mask"])


def test_a_photo_with_alpha_keeps_it_in_combined(photo, tmp_path):
    rgb = cv2.imread(str(photo))
    alpha = np.tile(np.linspace(0, 255, rgb.shape[1]).astype(np.uint8), (rgb.shape[0], 1))
    cv2.imwrite(str(tmp_path / "rgba.png"), np.dstack([rgb, alpha]))
    assert cli.main(["render", str(tmp_path / "rgba.png"), "-o", str(tmp_path / "rgba.exr"), "--filters", "none,pencil"]) == 0
    combined = read_multilayer(tmp_path / "rgba.exr")["Combined"]
    assert np.abs(combined[..., 3] - alpha / 255.0).max() <= TOLERANCE


@pytest.mark.parametrize("argv, message", [
    (["render", "{photo}", "-o", "{tmp}/out.exr", "--bits", "16"], "--bits 16: an OpenEXR output is always 32-bit float"),
    (["filter", "oil", "{photo}", "-o", "{tmp}/out.exr"], "unknown output format '.exr' (use .png, .jpg or .tif)"),
    (["render", "{photo}", "-o", "{tmp}/out.exrx"], "unknown output format '.exrx' (use .png, .jpg, .tif or .exr)"),
])
def test_exr_errors_are_one_line_and_write_nothing(photo, tmp_path, capsys, argv, message):
    assert cli.main([a.format(photo=photo, tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err
    assert os.listdir(tmp_path) == []


def test_a_batch_writes_exr_files_into_a_folder(photo, tmp_path):
    assert cli.main(["render", str(photo), "-o", str(tmp_path), "--format", "exr", "--filters", "none,oil"]) == 0
    assert set(read_multilayer(tmp_path / "coffee.exr")) >= {"Combined", "paint1", "fuse1", "close_level1"}


# In Blender: the file as a multilayer image whose compositor Image node has one output per stage.

def test_blender_reads_the_exr_as_one_image_output_per_stage(bpy, rendered, stages):
    from mixmedia.addon import compositor

    bpy.ops.wm.read_factory_settings(use_empty=True)
    image = bpy.data.images.load(str(rendered))
    tree = bpy.data.node_groups.new("read", "CompositorNodeTree")
    node = tree.nodes.new("CompositorNodeImage")
    node.image = image
    assert image.type == "MULTILAYER"
    assert {socket.name for socket in node.outputs} == DEFAULT_PASSES | {"Alpha"}
    assert node.outputs["Combined"].type == "RGBA" and node.outputs["detail"].type == "VALUE"
    if bpy.app.version < compositor.FIRST_BLENDER:
        pytest.skip("rendering the compositor headless needs Blender 5.0 (the compositor as a node group of the scene); "
                    f"this is {bpy.app.version_string}")
    graph, result = stages
    for name in ("Combined", "paint1", "fuse2", "detail", "close_level1"):
        expected = expected_pass(graph, result, name)
        got = compositor.render_pass(image, name)
        got = got if expected.ndim == 3 and expected.shape[2] == 4 else got[..., :3] if expected.ndim == 3 else got[..., 0]
        assert np.abs(got - expected).max() <= TOLERANCE, name


def test_the_output_nodes_layers_make_a_packed_multilayer_image(bpy, photo):
    from mixmedia.addon import compositor, evaluate
    from mixmedia.addon.convert import new_tree

    bpy.ops.wm.read_factory_settings(use_empty=True)
    tree = new_tree(nodes.standard_graph(["oil", "pencil"]), "layers")
    tree.nodes["photo"].blender_image = bpy.data.images.load(str(photo))
    tree.nodes["output"].mm_layers = True
    result = evaluate.evaluate(tree)
    image = bpy.data.images["Mixed Media Layers"]
    assert image.packed_file is not None
    user = bpy.data.node_groups.new("grade", "CompositorNodeTree").nodes.new("CompositorNodeImage")
    user.image = image
    assert {"Combined", "paint0", "paint1", "fuse1", "detail", "close_level0", "close_level1"} <= {s.name for s in user.outputs}
    if bpy.app.version < compositor.FIRST_BLENDER:
        pytest.skip(f"reading a pass back renders the compositor headless, which needs Blender 5.0; this is {bpy.app.version_string}")
    fused = compositor.render_pass(image, "fuse1")[..., :3]
    assert np.abs(linear_to_srgb(fused) - np.clip(result.results["fuse1"]["image"], 0, 1)).max() <= TOLERANCE
    tree.nodes["color"].mm_alpha = 0.9
    again = evaluate.evaluate(tree)
    assert user.image == bpy.data.images["Mixed Media Layers"] and len([i for i in bpy.data.images if "Layers" in i.name]) == 1
    combined = compositor.render_pass(user.image, "Combined")[..., :3]
    assert np.abs(linear_to_srgb(combined) - again.output).max() <= TOLERANCE
    assert np.abs(again.output - result.output).max() > 0.01  # it is the new run's, not the old one's
