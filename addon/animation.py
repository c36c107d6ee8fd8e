"""Moving pictures in Blender: a tree applied to the frames of a shot, coherent in time.

Besides ``python -m mixmedia.addon.render FILE.blend -i frames/ -o out/ --sequence --frame-range 10 20``
(:func:`.render.render_tree_sequence`), two routes. A scene's "Mixed Media" output settings
(:class:`MixmediaRenderSettings`) paint every frame a render writes (Render Animation, ``blender -b scene.blend -a``)
as it is written: a ``render_write`` handler reads the frame file and paints it with
:class:`mixmedia.nodes.apps.sequence.FrameFiles`, which carries the levels and the painting from each frame to the next in
this process, as ``render_sequence`` does. And an Image node showing a sequence or a movie evaluates the frame of the
scene's current frame (:mod:`.binding`), again on frame changes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import bpy

from mixmedia.nodes.apps import sequence
from mixmedia.nodes.host_api import MixmediaError

from .binding import MOVING_SOURCES, checked_graph
from .names import IMAGE_INPUT, TREE_ID

#: The scene's property that holds its settings.
SETTINGS = "mixmedia_render"
#: Blender's file formats of rendered frames that a tree paints, and their files' suffixes.
PAINTED_FORMATS = {"PNG": ".png", "JPEG": ".jpg", "TIFF": ".tif"}


def _is_mixmedia_tree(settings, tree) -> bool:
    return tree.bl_idname == TREE_ID


class MixmediaRenderSettings(bpy.types.PropertyGroup):
    """A scene's Mixed Media painting of its rendered frames (the Output properties' "Mixed Media" panel)"""

    use_painting: bpy.props.BoolProperty(
        name="Paint Rendered Frames", default=False,
        description="Apply a Mixed Media tree to every frame the render writes to a file (Render Animation, blender -b FILE -a)")
    tree: bpy.props.PointerProperty(
        type=bpy.types.NodeTree, name="Tree", poll=_is_mixmedia_tree,
        description="The Mixed Media tree that paints the frames; the rendered frame is the photo of its Image nodes")
    placement: bpy.props.EnumProperty(
        name="Write", default="SUFFIX",
        items=[("SUFFIX", "Next to the Render", "Beside each rendered frame, its name followed by the suffix"),
               ("FOLDER", "Into a Folder", "Into the folder, with the rendered frames' names"),
               ("REPLACE", "Instead of the Render", "Over each rendered frame, once it is read")],
        description="Where the painted frames go")
    suffix: bpy.props.StringProperty(name="Suffix", default="_mixmedia",
                                     description="What the painted frame's name adds to the rendered frame's (Next to the Render)")
    directory: bpy.props.StringProperty(name="Folder", subtype="DIR_PATH",
                                        description="Folder of the painted frames (Into a Folder; made if missing)")
    coherent: bpy.props.BoolProperty(
        name="Coherent", default=True,
        description="Carry the levels and the painting from frame to frame along the optical flow, so marks move with "
                    "the scene instead of flickering (off: each frame painted on its own, as a still)")


#: scene name -> what its running render job paints its frames with (None: the job's settings were refused)
_jobs: dict[str, FramePainter | None] = {}


class FramePainter:
    """What one render job paints its frames with: the tree's graph and the scene's settings, read once when the job
    starts, and the sequence's state (:class:`~mixmedia.nodes.apps.sequence.FrameFiles`) carried from frame to frame."""

    def __init__(self, scene):
        settings = getattr(scene, SETTINGS)
        where = f"scene {scene.name!r} (Output properties > Mixed Media)"
        if settings.tree is None:
            raise MixmediaError(f"{where}: choose the tree that paints the rendered frames")
        file_format = scene.render.image_settings.file_format
        if file_format not in PAINTED_FORMATS:
            raise MixmediaError(f"{where}: the render writes {file_format} files; a tree paints "
                                f"{', '.join(PAINTED_FORMATS)} frames")
        if settings.placement == "FOLDER" and not settings.directory:
            raise MixmediaError(f"{where}: choose the folder of the painted frames")
        if settings.placement == "SUFFIX" and not settings.suffix:
            raise MixmediaError(f"{where}: a painted frame next to the render needs a suffix (else it would replace it)")
        try:
            graph, images = checked_graph(settings.tree)
        except MixmediaError as error:
            raise MixmediaError(f"tree {settings.tree.name!r}: {error}") from None
        for node in graph.nodes.values():
            if node.type == IMAGE_INPUT:
                node.params.pop("path", None)  # the rendered frame is the photo
        self.placement, self.suffix = settings.placement, settings.suffix
        self.directory = Path(bpy.path.abspath(settings.directory)) if settings.directory else None
        self.frames = sequence.FrameFiles(graph, sequence.COHERENT if settings.coherent else sequence.NO_COHERENCE,
                                          images, scene.frame_step)

    def target(self, rendered: Path) -> Path:
        """Where the painting of the rendered frame file ``rendered`` goes."""
        if self.placement == "REPLACE":
            return rendered
        if self.placement == "FOLDER":
            self.directory.mkdir(parents=True, exist_ok=True)
            return self.directory / rendered.name
        return rendered.with_name(rendered.stem + self.suffix + rendered.suffix)

    def paint(self, scene) -> Path:
        """Paint the frame the render of ``scene`` has just written."""
        rendered = Path(scene.render.frame_path(frame=scene.frame_current))
        return self.frames.render(scene.frame_current, rendered, self.target(rendered))


def refuse(scene, error: MixmediaError) -> None:
    """A render job whose frames cannot be painted: one line on the console, and no frame of it painted."""
    print(f"mixmedia: error: {error}", file=sys.stderr)
    _jobs[scene.name] = None


@bpy.app.handlers.persistent
def on_render_init(scene, *_):
    """A render job starts: its painter, from the scene's settings read now, or its refusal (nothing is painted)."""
    _jobs.pop(scene.name, None)
    if getattr(scene, SETTINGS).use_painting:
        try:
            _jobs[scene.name] = FramePainter(scene)
        except MixmediaError as error:
            refuse(scene, error)


@bpy.app.handlers.persistent
def on_render_write(scene, *_):
    """A frame file written: painted, in order, by its job's painter."""
    painter = _jobs.get(scene.name)
    if painter is None:
        return
    try:
        written = painter.paint(scene)
    except MixmediaError as error:
        refuse(scene, error)
        return
    print(f"mixmedia: painted frame {scene.frame_current}: {written}")


@bpy.app.handlers.persistent
def on_render_end(scene, *_):
    _jobs.pop(scene.name, None)


@bpy.app.handlers.persistent
def on_frame_change(scene, *_):
    """A frame change evaluates again (with Auto Update) the trees whose Image node plays a sequence or a movie with
    Auto Refresh on, as Blender refreshes its own image users."""
    from .auto_update import request_update

    for tree in bpy.data.node_groups:
        if tree.bl_idname == TREE_ID and tree.auto_update and any(
                getattr(node, "mm_type", "") == IMAGE_INPUT and node.use_auto_refresh
                and getattr(node.blender_image, "source", "") in MOVING_SOURCES for node in tree.nodes):
            request_update(tree)


HANDLERS = {"render_init": on_render_init, "render_write": on_render_write, "render_complete": on_render_end,
            "render_cancel": on_render_end, "frame_change_post": on_frame_change}


def register() -> None:
    bpy.utils.register_class(MixmediaRenderSettings)
    setattr(bpy.types.Scene, SETTINGS, bpy.props.PointerProperty(type=MixmediaRenderSettings))
    for event, handler in HANDLERS.items():
        getattr(bpy.app.handlers, event).append(handler)


def unregister() -> None:
    for event, handler in HANDLERS.items():
        handlers = getattr(bpy.app.handlers, event)
        if handler in handlers:
            handlers.remove(handler)
    delattr(bpy.types.Scene, SETTINGS)
    bpy.utils.unregister_class(MixmediaRenderSettings)
    _jobs.clear()
