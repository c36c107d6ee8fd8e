"""Importing a big preset into Blender: does the cost per node stay flat as the preset grows?

    python bench/import_preset.py [--runs 3] [--sizes 250,1000,2000]

Each preset is the standard pipeline with many Poisson stages (a filter, a level mask and a fuse
per stage), imported with the Import Preset operator. Reference, measured in the same run at the
same size: Blender's own cost, the same nodes, sockets, names and links created through bpy in a
tree type with no Python of its own. Blender updates the whole tree after every node, socket, name
and link it creates, so even that cost grows with the tree; ``per node`` ratios against the
smallest size show the growth, the last column what mixmedia adds on top of Blender.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from timing import markdown_table, median_seconds


def big_graph(stages: int):
    """photo → detail → cluster → close; then ``stages`` × (filter, level mask, Poisson fuse); output: 3 × stages + 6 nodes."""
    from mixmedia.nodes import Graph

    graph = Graph(name=f"stages{stages}")
    graph.add("photo", "image_input", location=(0, 0))
    graph.add("detail", "detail_map", location=(200, 200), image="photo.image")
    graph.add("cluster", "cluster", {"count": 2}, location=(400, 200), detail="detail.detail")
    graph.add("close", "close", location=(600, 200), levels="cluster.levels")
    graph.add("paint0", "filter.oil", location=(400, -100), image="photo.image")
    result = "paint0.image"
    for k in range(1, stages + 1):
        graph.add(f"paint{k}", "filter.pencil", location=(400, -200 * k - 100), image="photo.image")
        graph.add(f"mask{k}", "level_mask", {"level": 1}, location=(800, -200 * k), levels="close.levels")
        graph.add(f"fuse{k}", "poisson_fuse", location=(1000, -200 * k), base=result, source=f"paint{k}.image", mask=f"mask{k}.mask")
        result = f"fuse{k}.image"
    graph.add("output", "output", location=(1400, 0), image=result)
    return graph


def bare_classes():
    """A node tree, node and socket type with no Python behaviour: what Blender alone costs."""
    import bpy

    class BareTree(bpy.types.NodeTree):
        bl_idname, bl_label, bl_icon = "BenchBareTree", "Bare", "NODE"

    class BareSocket(bpy.types.NodeSocket):
        bl_idname, bl_label = "BenchBareSocket", "Bare"

        def draw(self, context, layout, node, text):
            pass

        def draw_color(self, context, node):
            return (1.0, 1.0, 1.0, 1.0)

    class BareNode(bpy.types.Node):
        bl_idname, bl_label = "BenchBareNode", "Bare"

    for cls in (BareTree, BareSocket, BareNode):
        bpy.utils.register_class(cls)


def bare_import(graph) -> None:
    """The graph's nodes (with their sockets), names and links in a bare tree, as plain bpy calls."""
    import bpy

    from mixmedia.nodes import NODE_TYPES

    tree = bpy.data.node_groups.new("bare", "BenchBareTree")
    created = {}
    for node in graph.nodes.values():
        bnode = tree.nodes.new("BenchBareNode")
        bnode.name = node.id
        node_type = NODE_TYPES[node.type]
        for socket in node_type.inputs:
            bnode.inputs.new("BenchBareSocket", socket.name, identifier=socket.name)
        for socket in node_type.outputs:
            bnode.outputs.new("BenchBareSocket", socket.name, identifier=socket.name)
        created[node.id] = bnode
    for node in graph.nodes.values():
        for name, (source, output) in node.inputs.items():
            tree.links.new(created[source].outputs[output], created[node.id].inputs[name])
    bpy.data.node_groups.remove(tree)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--sizes", default="250,1000,2000", help="approximate node counts")
    args = parser.parse_args()
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="mixmedia-bench-"))
    import bpy

    from mixmedia import addon

    addon.register()
    bare_classes()
    folder = Path(tempfile.mkdtemp(prefix="mixmedia-bench-presets-"))
    rows = []
    for size in (int(s) for s in args.sizes.split(",")):
        graph = big_graph(max(1, (size - 6) // 3))
        path = folder / f"{graph.name}.json"
        path.write_text(graph.to_json())

        def imported():
            assert bpy.ops.mixmedia.import_preset(filepath=str(path)) == {"FINISHED"}
            bpy.data.node_groups.remove(bpy.data.node_groups[graph.name])

        count = len(graph.nodes)
        rows.append((count, median_seconds(imported, args.runs), median_seconds(lambda: bare_import(graph), args.runs)))
    first_import, first_bare = rows[0][1] / rows[0][0], rows[0][2] / rows[0][0]
    print(f"median of {args.runs} runs; reference: Blender's own cost (bare bpy calls for the same nodes, sockets, names, links)\n")
    table = []
    for count, seconds, bare in rows:
        per_node, bare_per_node = seconds / count, bare / count
        table.append([count, f"{seconds:.2f}", f"{per_node * 1e3:.2f}", f"{per_node / first_import:.2f}×", f"{bare:.2f}",
                      f"{bare_per_node * 1e3:.2f}", f"{bare_per_node / first_bare:.2f}×", f"{seconds / bare:.2f}×"])
    print(markdown_table(["nodes", "import s", "ms/node", "vs first", "bare bpy s", "ms/node", "vs first", "import ÷ bare"],
                         table))
    addon.unregister()


if __name__ == "__main__":
    main()
