"""Build the example .blend files: one Mixed Media tree each, no images packed (the render binds the photo).

    python blend_examples/build.py [--output-dir blend_examples]

Run it with the oldest supported Blender's bpy (4.2 LTS: ``pip install bpy==4.2.0 numpy==1.26.4``, or the bpy-4.2.0 cell
of tests/blender_matrix.py): a .blend opens in the Blender that wrote it and every later one, never in an earlier one.
portrait.blend and auto.blend hold the bundled presets of those names. Then, e.g.,
``python -m mixmedia.addon.render blend_examples/landscape.blend -i photo.jpg -o out.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import bpy

from mixmedia import addon, nodes
from mixmedia.addon.convert import new_tree

#: name -> (filters low → high detail, colour from the filters (1) or the photo (0), description)
EXAMPLES = {
    "still_life": (("oil", "watercolor", "pencil"), 0.5,
                   "The paper's still life: oil paint on the smooth ground, watercolour in between, coloured pencil on the detail."),
    "landscape": (("watercolor", "impressionist", "oil", "ink_outlines"), 0.6,
                  "Landscape in four levels: a watercolour sky, impressionist dabs, oil paint, inked detail."),
}

#: The bundled presets that are examples as they are.
PRESETS = ("portrait", "auto")


def build(folder: Path) -> list[Path]:
    graphs = {name: nodes.standard_graph(filters, alpha=alpha, name=name, description=text)
              for name, (filters, alpha, text) in EXAMPLES.items()}
    graphs.update({name: nodes.load_preset(name) for name in PRESETS})
    written = []
    for name, graph in graphs.items():
        bpy.ops.wm.read_factory_settings(use_empty=True)
        tree = new_tree(graph, name)
        if name in EXAMPLES:  # the sidebar's Levels and Filters shows what the tree was built from
            filters = EXAMPLES[name][0]
            tree.levels = len(filters)
            for k, filter_name in enumerate(filters):
                setattr(tree, f"filter_{k}", filter_name)
        path = folder / f"{name}.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(path.resolve()), compress=True)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--output-dir", type=Path, default=Path(__file__).resolve().parent)
    args = parser.parse_args(argv)
    addon.register()
    try:
        for path in build(args.output_dir):
            print(f"{path}  ({path.stat().st_size / 1e3:.0f} kB)")
    finally:
        bpy.ops.wm.read_factory_settings(use_empty=True)  # bpy 4.2 crashes at exit with a tree of an unregistered type loaded
        addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main())
