"""Operators: evaluate, build the standard tree, bake levels, export/import a preset, render a file.

Each operator's work is a plain function raising MixmediaError; the operator reports that
message as an error and returns ``{'CANCELLED'}``, so bad input never crashes Blender.
"""

from __future__ import annotations

from pathlib import Path

import bpy
from bpy_extras.io_utils import ExportHelper, ImportHelper

from mixmedia import nodes
from mixmedia.nodes.apps import gallery
from mixmedia.nodes.host_api import MixmediaError, write_bytes_atomically
from mixmedia.nodes.pictures import level_palette, to_picture
from mixmedia.nodes.sockets import LEVELS

from . import bridge, painting
from .binding import find_tree, tree_photo
from .convert import graph_ids, graph_to_tree, new_tree, place_below, tree_to_graph
from . import state as states
from .evaluate import CANCELLED, evaluate, finish_background, start_background
from .names import IMAGE_INPUT, PAINTED_LEVELS, PARAM_PREFIX, node_idname
from .progress import Progress


class ReportingOperator:
    """``execute`` runs ``self.run(context)``; a MixmediaError (or a file system's refusal) becomes an error report and
    CANCELLED."""

    tree: bpy.props.StringProperty(name="Tree", description="Node tree to use; empty = the one in the node editor")

    def execute(self, context):
        try:
            message = self.run(context)
        except MixmediaError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        except OSError as error:  # what the file system refused that no check foresaw: one line, as the CLI says it
            self.report({"ERROR"}, f"{error.filename}: {error.strerror}" if error.filename else str(error))
            return {"CANCELLED"}
        if message:
            self.report({"INFO"}, message)
        return {"FINISHED"}


class MIXMEDIA_OT_evaluate_tree(ReportingOperator, bpy.types.Operator):
    """Evaluate the Mixed Media tree; only what changed since the last run is computed again. In a window it runs
while the editor stays responsive, its progress in the status bar; Esc cancels"""

    bl_idname = "mixmedia.evaluate_tree"
    bl_label = "Evaluate"

    def run(self, context):
        tree = find_tree(context, self.tree)
        result = evaluate(tree, context)
        return ran_message(tree, result)

    def invoke(self, context, event):
        """From the interface: the run on the worker thread, looked in on by a timer (:meth:`modal`)."""
        if context.window is None:
            return self.execute(context)
        try:
            tree = find_tree(context, self.tree)
            finish_background(tree)
            self._run, self._tree_key = start_background(tree, preview=False), states.key(tree)
        except MixmediaError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self._timer = context.window_manager.event_timer_add(STATUS_INTERVAL, window=context.window)
        context.window_manager.modal_handler_add(self)
        show_status(context, self._run)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._run.cancelled = True
            return {"RUNNING_MODAL"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if self._run.thread.is_alive():
            show_status(context, self._run)
            return {"PASS_THROUGH"}
        context.window_manager.event_timer_remove(self._timer)
        context.workspace.status_text_set(None)
        tree = states.tree_of(self._tree_key)
        finish_background(tree)
        if self._run.cancelled:
            self.report({"WARNING"}, CANCELLED)
            return {"CANCELLED"}
        error = states.state(tree).error if tree is not None else "the tree was deleted"
        if error or self._run.result is None:
            self.report({"ERROR"}, error or "Evaluate failed (see the console)")
            return {"CANCELLED"}
        self.report({"INFO"}, ran_message(tree, self._run.result))
        return {"FINISHED"}


#: Seconds between two looks at the running evaluation.
STATUS_INTERVAL = 0.1


def show_status(context, background) -> None:
    """The running evaluation in the status bar: how far it is, the node running, and how to stop it."""
    node = background.binding.names.get(background.node, background.node)
    doing = "stopping" if background.cancelled else f"{background.fraction:.0%}" + (f", {node}" if node else "")
    context.workspace.status_text_set(f"Mixed Media: evaluating {background.binding.graph.name}: {doing} (Esc cancels)")


def ran_message(tree, result) -> str:
    return f"{tree.name}: {len(result.ran)} of {len(result.results)} nodes ran"


class MIXMEDIA_OT_build(ReportingOperator, bpy.types.Operator):
    """Replace the tree's nodes by the standard graph: one filter per detail level, fused in stages"""

    bl_idname = "mixmedia.build"
    bl_label = "Build"
    bl_options = {"REGISTER", "UNDO"}

    def run(self, context):
        tree = find_tree(context, self.tree)
        return build_levels(tree, [getattr(tree, f"filter_{k}") for k in range(tree.levels)])


def build_levels(tree, names: list[str]) -> str:
    """Rebuild the tree with one filter per level (low detail first); the simple interface then shows them."""
    rebuild(tree, nodes.standard_graph(names))
    tree.mm_chosen_levels = 0
    return f"{tree.name}: built {len(names)} levels: {', '.join(names)}"


def rebuild(tree, graph) -> None:
    """Replace the tree's nodes by ``graph``'s, keeping the photo its Image node showed."""
    photo = next(((n.blender_image, n.mm_path) for n in tree.nodes if getattr(n, "mm_type", "") == IMAGE_INPUT), None)
    graph_to_tree(graph, tree)
    if photo is not None:
        for node in tree.nodes:
            if getattr(node, "mm_type", "") == IMAGE_INPUT:
                node.blender_image, node.mm_path = photo


GALLERY_IMAGE = "MM Design Gallery"


class MIXMEDIA_OT_design_gallery(ReportingOperator, bpy.types.Operator):
    """Render the tree's photo in every look of the design gallery (real preview renders, labelled) into an image"""

    bl_idname = "mixmedia.design_gallery"
    bl_label = "Render Gallery"

    def run(self, context):
        tree = find_tree(context, self.tree)
        photo = tree_photo(tree)
        with Progress(context) as progress:
            sheet = gallery.combo_sheet(photo, progress=progress.update)
        bridge.write_image(GALLERY_IMAGE, sheet)
        return f"{len(gallery.COMBOS)} looks in image {GALLERY_IMAGE!r} (see it in the Image Editor); choose one and Use Look"


class MIXMEDIA_OT_use_look(ReportingOperator, bpy.types.Operator):
    """Build the tree with the chosen look of the design gallery: its filters, low to high detail"""

    bl_idname = "mixmedia.use_look"
    bl_label = "Use Look"
    bl_options = {"REGISTER", "UNDO"}

    def run(self, context):
        tree = find_tree(context, self.tree)
        return build_levels(tree, tree.look.split(","))


class MIXMEDIA_OT_bake_levels(ReportingOperator, bpy.types.Operator):
    """Evaluate, then write the node's level map into an image with one colour per level, to paint on (with the
"Mixed Media Levels" brush and palette); adds a Painted Levels node that reads the painted image back"""

    bl_idname = "mixmedia.bake_levels"
    bl_label = "Bake Levels"
    bl_options = {"REGISTER", "UNDO"}

    node: bpy.props.StringProperty(name="Node", description="Node whose level map is baked; empty = the active node")

    def run(self, context):
        tree = find_tree(context, self.tree)
        node = tree.nodes.get(self.node) if self.node else tree.nodes.active
        outputs = [s for s in nodes.NODE_TYPES[node.mm_type].outputs if s.type == LEVELS] if node and hasattr(node, "mm_type") else []
        if not outputs:
            raise MixmediaError(f"node {self.node or getattr(node, 'name', '')!r}: choose a node with a level-map output")
        result = evaluate(tree, context)
        levels = result.value(graph_ids(tree)[node.name], outputs[0].name)
        image = bridge.write_image(f"{node.name} Levels", to_picture(LEVELS, levels), float_buffer=False)
        painted_node = painted_levels_node(tree, image.name, levels.count)
        place_below(tree, node, painted_node)
        painting.level_palette(level_palette(max(levels.count, int(levels.labels.max()) + 1), levels.face_level))
        painting.level_brush()
        return (f"baked {levels.count} levels into image {image.name!r}; paint it (brush and palette {painting.BRUSH!r}), "
                f"then use node {painted_node.name!r}")


def painted_levels_node(tree, image_name: str, count: int):
    """The tree's Painted Levels node reading ``image_name``, created if there is none."""
    for node in tree.nodes:
        if getattr(node, "mm_type", "") == PAINTED_LEVELS and node.mm_image == image_name:
            return node
    node = tree.nodes.new(node_idname(PAINTED_LEVELS))
    setattr(node, PARAM_PREFIX + "image", image_name)
    setattr(node, PARAM_PREFIX + "count", count)
    return node


class MIXMEDIA_OT_export_preset(ReportingOperator, bpy.types.Operator, ExportHelper):
    """Save the tree as a mixmedia JSON preset (usable with `mixmedia render --preset`)"""

    bl_idname = "mixmedia.export_preset"
    bl_label = "Export Preset"
    filename_ext = ".json"
    filter_glob: bpy.props.StringProperty(default="*.json", options={"HIDDEN"})

    def run(self, context):
        graph, _ = tree_to_graph(find_tree(context, self.tree))
        graph.validate()
        write_bytes_atomically(Path(self.filepath), graph.to_json().encode())
        return f"saved {self.filepath}"


class MIXMEDIA_OT_import_preset(ReportingOperator, bpy.types.Operator, ImportHelper):
    """Load a mixmedia JSON preset as a new Mixed Media tree"""

    bl_idname = "mixmedia.import_preset"
    bl_label = "Import Preset"
    filter_glob: bpy.props.StringProperty(default="*.json", options={"HIDDEN"})

    def run(self, context):
        graph = nodes.load(self.filepath)
        tree = new_tree(graph, graph.name or Path(self.filepath).stem)
        if getattr(context.space_data, "type", "") == "NODE_EDITOR":
            context.space_data.node_tree = tree
        return f"loaded {self.filepath} as tree {tree.name!r}"


class MIXMEDIA_OT_render(ReportingOperator, bpy.types.Operator):
    """Render an image file with the tree and write the result to a file (as `mixmedia render` does)"""

    bl_idname = "mixmedia.render"
    bl_label = "Render File"

    input: bpy.props.StringProperty(name="Input", subtype="FILE_PATH", description="Photo to render")
    output: bpy.props.StringProperty(name="Output", subtype="FILE_PATH", description="Image file to write (never the input)")

    def run(self, context):
        from .render import render_tree

        path = render_tree(find_tree(context, self.tree), bpy.path.abspath(self.input), bpy.path.abspath(self.output))
        return f"wrote {path}"


CLASSES = (MIXMEDIA_OT_evaluate_tree, MIXMEDIA_OT_build, MIXMEDIA_OT_design_gallery, MIXMEDIA_OT_use_look, MIXMEDIA_OT_bake_levels,
           MIXMEDIA_OT_export_preset, MIXMEDIA_OT_import_preset, MIXMEDIA_OT_render)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
