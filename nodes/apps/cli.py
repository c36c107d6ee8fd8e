"""The ``mixmedia`` command line: render, presets, nodes, filters, filter, demo.

Every help text about nodes, filters and parameters is generated from their declarations.
A user error prints one line, ``mixmedia: error: …``, and exits with status 2; no output file is
left behind (outputs are written atomically, and only once the whole render has succeeded).
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from ...engine.errors import MixmediaError
from ...engine.runtime import machine
from .cli_options import MAX_MEMORY_OPTION
from .commands import (cmd_demo, cmd_face, cmd_filter, cmd_filters, cmd_gallery, cmd_nodes, cmd_presets, cmd_schema, parse_settings,
                       start_kernel_library)
from .rendering import check_size, fixed_photos, render_file, render_jobs

if TYPE_CHECKING:  # annotations only: `mixmedia --help` imports no graph code
    from ..graph import Graph

# The engine (numpy, OpenCV, SciPy, numba) is imported inside the commands that use it:
# `mixmedia --help` and `mixmedia presets` start in a fraction of the time.


class Terminated(BaseException):
    """SIGTERM (what `timeout` and job schedulers send), raised where the program is so that every
    temporary file is removed on the way out, as for Ctrl-C."""


#: Control characters (a newline in a file's name) as escapes: a message stays one line whatever the names in it.
CONTROL_ESCAPES = {code: f"\\x{code:02x}" for code in (*range(32), 127)}


def one_line(message) -> str:
    return str(message).translate(CONTROL_ESCAPES)


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"mixmedia: warning: {one_line(message)}", file=sys.stderr)


def terminate(signum, frame) -> None:
    """A request to stop (SIGTERM, Ctrl-Break), raised where the program is."""
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    warnings.showwarning = show_warning
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "command"):
        parser.print_help()
        return 2
    try:
        with machine.on_termination(terminate):
            return args.command(args) or 0
    except MixmediaError as error:
        print(f"mixmedia: error: {one_line(error)}", file=sys.stderr)
        return 2
    except MemoryError:
        print("mixmedia: error: out of memory (try --max-size to work on a smaller copy)", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, Terminated, SystemError) as error:
        return report_stop(error, "(what was printed above is complete)")
    except BrokenPipeError:  # `mixmedia nodes | head`: the reader has gone, which is fine
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as error:  # a failure of the system no check foresaw: one line naming the file all the same
        where = f"{error.filename}: " if error.filename else ""
        reason = "the disk is full" if machine.is_full_disk(error) else error.strerror or str(error)
        print(f"mixmedia: error: {one_line(where + reason)}", file=sys.stderr)
        return 2


def report_stop(error: BaseException, also: str = "") -> int:
    """A render stopped by Ctrl-C or a termination, in one line: its exit status (130, 143). A stop that came while a
    compiled kernel ran comes back inside the SystemError numba raises; any other SystemError is raised again."""
    stop = error
    while stop is not None and not isinstance(stop, (KeyboardInterrupt, Terminated)):
        stop = stop.__cause__ or stop.__context__
    if stop is None:
        raise error
    how, status = ("interrupted", 130) if isinstance(stop, KeyboardInterrupt) else ("terminated", 143)
    print(f"mixmedia: {how}; no file was left half-written {also}".rstrip(), file=sys.stderr)
    return status


def build_parser() -> argparse.ArgumentParser:
    from ..presets import DEFAULT_PRESET

    parser = argparse.ArgumentParser(prog="mixmedia",
                                     description="Mixed-media painting: one artistic filter per detail level, fused in the gradient domain.")
    commands = parser.add_subparsers(metavar="COMMAND")

    render = commands.add_parser("render", help="render photos with a preset",
                                 description="Render photos as mixed-media paintings. With several photos (or an existing folder as "
                                             "--output) each is written into that folder as <name>.<format>; one that fails is "
                                             "reported and the others go on (exit status 1).")
    render.add_argument("input", nargs="+", help="photo (PNG, JPEG, TIFF or an OpenEXR render; 8 or 16 bit; grey, RGB or RGBA)")
    render.add_argument("-o", "--output", required=True,
                        help="output image (.png, .jpg, .tif; .exr: a multilayer OpenEXR with every stage as a layer), or a folder; "
                             "never an input")
    render.add_argument("--format", choices=("png", "jpg", "tif", "exr"), default="png", help="file type of the images written into a folder")
    add_graph_options(render, DEFAULT_PRESET)
    render.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        help="set a parameter of a node of the graph, e.g. color.alpha=0.8; repeatable")
    render.add_argument("--mute", action="append", default=[], metavar="NODE", help="mute a node of the graph (it passes its input on); repeatable")
    render.add_argument("--stages", metavar="DIR",
                        help="also write every stage as a picture into DIR (a folder per photo in a batch, per frame in a sequence)")
    render.add_argument("--max-size", type=int, metavar="PX",
                        help="work on a copy whose long side is at most PX pixels (a JPEG is decoded at reduced size)")
    render.add_argument("--bits", type=int, choices=(8, 16), help="output bit depth (default: the input's; an .exr is always 32-bit float)")
    render.add_argument("--max-memory", **MAX_MEMORY_OPTION)
    render.add_argument("--preview", action="store_true", help="a quick proof: fuse in the fast approximate mode (RMS error under 1/255)")
    render.add_argument("--sequence", action="store_true",
                        help="the photos (or the one folder) are the frames of one sequence, in name order; a video (.mp4, .mov, .mkv, .avi) in "
                             "or out is one too; --output: a folder of frames or a video")
    render.add_argument("--no-coherence", action="store_true", help="render a sequence's frames independently (to compare)")
    render.add_argument("--workers", type=int, default=1, metavar="N",
                        help="render a batch on an embedded Dask cluster of N processes (needs mixmedia[dask]; default 1: a loop)")
    render.add_argument("--scheduler", metavar="tcp://HOST:8786",
                        help="render a batch on the Dask cluster of this scheduler (default: $MIXMEDIA_SCHEDULER, if set)")
    render.add_argument("--resume", action="store_true",
                        help="in a batch (or a sequence) into a folder, keep a fingerprint of photo (the frames so far), graph and "
                             "options beside each output, and skip the photos (the opening frames) whose output is already there "
                             "with the same fingerprint; a sequence then writes each frame as it is done")
    render.set_defaults(command=cmd_render)

    demo = commands.add_parser("demo", help="render the default preset on the photo that ships with mixmedia",
                               description="Render the default preset on the photo that ships with mixmedia (a NASA portrait "
                                           "in the public domain): the photo, the rendering and every stage are written into DIR.")
    demo.add_argument("-o", "--output-dir", required=True, metavar="DIR", help="folder for the photo, the rendering and its stages")
    demo.set_defaults(command=cmd_demo)

    commands.add_parser("presets", help="list the bundled presets", description="List the bundled presets with their descriptions."
                        ).set_defaults(command=cmd_presets)
    commands.add_parser("nodes", help="list the node types and their parameters",
                        description="List every node type: its sockets and its parameters (type, default, range, help)."
                        ).set_defaults(command=cmd_nodes)
    commands.add_parser("filters", help="list the filters and their parameters",
                        description="List every filter with its parameters (type, default, range, help).").set_defaults(command=cmd_filters)
    schema = commands.add_parser("schema", help="print the JSON Schema of presets (every node type and its parameters)",
                                 description="Print the JSON Schema (draft 2020-12) of preset files.")
    schema.add_argument("-o", "--output", type=Path, help="write it to this file instead")
    schema.set_defaults(command=cmd_schema)

    one = commands.add_parser("filter", help="apply one filter to a whole image",
                              description="Apply one filter to a whole image (`mixmedia filters` lists them with their parameters).")
    one.add_argument("name", help="filter name (see `mixmedia filters`)")
    one.add_argument("input", help="photo (PNG, JPEG or TIFF)")
    one.add_argument("-o", "--output", required=True, help="output image (.png, .jpg, .tif); never the input")
    one.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="a parameter of the filter's node (as `render --set NODE.KEY=VALUE` sets one), e.g. pixel_lengths=true; "
                          "repeatable")
    one.set_defaults(command=cmd_filter)

    face = commands.add_parser("face", help="write the facial-area mask of a portrait",
                               description="Write the facial-area mask (white on black). Exit status 1, and no file, when no face is found.")
    face.add_argument("input", help="portrait photo (PNG, JPEG or TIFF)")
    face.add_argument("-o", "--output", required=True, help="the mask (.png)")
    face.add_argument("--overlay", metavar="FILE", help="also write the mask over the photo")
    face.add_argument("--fallback", action="store_true", help="with no face found, use the median skin mask of the whole image")
    face.set_defaults(command=cmd_face)

    sheet = commands.add_parser("gallery", help="a labelled contact sheet of every filter, or (--combos) a design gallery of renders",
                                description="A labelled contact sheet of every filter on the photo, or with --combos a grid of "
                                            "mixed-media renders, one per filter combination over the levels.")
    sheet.add_argument("input", help="photo (PNG, JPEG or TIFF)")
    sheet.add_argument("-o", "--output", required=True, help="the sheet (.png, .jpg)")
    sheet.add_argument("--combos", action="store_true", help="a grid of mixed-media renders, one per filter combination over the levels")
    sheet.add_argument("--size", type=int, default=320, metavar="PX", help="long side of each cell (default 320)")
    sheet.set_defaults(command=cmd_gallery)
    return parser


def add_graph_options(parser: argparse.ArgumentParser, default_preset: str) -> None:
    parser.add_argument("--preset", metavar="NAME|FILE.json", help=f"bundled preset name or preset file (default: {default_preset})")
    parser.add_argument("--levels", type=int, metavar="N", help="number of detail levels of a standard graph (default 3)")
    parser.add_argument("--filters", metavar="A,B,…", help="one filter per level, low detail first ('none' leaves the photo)")


def graph_from_args(args) -> Graph:
    """The preset, or the standard graph that --levels/--filters describe."""
    from .. import presets

    if args.levels is None and args.filters is None:
        return presets.load_preset(args.preset or presets.DEFAULT_PRESET)
    if args.preset:
        raise MixmediaError("--levels and --filters build a standard graph; they cannot be combined with --preset")
    names = None
    if args.filters is not None:
        names = [n.strip() for n in args.filters.split(",")]
        if not all(names):
            raise MixmediaError(f"--filters {args.filters!r} leaves a level without a filter (name one per level, or 'none')")
    if args.levels is not None and not 1 <= args.levels <= 8:
        raise MixmediaError(f"--levels must be between 1 and 8, got {args.levels}")
    if names is not None and args.levels is not None and len(names) != args.levels:
        raise MixmediaError(f"--filters names {len(names)} filters but --levels is {args.levels}")
    if names is None:  # the default look spread over --levels
        return presets.standard_graph(presets.default_filters(args.levels), look=presets.DEFAULT_LOOK)
    return presets.standard_graph(names)


def cmd_render(args) -> int:
    check_size("--max-size", args.max_size)
    graph = edited_graph(graph_from_args(args), args.set, args.mute)
    from . import sequence

    if sequence.wants_sequence(args):
        return sequence.cmd_render_sequence(graph, args)
    from . import batch

    args.input = batch_photos(args.input, Path(args.output))
    jobs = render_jobs(args.input, Path(args.output), args.format)
    fixed = fixed_photos(graph)
    if len(jobs) > 1 and fixed:
        raise MixmediaError(f"the graph reads its photo from a file ({fixed[0]}): every photo of a batch would be that one; "
                            "leave the Image node's path empty")
    if args.workers < 1:
        raise MixmediaError(f"--workers must be at least 1, got {args.workers}")
    if args.resume and not Path(args.output).is_dir():
        raise MixmediaError(f"--resume: {args.output} is not a folder (it resumes a batch into a folder)")
    if len(jobs) == 1 and not args.resume:
        render_file(graph, *jobs[0], stages=args.stages, max_size=args.max_size, bits=args.bits, preview=args.preview)
        print(jobs[0][1])
        start_kernel_library()
        return 0
    from . import dask_cluster

    options = batch.RenderOptions(max_size=args.max_size, bits=args.bits, preview=args.preview)
    with dask_cluster.batch_client(args.workers, args.scheduler) as client:
        done = batch.render_batch(graph, args.input, Path(args.output), client, extension=args.format, resume=args.resume,
                                  options=options, stages=args.stages, report=print_photo)
    if skipped := done.with_status("skipped"):
        print(f"mixmedia: {len(skipped)} of {len(jobs)} photos were already rendered (--resume): skipped", file=sys.stderr)
    if done.failed:
        print(f"mixmedia: {len(done.failed)} of {len(jobs)} photos failed", file=sys.stderr)
    start_kernel_library()
    return 1 if done.failed else 0


def batch_photos(inputs: list[str], output: Path) -> list[str]:
    """The photos a render's inputs name: a folder stands for its photos and a pattern for its matches (a Windows
    shell leaves ``*.jpg`` to the program), so either renders as a batch, into a folder."""
    from .batch import photo_paths

    named_folder = next((name for name in inputs if Path(name).is_dir()), None)
    if named_folder and not output.is_dir():
        raise MixmediaError(f"{output}: the photos of the folder {named_folder} render into a folder, and there is no "
                            f"folder {output} (make it first), or add --sequence to paint them as the frames of one sequence")
    if named_folder or any(glob.has_magic(name) and not Path(name).is_file() for name in inputs):
        return photo_paths(inputs, every_one_names_a_photo=True)
    return inputs


def print_photo(result) -> None:
    """A batch's photo as it finishes: its output on standard output, or its error on standard error (above the bar)."""
    from tqdm import tqdm

    if result.status == "failed":
        tqdm.write(f"mixmedia: error: {result.error}", file=sys.stderr)
    elif result.status == "written":
        tqdm.write(result.output, file=sys.stdout)
        sys.stdout.flush()


def edited_graph(graph: Graph, settings: list[str], muted: list[str]) -> Graph:
    """``graph`` with --set NODE.PARAM=VALUE and --mute NODE applied, each checked against the node's declaration."""
    from ..node_types import NODE_TYPES

    for setting in settings:
        key, sep, text = setting.partition("=")
        node_id, dot, name = key.partition(".")
        if not sep or not dot:
            raise MixmediaError(f"--set expects NODE.PARAM=VALUE, got {setting!r}")
        node = graph_node(graph, node_id, "--set")
        node.params.update(parse_settings([f"{name}={text}"], NODE_TYPES[node.type].params, f"--set: node {node_id!r}"))
    for node_id in muted:
        graph_node(graph, node_id, "--mute").muted = True
    graph.validate()
    return graph


def graph_node(graph: Graph, node_id: str, option: str):
    if node_id not in graph.nodes:
        raise MixmediaError(f"{option}: the graph has no node {node_id!r} (nodes: {', '.join(graph.nodes)})")
    return graph.nodes[node_id]


if __name__ == "__main__":
    sys.exit(main())
