"""Moving pictures in real Blender (the bpy module): the Image node on an image sequence or a movie, frame by frame, and a
scene's rendered animation painted frame by frame, coherent in time.

The pictures are skimage's coffee and astronaut (real photos), shifted from frame to frame; the animation is a
Cycles render of a camera panning over a plane textured with the astronaut.
"""

from __future__ import annotations

import inspect
import sys
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from mixmedia import engine, nodes
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.io.images import Picture
from mixmedia.engine.temporal import warping_error
from tests.test_blender_binary import blender  # noqa: F401  (the fixture: a Blender binary with the extension installed)

FILTERS = ["watercolor", "oil"]
#: A shot of the scene's render: frames and size (a tiny scene).
FRAMES, SIZE = 3, (64, 48)


@pytest.fixture
def blank(bpy):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy


def shifted_coffee(number: int) -> np.ndarray:
    """skimage's coffee, 96×64, moved 3 px right and 1 px down per frame number."""
    from skimage import data

    photo = cv2.resize(data.coffee(), (120, 80), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    return np.ascontiguousarray(photo[8 - number % 8:72 - number % 8, 12 - 3 * (number % 4):108 - 3 * (number % 4)])


@pytest.fixture(scope="module")
def sequence_folder(tmp_path_factory):
    """Frames shot_003.png … shot_007.png (a sequence numbered from 3, as a render of frames 3–7 names them)."""
    folder = tmp_path_factory.mktemp("sequence")
    for number in range(3, 8):
        engine.write(folder / f"shot_{number:03d}.png", Picture(shifted_coffee(number)))
    return folder


def image_tree(bpy, image):
    from mixmedia.addon.convert import new_tree

    tree = new_tree(nodes.standard_graph(FILTERS), "painting")
    tree.nodes["photo"].blender_image = image
    return tree


def headless(tree, rgb):
    from mixmedia.addon.convert import tree_to_graph

    return nodes.Executor().run(nodes.loads(tree_to_graph(tree)[0].to_json()), rgb).output


def test_the_image_user_rule_picks_pictures_as_blender_does():
    """Blender's BKE_image_user_frame_get: counted from Start Frame, held at the ends (or cycled), then offset."""
    from mixmedia.addon.binding import image_frame

    def picture(scene_frame, frames=5, start=1, offset=2, cyclic=False):
        node = SimpleNamespace(frame_duration=frames, frame_start=start, frame_offset=offset, use_cyclic=cyclic)
        return image_frame(node, scene_frame)

    assert [picture(f) for f in (-3, 0, 1, 2, 5, 6, 9)] == [2, 2, 3, 4, 7, 7, 7]
    assert [picture(f, cyclic=True) for f in (-3, 0, 1, 5, 6, 11)] == [4, 7, 3, 7, 3, 3]
    assert [picture(f, start=3) for f in (1, 3, 4, 7, 8)] == [2, 3, 4, 7, 7]
    assert picture(4, frames=0) == 0


def test_an_image_sequence_node_evaluates_the_frame_of_the_scene(blank, sequence_folder):
    from mixmedia.addon.binding import bind
    from mixmedia.addon.bridge import read_image

    image = blank.data.images.load(str(sequence_folder / "shot_003.png"))
    image.source = "SEQUENCE"
    tree = image_tree(blank, image)
    node = tree.nodes["photo"]
    assert (node.frame_duration, node.frame_start, node.frame_offset) == (5, 1, 2)  # as Blender's Open Image numbers it
    outputs = {}
    for scene_frame in (1, 3, 5):
        blank.context.scene.frame_set(scene_frame)
        frame = engine.read(sequence_folder / f"shot_{scene_frame + 2:03d}.png").rgb
        assert np.array_equal(bind(tree).photo, frame)
        assert blank.ops.mixmedia.evaluate_tree(tree=tree.name) == {"FINISHED"}
        outputs[scene_frame] = read_image(blank.data.images["Mixed Media"], "test")
        np.testing.assert_allclose(outputs[scene_frame], headless(tree, frame), atol=1e-5)
    assert not np.allclose(outputs[1], outputs[3], atol=0.01)  # the evaluation followed the frame
    node.use_cyclic = True
    blank.context.scene.frame_set(6)
    assert np.array_equal(bind(tree).photo, engine.read(sequence_folder / "shot_003.png").rgb)


def test_the_frame_fields_and_the_scene_panel_draw_only_what_exists(blank, sequence_folder):
    from tests.test_addon import CheckingLayout

    from mixmedia.addon import panels

    image = blank.data.images.load(str(sequence_folder / "shot_003.png"))
    tree = image_tree(blank, image)
    context = SimpleNamespace(region=SimpleNamespace(width=300), scene=blank.context.scene)
    still = CheckingLayout(blank)
    tree.nodes["photo"].draw_buttons_ext(context, still)
    image.source = "SEQUENCE"
    moving = CheckingLayout(blank)
    tree.nodes["photo"].draw_buttons_ext(context, moving)
    frame_fields = ["frame_duration", "frame_start", "frame_offset", "use_cyclic", "use_auto_refresh"]
    assert [name for name in moving.drawn if name not in still.drawn] == frame_fields  # for a sequence or movie only
    layout = CheckingLayout(blank)
    for panel in panels.SCENE_CLASSES:
        panel.draw_header(SimpleNamespace(layout=layout), context)
        panel.draw(SimpleNamespace(layout=layout), context)
    assert layout.drawn == ["use_painting", "tree", "placement", "suffix", "coherent"]


def test_a_frame_change_evaluates_again_a_tree_playing_a_sequence_with_auto_refresh(blank, sequence_folder):
    from mixmedia.addon import auto_update

    image = blank.data.images.load(str(sequence_folder / "shot_003.png"))
    image.source = "SEQUENCE"
    tree = image_tree(blank, image)
    tree.auto_update = True
    auto_update.flush_pending()  # the edits' own evaluation
    blank.context.scene.frame_set(2)
    assert auto_update.pending() == {"painting"}
    tree.nodes["photo"].use_auto_refresh = False
    auto_update.flush_pending()
    blank.context.scene.frame_set(3)
    assert auto_update.pending() == frozenset()


def test_a_missing_frame_of_a_sequence_is_refused_naming_the_node_and_the_file(blank, sequence_folder):
    from mixmedia.addon.binding import bind

    image = blank.data.images.load(str(sequence_folder / "shot_003.png"))
    image.source = "SEQUENCE"
    tree = image_tree(blank, image)
    tree.nodes["photo"].frame_offset = 4
    blank.context.scene.frame_set(4)
    with pytest.raises(MixmediaError, match=r"node 'photo' \(Image\): sequence 'shot_003.png' has no frame 8 \(no file .*shot_008.png\)"):
        bind(tree)
    with pytest.raises(RuntimeError, match="shot_008.png"):
        blank.ops.mixmedia.evaluate_tree(tree=tree.name)
    assert "Mixed Media" not in blank.data.images


def test_a_movie_node_evaluates_the_frame_of_the_scene_held_at_its_ends(blank, tmp_path):
    from mixmedia.addon.binding import bind
    from mixmedia.engine.io.video import VideoReader

    sys.path.insert(0, str(Path(__file__).parent))  # the tests' own video helpers (pytest imports with importlib)
    from video_clips import write_clip

    movie = tmp_path / "clip.mp4"
    write_clip(movie, [shifted_coffee(number) for number in range(5)], rate=24)
    decoded = list(VideoReader(movie))  # frame by frame from the first, as `mixmedia render clip.mp4` reads it
    tree = image_tree(blank, blank.data.images.load(str(movie)))
    assert (tree.nodes["photo"].frame_duration, tree.nodes["photo"].frame_offset) == (5, 0)
    for scene_frame, picture in ((1, 1), (4, 4), (9, 5)):
        blank.context.scene.frame_set(scene_frame)
        assert np.array_equal(bind(tree).photo, decoded[picture - 1])


@pytest.fixture(scope="module")
def texture(tmp_path_factory):
    from skimage import data

    return engine.write(tmp_path_factory.mktemp("texture") / "astronaut.png", Picture(data.astronaut().astype(np.float32) / 255))


def test_frame_files_carry_the_sequence_only_from_the_frame_before(tmp_path, sequence_folder):
    """Frames painted one file at a time, in order, are render_sequence's; a frame that does not follow starts afresh."""
    from mixmedia.nodes.apps.sequence import FrameFiles, render_sequence

    graph = nodes.standard_graph(FILTERS)
    sources = [sequence_folder / f"shot_{n:03d}.png" for n in range(3, 8)]
    render_sequence(graph, [str(p) for p in sources[:3]], tmp_path / "together")
    render_sequence(graph, [str(sources[4])], tmp_path / "alone")
    frames = FrameFiles(graph)
    for number, source in zip((3, 4, 5, 7), sources[:3] + sources[4:]):
        frames.render(number, source, tmp_path / source.name)
    for source in sources[:3]:
        assert np.array_equal(cv2.imread(str(tmp_path / source.name)), cv2.imread(str(tmp_path / "together" / source.name)))
    assert np.array_equal(cv2.imread(str(tmp_path / sources[4].name)), cv2.imread(str(tmp_path / "alone" / sources[4].name)))


def panning_scene(bpy, tmp_path, tree, texture):
    """A Cycles render (on the CPU: it needs no GPU) of a camera panning over a plane that shines ``texture``: 3 frames
    of 64×48, written as PNG files ``render/shot_0001.png`` …; the scene's painting set to ``tree``. Also run in a
    Blender binary."""
    bpy.ops.mesh.primitive_plane_add(size=4)
    material = bpy.data.materials.new("astronaut")
    if bpy.app.version < (5, 0, 0):
        material.use_nodes = True
    shader = material.node_tree
    image_node, emission = shader.nodes.new("ShaderNodeTexImage"), shader.nodes.new("ShaderNodeEmission")
    image_node.image = bpy.data.images.load(str(texture))
    shader.links.new(image_node.outputs["Color"], emission.inputs["Color"])
    shader.links.new(emission.outputs["Emission"], next(n for n in shader.nodes if n.type == "OUTPUT_MATERIAL").inputs["Surface"])
    bpy.context.object.data.materials.append(material)
    bpy.ops.object.camera_add(location=(-0.6, 0, 3))
    camera = bpy.context.object
    camera.data.type, camera.data.ortho_scale = "ORTHO", 2.0
    scene = bpy.context.scene
    scene.camera = camera
    bpy.context.preferences.edit.keyframe_new_interpolation_type = "LINEAR"
    for frame, x in ((1, -0.6), (FRAMES, -0.4)):
        camera.location.x = x
        camera.keyframe_insert("location", frame=frame)
    scene.render.engine = "CYCLES"
    scene.cycles.device, scene.cycles.samples, scene.cycles.use_denoising = "CPU", 16, False
    scene.view_settings.view_transform = "Standard"
    scene.render.resolution_x, scene.render.resolution_y = SIZE
    scene.render.resolution_percentage = 100
    scene.frame_start, scene.frame_end = 1, FRAMES
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(tmp_path / "render" / "shot_")
    scene.mixmedia_render.tree = tree
    return scene


def read_frames(paths):
    return [engine.read(p).rgb for p in paths]


def test_a_rendered_animation_is_painted_frame_by_frame_coherent_as_render_sequence_paints_it(blank, tmp_path, texture):
    from mixmedia.addon.binding import checked_graph
    from mixmedia.addon.convert import new_tree
    from mixmedia.nodes.apps.sequence import render_sequence

    tree = new_tree(nodes.standard_graph(FILTERS), "painting")
    scene = panning_scene(blank, tmp_path, tree, texture)
    scene.mixmedia_render.use_painting = True
    blank.ops.render.render(animation=True)
    render = tmp_path / "render"
    plain = [render / f"shot_{n:04d}.png" for n in range(1, FRAMES + 1)]
    coherent = [render / f"shot_{n:04d}_mixmedia.png" for n in range(1, FRAMES + 1)]
    assert sorted(render.iterdir()) == sorted(plain + coherent)
    inputs = read_frames(plain)
    assert not np.allclose(inputs[0], inputs[-1], atol=0.05)  # the camera moved

    # Frame by frame in the render job, exactly as render_sequence paints the rendered frames in one go.
    render_sequence(checked_graph(tree)[0], [str(p) for p in plain], tmp_path / "library")
    for path, painted in zip(plain, coherent):
        assert np.array_equal(cv2.imread(str(painted)), cv2.imread(str(tmp_path / "library" / path.name)))

    # Painted each frame on its own, into a folder: the coherent painting flickers less (Lai et al.'s E_warp).
    scene.mixmedia_render.coherent, scene.mixmedia_render.placement = False, "FOLDER"
    scene.mixmedia_render.directory = str(tmp_path / "per-frame")
    blank.ops.render.render(animation=True)
    per_frame = [tmp_path / "per-frame" / p.name for p in plain]
    assert sorted((tmp_path / "per-frame").iterdir()) == per_frame
    for path, painted in zip(per_frame, coherent[1:]):
        assert not np.array_equal(cv2.imread(str(path)), cv2.imread(str(painted)))
    coherent_error = warping_error(read_frames(coherent), inputs)
    per_frame_error = warping_error(read_frames(per_frame), inputs)
    print(f"E_warp: input {warping_error(inputs, inputs):.5f}, per frame {per_frame_error:.5f}, coherent {coherent_error:.5f}")
    assert coherent_error < per_frame_error

    # Instead of the render: the same coherent painting, over the rendered frames.
    scene.mixmedia_render.coherent, scene.mixmedia_render.placement = True, "REPLACE"
    scene.render.filepath = str(tmp_path / "replaced" / "shot_")
    blank.ops.render.render(animation=True)
    assert sorted(p.name for p in (tmp_path / "replaced").iterdir()) == [p.name for p in plain]
    for path, painted in zip(plain, coherent):
        assert np.array_equal(cv2.imread(str(tmp_path / "replaced" / path.name)), cv2.imread(str(painted)))

    # Off: the plain render only.
    scene.mixmedia_render.use_painting = False
    scene.render.filepath = str(tmp_path / "off" / "shot_")
    blank.ops.render.render(animation=True)
    assert sorted(p.name for p in (tmp_path / "off").iterdir()) == [p.name for p in plain]


def test_painting_settings_that_cannot_paint_are_refused_in_one_line_with_no_frame_painted(blank, tmp_path, capsys, texture):
    from mixmedia.addon.convert import new_tree

    scene = panning_scene(blank, tmp_path, None, texture)
    scene.mixmedia_render.use_painting = True
    scene.frame_end = 1
    refusals = {"choose the tree that paints the rendered frames": {},
                "the render writes OPEN_EXR files; a tree paints PNG, JPEG, TIFF frames": {"tree": True, "file_format": "OPEN_EXR"},
                "choose the folder of the painted frames": {"tree": True, "placement": "FOLDER"},
                "'fuse1'": {"tree": "broken"}}
    for number, (message, change) in enumerate(refusals.items()):
        tree = new_tree(nodes.standard_graph(FILTERS), "painting") if change.get("tree") else None
        if change.get("tree") == "broken":
            tree.links.remove(next(link for link in tree.links if link.to_node.name == "fuse1"))
        scene.mixmedia_render.tree = tree
        scene.mixmedia_render.placement = change.get("placement", "SUFFIX")
        scene.render.image_settings.file_format = change.get("file_format", "PNG")
        scene.render.filepath = str(tmp_path / f"refused{number}" / "shot_")
        capsys.readouterr()
        blank.ops.render.render(animation=True)
        lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("mixmedia")]
        assert len(lines) == 1 and lines[0].startswith("mixmedia: error: ") and message in lines[0], lines
        assert [p.stem for p in (tmp_path / f"refused{number}").iterdir()] == ["shot_0001"]  # the plain render alone


def test_blender_b_a_paints_the_animation_as_mixmedia_render_sequence_does(blender, texture, tmp_path):  # noqa: F811 (the fixture imported above)
    """A real Blender binary: the scene built and saved by the binary itself (a .blend of the bpy module may be newer
    than it), ``blender -b scene.blend -a``, and the painted frames against ``mixmedia render --sequence`` of its plain
    frames with the libraries Blender runs."""
    from tests.test_blender_binary import mixmedia_render, run_blender

    blend, preset = tmp_path / "scene.blend", tmp_path / "painting.json"
    build = "\n".join([
        "import bpy", "from mixmedia import nodes", "from mixmedia.addon.convert import new_tree",
        f"FRAMES, SIZE = {FRAMES!r}, {SIZE!r}", inspect.getsource(panning_scene),
        "for thing in list(bpy.data.objects): bpy.data.objects.remove(thing)",
        f"tree = new_tree(nodes.standard_graph({FILTERS!r}), 'painting')",
        f"panning_scene(bpy, __import__('pathlib').Path({str(tmp_path)!r}), tree, {str(texture)!r}).mixmedia_render.use_painting = True",
        f"bpy.ops.mixmedia.export_preset(filepath={str(preset)!r}, tree='painting')",
        f"bpy.ops.wm.save_as_mainfile(filepath={str(blend)!r})"])
    (tmp_path / "build.py").write_text(build)
    run_blender(blender, "-b", "--python-exit-code", "1", "--python", str(tmp_path / "build.py"))
    done = run_blender(blender, "-b", str(blend), "-a")
    plain = [tmp_path / "render" / f"shot_{n:04d}.png" for n in range(1, FRAMES + 1)]
    painted = [p.with_name(p.stem + "_mixmedia.png") for p in plain]
    assert sorted((tmp_path / "render").iterdir()) == sorted(plain + painted), done.stdout[-2000:]
    mixmedia_render(blender, *map(str, plain), "-o", str(tmp_path / "library"), "--sequence", "--preset", str(preset))
    for path, frame in zip(plain, painted):
        blender_rgb, library_rgb = engine.read(frame).rgb, engine.read(tmp_path / "library" / path.name).rgb
        assert np.abs(blender_rgb - library_rgb).max() <= 1 / 255 + 1e-6
