"""Render a photo with a tree of a .blend file, headless, exactly as ``mixmedia render`` does with the exported preset::

    python -m mixmedia.addon.render FILE.blend -i photo.jpg -o out.png [--tree NAME]

The tree becomes a preset and goes through the ``mixmedia render`` command itself, so the pixels
are the same and the output is written atomically, never over the input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mixmedia.engine.errors import MixmediaError
from mixmedia.nodes import cli


def render_tree(tree, input_path: str, output_path: str) -> Path:
    """Render ``input_path`` with ``tree`` into ``output_path``; raises MixmediaError on bad input."""
    from .convert import tree_to_graph
    from .evaluate import absolute_paths, painted_images

    graph, _ = tree_to_graph(tree)
    graph.validate()
    absolute_paths(graph)
    return cli.render_file(graph, input_path, output_path, images=painted_images(tree))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mixmedia.addon.render", description=__doc__.split("\n\n")[0])
    parser.add_argument("blend", help=".blend file with a Mixed Media node tree")
    parser.add_argument("-i", "--input", required=True, help="photo to render")
    parser.add_argument("-o", "--output", required=True, help="image file to write (never the input)")
    parser.add_argument("--tree", default="", help="tree to use when the file has several")
    args = parser.parse_args(argv)
    import bpy

    from mixmedia import addon
    from mixmedia.addon.operators import find_tree

    addon.register()
    try:
        if not Path(args.blend).is_file():
            raise MixmediaError(f"{args.blend}: no such .blend file")
        bpy.ops.wm.open_mainfile(filepath=str(Path(args.blend).resolve()))
        render_tree(find_tree(bpy.context, args.tree), args.input, args.output)
    except MixmediaError as error:
        print(f"mixmedia: error: {error}", file=sys.stderr)
        return 2
    finally:
        addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main())
