"""Build the example .blend files: one Mixed Media tree each, no images packed (the render binds the photo).

    python blend_examples/build.py [--output-dir blend_examples]

then, e.g., ``python -m mixmedia.addon.render blend_examples/landscape.blend -i photo.jpg -o out.png``.
portrait.blend needs a face node type ("face_mask") and a bundled "portrait" preset; it is skipped,
with a message, while either is missing.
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


def portrait_graph() -> nodes.Graph | None:
    if "face_mask" not in nodes.NODE_TYPES or "portrait" not in nodes.preset_names():
        return None
    return nodes.load_preset("portrait")


def build(folder: Path) -> list[Path]:
    graphs = {name: nodes.standard_graph(filters, alpha=alpha, name=name, description=text)
              for name, (filters, alpha, text) in EXAMPLES.items()}
    portrait = portrait_graph()
    if portrait is None:
        print("portrait.blend skipped: no face_mask node type or no bundled portrait preset yet", file=sys.stderr)
    else:
        graphs["portrait"] = portrait
    written = []
    for name, graph in graphs.items():
        bpy.ops.wm.read_factory_settings(use_empty=True)
        new_tree(graph, name)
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
        addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main())
