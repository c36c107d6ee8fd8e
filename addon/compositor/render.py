"""Rendering with Blender's compositor, headless: a plain tree of built-in nodes (the level's image, the user's group, a
Group Output) in a scene of its own, written to a 32-bit OpenEXR with the Standard view transform and read back; and
the stages of a render as the layers of one multilayer image."""

from __future__ import annotations

import os
import tempfile
import threading

import bpy
import numpy as np

from mixmedia.nodes.host_api import MixmediaError, linear_to_srgb

from .. import bridge
from .groups import _WORK, COMPOSITOR_TREE, check_blender, find_group, group_settings, image_sockets, socket_by_identifier


def use_compositor(scene, tree) -> None:
    """Make ``tree`` the compositor of ``scene``: a compositor effect from Blender 5.3 on (where the scene's
    ``compositing_node_group`` is deprecated), the scene's node group before."""
    effects = getattr(scene, "compositor_effects", None)
    if effects is None:
        scene.compositing_node_group = tree
    else:
        effects.new(name="mixmedia").node_group = tree


def without_gpu(scene) -> None:
    """Render ``scene`` with Cycles on the CPU (one sample: the compositor reads an image, not the scene) and composite on
    the CPU. Blender's default engine needs a GPU context; on a headless machine without EGL (a farm, a container)
    opening one aborts Blender."""
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    if hasattr(scene.render, "compositor_device"):
        scene.render.compositor_device = "CPU"


def render_tree(tree, width: int, height: int) -> np.ndarray:
    """What the compositor tree ``tree`` (a Group Output with a colour socket) gives at ``width``×``height``: float32
    H×W×4, scene-linear, top row first."""
    check_blender()
    if threading.current_thread() is not threading.main_thread():
        raise MixmediaError("Blender's compositor runs only on Blender's own thread: press Evaluate (Auto Update cannot run a "
                            "compositor group)")
    from ..render import blender_messages

    scene = bpy.data.scenes.new(_WORK)
    try:
        use_compositor(scene, tree)
        without_gpu(scene)
        settings = scene.render
        settings.resolution_x, settings.resolution_y, settings.resolution_percentage = width, height, 100
        settings.image_settings.file_format = "OPEN_EXR"
        settings.image_settings.color_depth = "32"
        scene.view_settings.view_transform = "Standard"
        scene.view_settings.look = "None"
        scene.view_settings.exposure, scene.view_settings.gamma = 0.0, 1.0
        with tempfile.TemporaryDirectory(prefix="mixmedia-compositor-") as folder:
            settings.filepath = os.path.join(folder, "render.exr")
            with blender_messages() as said:
                try:
                    bpy.ops.render.render(write_still=True, scene=scene.name)
                except RuntimeError as error:
                    raise MixmediaError(f"Blender's compositor failed: {str(error).strip().splitlines()[-1]}") from None
            if not os.path.isfile(settings.filepath):
                last = (said[0].strip().splitlines() or ["it wrote nothing"])[-1]
                raise MixmediaError(f"Blender's compositor rendered no image ({last})")
            import OpenEXR

            channels = OpenEXR.File(settings.filepath, separate_channels=True).channels()
            return np.dstack([channels[c].pixels for c in "RGBA"]).astype(np.float32)
    finally:
        bpy.data.scenes.remove(scene)


def render_group(name: str, rgb: np.ndarray, settings: str = "") -> np.ndarray:
    """The compositor group ``name`` on the sRGB image ``rgb`` (its inputs set by ``settings``), as sRGB in [0, 1]."""
    check_blender()
    group = find_group(name)
    image_in, image_out = image_sockets(group)
    values = group_settings(group, settings)
    height, width = rgb.shape[:2]
    tree = bpy.data.node_groups.new(_WORK, COMPOSITOR_TREE)
    image = bridge.write_image(f"{_WORK} image", rgb)
    try:
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
        source = tree.nodes.new("CompositorNodeImage")
        source.image = image
        painter = tree.nodes.new("CompositorNodeGroup")
        painter.node_tree = group
        for socket in painter.inputs:
            if socket.name in values:
                socket.default_value = values[socket.name]
        output = tree.nodes.new("NodeGroupOutput")
        tree.links.new(source.outputs["Image"], socket_by_identifier(painter.inputs, image_in))
        tree.links.new(socket_by_identifier(painter.outputs, image_out), output.inputs[0])
        return linear_to_srgb(render_tree(tree, width, height)[..., :3])
    finally:
        bpy.data.node_groups.remove(tree)
        bpy.data.images.remove(image)


def render_pass(image, pass_name: str) -> np.ndarray:
    """One pass of a multilayer image as a compositor Image node gives it: float32 H×W×4, top row first. Reads the image
    with Blender itself (a multilayer image has no ``pixels``); its size is the size of the pass."""
    tree = bpy.data.node_groups.new(_WORK, COMPOSITOR_TREE)
    try:
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
        source = tree.nodes.new("CompositorNodeImage")
        source.image = image
        outputs = {socket.name: socket for socket in source.outputs}
        if pass_name not in outputs:
            raise MixmediaError(f"image {image.name!r} has no layer {pass_name!r} (it has: {', '.join(outputs)})")
        tree.links.new(outputs[pass_name], tree.nodes.new("NodeGroupOutput").inputs[0])
        width, height = image_size(image)
        return render_tree(tree, width, height)
    finally:
        bpy.data.node_groups.remove(tree)


def image_size(image) -> tuple[int, int]:
    """Width and height of an image file, multilayer ones included (Blender reports (0, 0) until it is displayed)."""
    if image.size[0]:
        return tuple(image.size)
    import io

    import OpenEXR

    source = io.BytesIO(image.packed_file.data) if image.packed_file else bpy.path.abspath(image.filepath)
    header = OpenEXR.File(source, header_only=True).header()
    low, high = header["dataWindow"]
    return int(high[0] - low[0] + 1), int(high[1] - low[1] + 1)


def write_stages_image(name: str, graph, result):
    """Every stage of a run (see :mod:`mixmedia.nodes.passes`) into the multilayer image ``name``."""
    from mixmedia.nodes.passes import encode_stages

    return write_layers_image(name, encode_stages(graph, result))


def write_layers_image(name: str, data: bytes):
    """The multilayer EXR ``data`` as the image ``name``, packed into the .blend (no file beside it to lose): a compositor
    Image node showing it has one output per layer. An image of that name is replaced, keeping whatever uses it."""
    with tempfile.TemporaryDirectory(prefix="mixmedia-layers-") as folder:
        path = os.path.join(folder, f"{bpy.path.clean_name(name)}.exr")
        with open(path, "wb") as handle:
            handle.write(data)
        image = bpy.data.images.load(path, check_existing=False)
        image.pack()
    old = bpy.data.images.get(name)
    if old is not None and old != image:
        old.user_remap(image)
        bpy.data.images.remove(old)
    image.name = name
    return image
