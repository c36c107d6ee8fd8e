"""The ``mixmedia`` commands beside ``render``: the demo, the lists of presets, nodes and filters, the JSON Schema, one
filter on a whole image, a portrait's face mask and the galleries (:mod:`.cli` parses the command line)."""

from __future__ import annotations

import sys
from pathlib import Path

from ...engine.errors import MixmediaError
from .progress import ProgressBar
from .rendering import check_output, check_size, demo_photo, render, stage_names, write_stages


def start_kernel_library() -> None:
    """After a render that needed numba because this install has no library of kernels compiled ahead of time yet,
    start building one in the background (once), so that later commands start without numba."""
    if "numba" not in sys.modules:
        return
    from ...engine.runtime import ahead_of_time

    if ahead_of_time.build_in_background([sys.executable, "-m", "mixmedia.nodes.apps.precompile", "--ahead-of-time"]):
        print(f"mixmedia: compiling the kernels ahead of time in the background, once, so that later renders start "
              f"faster (log: {ahead_of_time.folder()}; {ahead_of_time.SWITCH_VARIABLE}=off to skip)", file=sys.stderr)


def cmd_demo(args) -> int:
    """The photo, its rendering and every stage, written together: a failure leaves no folder behind."""
    from ...engine.io import images as imageio
    from ...engine.io.files import FileSet
    from ...engine.io.images import Picture, encode
    from .. import presets

    folder = Path(args.output_dir)
    if folder.exists() and not folder.is_dir():
        raise MixmediaError(f"{folder}: is a file, not a folder")
    photo = imageio.read(demo_photo())
    graph = presets.load_preset(presets.DEFAULT_PRESET)
    result, _ = render(graph, photo)
    stages = stage_names(graph)
    with FileSet() as files:
        target = files.folder(folder)
        files.write(target / "photo.png", encode(photo, ".png"))
        files.write(target / "render.png", encode(Picture(result.output), ".png"))
        written = write_stages(files, folder / "stages", stages, graph, result.results)
    print(f"photo:     {folder / 'photo.png'}\nrendering: {folder / 'render.png'}\nstages:    {folder / 'stages'}/ ({len(written)} pictures)")
    start_kernel_library()
    return 0


def cmd_presets(args) -> int:
    from .. import presets

    for name in presets.preset_names():
        graph = presets.load_preset(name)
        print(f"{name:16s} {graph.description}")
    return 0


def cmd_nodes(args) -> int:
    from ..node_types import CATEGORIES, NODE_TYPES

    for category in CATEGORIES:
        for node_type in (t for t in NODE_TYPES.values() if t.category == category):
            print(f"{node_type.id}  [{category}] {node_type.label}: {node_type.help}")
            for socket in node_type.inputs:
                optional = "" if socket.required else ", optional"
                print(f"    in  {socket.name} ({socket.type.name}{optional})")
            for socket in node_type.outputs:
                print(f"    out {socket.name} ({socket.type.name})")
            for param in node_type.params:
                print(f"    {param.describe()}")
    return 0


def cmd_filters(args) -> int:
    from ...engine import filters

    for spec in sorted(filters.FILTERS.values(), key=lambda s: s.name):
        print(f"{spec.name}  {spec.label}: {spec.help}")
        for param in filter_node(spec).params:
            print(f"    {param.describe()}")
    return 0


def filter_node(spec):
    """The node type of a filter: its parameters are those the ``filter`` command takes, as ``render`` does for the node."""
    from ..node_types import FILTER_PREFIX, NODE_TYPES

    return NODE_TYPES[FILTER_PREFIX + spec.name]


def cmd_schema(args) -> int:
    import json

    from ...engine.io.files import write_bytes_atomically
    from ..schema import preset_schema

    text = json.dumps(preset_schema(), indent=2, ensure_ascii=False) + "\n"
    if args.output is None:
        sys.stdout.write(text)
        return 0
    if not args.output.parent.is_dir():
        raise MixmediaError(f"{args.output}: the folder {args.output.parent} does not exist")
    write_bytes_atomically(args.output, text.encode("utf-8"))
    print(args.output)
    return 0


def cmd_filter(args) -> int:
    from ...engine import filters
    from ...engine.io import images as imageio
    from ...engine.io.images import Picture
    from ...engine.params import resolve

    spec = filters.get(args.name)
    node_type = filter_node(spec)
    where = f"filter {spec.name!r}"
    values = resolve(node_type.params, parse_settings(args.set, node_type.params, where), where)
    check_output(args.input, args.output)
    picture = imageio.read(args.input, bytes_per_pixel=FILTER_BYTES_PER_PIXEL)
    out = spec.paint(picture.rgb, node_type.arguments(values, {"image": picture.rgb}))
    imageio.write(args.output, Picture(out, picture.alpha, picture.grey, picture.bits))
    print(args.output)
    return 0


#: What one filter on a whole image holds per pixel at its peak (the image, its result and a few float32 planes).
FILTER_BYTES_PER_PIXEL = 80


def cmd_face(args) -> int:
    import numpy as np

    from ... import engine
    from ...engine.io.images import Picture

    for path in filter(None, (args.output, args.overlay)):
        check_output(args.input, path)
    picture = engine.read(args.input)
    mask = engine.face_mask(picture.rgb, fallback=args.fallback)
    if mask is None:
        print(f"mixmedia: no face found in {args.input}; nothing written", file=sys.stderr)
        return 1
    engine.write(args.output, Picture(np.repeat(mask[..., None], 3, axis=2).astype(np.float32)))
    if args.overlay:
        engine.write(args.overlay, Picture(overlay(picture.rgb, mask)))
    print(args.output)
    return 0


def overlay(rgb, mask):
    """The photo, dimmed outside ``mask``, with the mask's outline in magenta."""
    import cv2
    import numpy as np

    out = np.where(mask[..., None], rgb, rgb * 0.35)
    edge = mask ^ cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    edge = cv2.dilate(edge.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    out[edge] = (1.0, 0.0, 1.0)
    return out.astype(np.float32)


def cmd_gallery(args) -> int:
    from ... import engine
    from ...engine.io.images import Picture
    from . import gallery

    check_size("--size", args.size)
    check_output(args.input, args.output)
    picture = engine.read(args.input)
    make = gallery.combo_sheet if args.combos else gallery.filter_sheet
    with ProgressBar() as bar:
        sheet = make(picture.rgb, long_side=args.size, progress=bar.update)
    engine.write(args.output, Picture(sheet))
    print(args.output)
    return 0


def parse_settings(settings: list[str], params, where: str) -> dict:
    known = {p.name: p for p in params}
    values = {}
    for setting in settings:
        key, sep, text = setting.partition("=")
        if not sep:
            raise MixmediaError(f"{where}: --set expects KEY=VALUE, got {setting!r}")
        if key not in known:
            raise MixmediaError(f"{where}: unknown parameter {key!r} (valid: {', '.join(known) or 'none'})")
        values[key] = known[key].parse(text, where)
    return values
