"""Render a photo with a tree of a .blend file, headless, exactly as ``mixmedia render`` does with the exported preset::

    python -m mixmedia.addon.render FILE.blend -i photo.jpg -o out.png [--tree NAME]
    python -m mixmedia.addon.render FILE.blend -i 'shots/*.jpg' -o renders/ --chunk 3/8    # a farm's task
    python -m mixmedia.addon.render FILE.blend -i frames/ -o out.mp4 --sequence --frame-range 10 20  # a shot, coherent

The tree becomes a preset and goes through the ``mixmedia render`` command itself, so the pixels
are the same and the output is written atomically, never over the input. ``--chunk K/N`` renders
the K-th of N runs of the photos (folders and patterns expanded here, in name order: a farm's task
gets no shell), skipping those already rendered from the same photo and tree, so a task run again
goes on where it stopped. In a Blender binary the same chunk is :func:`farm_chunk`::

    blender -b FILE.blend --python-exit-code 1 --python-expr "import mixmedia.addon.render as r; r.farm_chunk('shots/*.jpg', 'renders', '3/8')"
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from mixmedia.nodes.apps import batch, cli, rendering, sequence
from mixmedia.nodes.host_api import MixmediaError, machine


def render_tree(tree, input_path: str, output_path: str) -> Path:
    """Render ``input_path`` with ``tree`` into ``output_path``; raises MixmediaError on bad input."""
    from .binding import checked_graph

    graph, images = checked_graph(tree)
    return rendering.render_file(graph, input_path, output_path, images=images)


def render_tree_sequence(tree, inputs: list[str], output: str, frame_range: tuple[int, int] | None = None,
                         extension: str = "png", resume: bool = False, skipped: list | None = None) -> list[Path]:
    """Render frames ``frame_range`` (first, last; from 1) of ``inputs`` (image files in name order, or a video) with
    ``tree`` into ``output`` (a folder or a video), coherent as ``mixmedia render --sequence`` (``resume`` and
    ``skipped`` as there); the files written. Raises MixmediaError on bad input, with nothing written (but, with
    ``resume``, the frames done before the error)."""
    from .binding import checked_graph

    graph, images = checked_graph(tree)
    return sequence.render_sequence(graph, inputs, output, frame_range=frame_range, extension=extension, images=images,
                                    resume=resume, skipped=skipped)


def render_chunk(photos, output_dir: str, chunk: str = "1/1", tree: str = "", extension: str = "png") -> batch.BatchResult:
    """Render chunk ``K/N`` of ``photos`` (paths, folders, patterns) into ``output_dir`` with a tree of the open file,
    each photo's output and error line printed as it finishes; photos already rendered the same way are skipped."""
    import bpy

    from .binding import checked_graph, find_tree

    chosen = batch.chunk_of(batch.photo_paths(photos), chunk)
    graph, images = checked_graph(find_tree(bpy.context, tree))
    return batch.render_batch(graph, chosen, output_dir, extension=extension, resume=True, images=images,
                              report=cli.print_photo)


def farm_chunk(photos, output_dir: str, chunk: str, tree: str = "", extension: str = "png") -> None:
    """What a farm task's ``blender -b FILE.blend --python-expr`` runs: :func:`render_chunk`, then exit status 1 (with
    one line saying how many) if a photo failed, 2 for a bad chunk, folder or tree."""
    try:
        result = render_chunk(photos, output_dir, chunk, tree, extension)
    except MixmediaError as error:
        print(f"mixmedia: error: {error}", file=sys.stderr)
        sys.exit(2)
    if result.failed:
        print(f"mixmedia: {len(result.failed)} of {len(result.results)} photos of chunk {chunk} failed", file=sys.stderr)
        sys.exit(1)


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
    parser.add_argument("-i", "--input", required=True, nargs="+",
                        help="photo to render; for a batch, photos, folders and quoted patterns ('shots/*.jpg')")
    parser.add_argument("-o", "--output", required=True, help="image file to write (never the input), or a batch's folder")
    parser.add_argument("--tree", default="", help="tree to use when the file has several")
    parser.add_argument("--chunk", metavar="K/N", help="render only the K-th of N runs of the photos (a farm's task), into "
                                                       "the folder -o, skipping those already rendered the same way")
    parser.add_argument("--format", choices=("png", "jpg", "tif"), default="png", help="file type of a batch's images")
    parser.add_argument("--sequence", action="store_true", help="the inputs are the frames of one shot (or a video in or "
                                                                "out): rendered in order, coherent in time")
    parser.add_argument("--frame-range", type=int, nargs=2, metavar=("FIRST", "LAST"),
                        help="render only these frames of the sequence (from 1, both included)")
    parser.add_argument("--resume", action="store_true", help="a sequence into a folder: each frame written as it is done, "
                                                              "and the opening frames already rendered the same way skipped")
    args = parser.parse_args(argv)
    shot = sequence.wants_sequence(args) or args.frame_range is not None
    if args.resume and not shot:
        parser.error("--resume is for a sequence (--sequence); a batch into a folder always skips what it has rendered")
    one_photo = args.chunk is None and len(args.input) == 1 and not Path(args.output).is_dir() and not shot
    try:
        with machine.on_termination(cli.terminate):
            return render_in_blender(args, shot, one_photo)
    except MixmediaError as error:
        print(f"mixmedia: error: {error}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, cli.Terminated, SystemError) as error:
        end_after_a_stop(cli.report_stop(error))


def render_in_blender(args, shot: bool, one_photo: bool) -> int:
    """Blender as a module, loaded with the add-on for the render and left clean after it (a stop included)."""
    import bpy

    from mixmedia import addon

    addon.register()
    try:
        return render_command(args, shot, one_photo)
    finally:
        # Blender 4.2's bpy module crashes at exit if a tree of an unregistered type is still loaded.
        bpy.ops.wm.read_factory_settings(use_empty=True)
        addon.unregister()


def render_command(args, shot: bool, one_photo: bool) -> int:
    """The render ``main`` was asked for, in the open Blender: 0 done, 1 if photos of a batch failed."""
    import bpy

    from mixmedia.addon.binding import find_tree

    if args.chunk:
        batch.parse_chunk(args.chunk)
    open_blend(args.blend)
    if shot:
        skipped = []
        written = render_tree_sequence(find_tree(bpy.context, args.tree), args.input, args.output,
                                       tuple(args.frame_range) if args.frame_range else None, args.format,
                                       args.resume, skipped)
        sequence.report(args.output, written, skipped)
    elif one_photo:
        render_tree(find_tree(bpy.context, args.tree), args.input[0], args.output)
    else:
        failed = render_chunk(args.input, args.output, args.chunk or "1/1", args.tree, args.format).failed
        if failed:
            print(f"mixmedia: {len(failed)} photos failed", file=sys.stderr)
            return 1
    return 0


def end_after_a_stop(status: int) -> None:
    """End the process now with ``status``: a stopped render has cleaned up after itself, and Python's exit would join
    the threads of the Blender module, which can hang once a stop has landed in it (a farm's job would never end)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


if __name__ == "__main__":
    sys.exit(main())
