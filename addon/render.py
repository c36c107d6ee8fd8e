"""Render a photo with a tree of a .blend file, headless, exactly as ``mixmedia render`` does with the exported preset::

    python -m mixmedia.addon.render FILE.blend -i photo.jpg -o out.png [--tree NAME]

The tree becomes a preset and goes through the ``mixmedia render`` command itself, so the pixels
are the same and the output is written atomically, never over the input.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from mixmedia.nodes import cli
from mixmedia.nodes.host_api import MixmediaError


def render_tree(tree, input_path: str, output_path: str) -> Path:
    """Render ``input_path`` with ``tree`` into ``output_path``; raises MixmediaError on bad input."""
    from .binding import absolute_paths, painted_images
    from .convert import tree_to_graph

    graph, _ = tree_to_graph(tree)
    graph.validate()
    absolute_paths(graph)
    return cli.render_file(graph, input_path, output_path, images=painted_images(tree))


#: How a .blend file starts: plain, or compressed with zstd (Blender 3.0+) or gzip (before).
BLEND_MAGICS = (b"BLENDER", b"\x28\xb5\x2f\xfd", b"\x1f\x8b")


def open_blend(path: str) -> None:
    """Open a .blend file; a missing, empty or unreadable one is a MixmediaError naming it."""
    import bpy

    blend = Path(path)
    if blend.is_dir():
        raise MixmediaError(f"{path}: is a folder, not a .blend file")
    if not blend.is_file():
        raise MixmediaError(f"{path}: no such .blend file")
    with blend.open("rb") as handle:
        start = handle.read(7)
    if not start:
        raise MixmediaError(f"{path}: the file is empty (0 bytes)")
    if not start.startswith(BLEND_MAGICS):
        raise MixmediaError(f"{path}: not a .blend file")
    with blender_messages() as said:
        try:
            bpy.ops.wm.open_mainfile(filepath=str(blend.resolve()))
            return
        except RuntimeError:  # Blender: "Error: … File format is not supported …", a file cut short, …
            pass
    reason = said[0].strip().splitlines()[-1].rsplit(": ", 1)[-1] if said[0].strip() else "Blender could not open it"
    raise MixmediaError(f"{path}: not a readable .blend file ({reason})")


@contextmanager
def blender_messages():
    """What Blender prints on standard output and error while the block runs, kept off the terminal; the
    context value is a list that holds the text once the block has run."""
    collected: list[str] = []
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile() as capture:
        saved = [os.dup(1), os.dup(2)]
        os.dup2(capture.fileno(), 1)
        os.dup2(capture.fileno(), 2)
        try:
            yield collected
        finally:
            for fd, copy in zip((1, 2), saved):
                os.dup2(copy, fd)
                os.close(copy)
            capture.seek(0)
            collected.append(capture.read().decode("utf-8", "replace"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mixmedia.addon.render", description=__doc__.split("\n\n")[0])
    parser.add_argument("blend", help=".blend file with a Mixed Media node tree")
    parser.add_argument("-i", "--input", required=True, help="photo to render")
    parser.add_argument("-o", "--output", required=True, help="image file to write (never the input)")
    parser.add_argument("--tree", default="", help="tree to use when the file has several")
    args = parser.parse_args(argv)
    import bpy

    from mixmedia import addon
    from mixmedia.addon.binding import find_tree

    addon.register()
    try:
        open_blend(args.blend)
        render_tree(find_tree(bpy.context, args.tree), args.input, args.output)
    except MixmediaError as error:
        print(f"mixmedia: error: {error}", file=sys.stderr)
        return 2
    finally:
        # Blender 4.2's bpy module crashes at exit if a tree of an unregistered type is still loaded.
        bpy.ops.wm.read_factory_settings(use_empty=True)
        addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main())
