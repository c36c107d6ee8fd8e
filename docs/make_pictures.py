"""Regenerate the documentation's pictures: python docs/make_pictures.py [--gmic PYTHON] (writes docs/*.jpg, docs/guide/media/*.jpg).

``--gmic`` names a Python that has ``pip install gmic`` (in its own venv): the media sheet then
shows G'MIC's nearest filter beside ours. Without it the sheet has no reference column.

``--unseen PHOTO...`` (files, each optionally ``FILE@X,Y`` for its crop's centre) writes only the
presets' look sheets, docs/look_full.jpg and docs/look_crops.jpg: photos the presets were not tuned
on, the presets' renders beside G'MIC's (with ``--gmic``) and OpenCV's NPR filters; ``--before
PYTHON`` (a Python whose mixmedia is an earlier version) adds that version's renders beside them.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from mixmedia import engine, nodes
from mixmedia.engine.io.images import Picture
from mixmedia.nodes.apps import gallery
from mixmedia.nodes.pictures import to_picture
from mixmedia.nodes.apps.rendering import demo_photo
from mixmedia.nodes.node_types import NODE_TYPES

HERE = Path(__file__).parent
CACHE = Path(tempfile.gettempdir()) / "mixmedia-gmic-reference"  # G'MIC's results, kept between runs


def save(name: str, rgb: np.ndarray) -> None:
    engine.write(HERE / name, Picture(rgb))
    print(HERE / name)


def look_tool():
    """bench/look.py, the side-by-side tool (a script, not a package)."""
    spec = importlib.util.spec_from_file_location("look", HERE.parent / "bench" / "look.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def stage_cells(graph, result, long_side: int) -> list[np.ndarray]:
    pictures, texts = [], []
    for node_id in graph.order():
        node_type = NODE_TYPES[graph.nodes[node_id].type]
        if node_type.category in ("Input", "Output") or node_id.startswith("mask"):
            continue
        for socket in node_type.outputs:
            pictures.append(gallery.preview_size(to_picture(socket.type, result.results[node_id][socket.name]), long_side))
            texts.append(f"{node_id}: {node_type.label}")
    return gallery.labelled_all(pictures, texts)


def astronaut() -> np.ndarray:
    from skimage import data

    return (data.astronaut() / 255.0).astype(np.float32)


def portrait() -> None:
    from mixmedia.nodes.apps.commands import overlay
    from mixmedia.nodes.sockets import LEVELS

    photo = astronaut()
    graph = nodes.load_preset("portrait")
    result = nodes.Executor().run(graph, photo)
    cells = [photo, overlay(photo, result.results["face"]["mask"]), to_picture(LEVELS, result.results["close"]["levels"]), result.output]
    labels = ["photo", "face mask", "levels (face in pink)", "portrait preset"]
    save("portrait.jpg", gallery.grid(gallery.labelled_all(cells, labels), 4))
    save("portrait_full.jpg", np.concatenate([photo, result.output], axis=1))


def media_sheet(gmic: str) -> None:
    """Cartoon and watercolour at 1:1 beside the photo (and G'MIC's counterpart), one row per photo and medium."""
    look = look_tool()
    rows = []
    for spec in ("astronaut@0.45,0.25", "chelsea@0.45,0.45", "coffee@0.5,0.4"):
        label, rgb, centre = look.load_photo(spec, None)
        box = look.crop_box(rgb.shape, centre, 256)
        for medium in ("cartoon", "watercolor"):
            reference = look.gmic_reference(gmic, medium, label, rgb, CACHE) if gmic else None
            rows.append(look.row(rgb, engine.filters.apply(medium, rgb), reference, box, medium, label))
    save("media_cartoon_watercolor.jpg", look.sheet(rows))


def crops_sheet(rows: list[tuple[str, list[str]]], gmic: str, gmic_medium: str, crop: int, megapixels: float) -> np.ndarray:
    """One row per (photo spec, media): the photo, each medium and G'MIC's ``gmic_medium``, 1:1 crops at ``megapixels``."""
    look = look_tool()
    lines = []
    for spec, media in rows:
        label, rgb, centre = look.load_photo(spec, megapixels)
        box = look.crop_box(rgb.shape, centre, crop)
        cells = [rgb[box]] + [engine.filters.apply(medium, rgb)[box] for medium in media]
        texts = [f"photo: {label} ({megapixels:g} MP, 1:1)"] + [f"mixmedia {medium}" for medium in media]
        reference = look.gmic_reference(gmic, gmic_medium, f"{label}_{megapixels:g}MP", rgb, CACHE) if gmic else None
        if reference is not None:
            cells.append(reference[box])
            texts.append(f"G'MIC {look.GMIC_REFERENCES[gmic_medium].split()[0]} (defaults)")
        lines.append(gallery.labelled_all(cells, texts))
    return look.sheet(lines)


def media_pencil(gmic: str) -> None:
    """Pencil and pencil sketch beside the photo (and G'MIC's sketch) at 1:1, 1 MP."""
    specs = ("chelsea@0.33,0.45", "astronaut@0.45,0.22", "china@0.35,0.3", "rocket@0.5,0.85", "coffee@0.45,0.35")
    save("media_pencil.jpg", crops_sheet([(spec, ["pencil", "pencil_sketch"]) for spec in specs], gmic, "pencil", 300, 1.0))


def media_paint(gmic: str) -> None:
    """Oil, impressionist and paint daubs beside the photo (and G'MIC's brushify) at 1:1, 1 MP."""
    rows = [("astronaut@0.45,0.22", ["oil"]), ("coffee@0.45,0.35", ["oil"]), ("china@0.4,0.5", ["impressionist"]),
            ("rocket@0.5,0.75", ["impressionist"]), ("chelsea@0.4,0.45", ["paint_daubs"]), ("coffee@0.45,0.35", ["paint_daubs"])]
    save("media_paint.jpg", crops_sheet(rows, gmic, "oil", 300, 1.0))


def mixed_media() -> None:
    """The presets at 1 MP on a still life and a portrait: the whole render, then photo | render at 1:1."""
    look = look_tool()
    rows = []
    for spec, preset in (("flower@0.5,0.45", "default"), ("astronaut@0.47,0.22", "default"), ("astronaut@0.47,0.22", "portrait")):
        label, photo, centre = look.load_photo(spec, 1.0)
        box = look.crop_box(photo.shape, centre, 360)
        render = nodes.Executor().run(nodes.load_preset(preset), photo, retain=False).output
        cells = [look.overview(photo, box, 360), look.overview(render, box, 360), photo[box], render[box]]
        rows.append(gallery.labelled_all(cells, [label, f"{preset} preset", "photo 1:1", f"{preset} preset 1:1"]))
    save("mixed.jpg", look.sheet(rows))


def seam_fade(photo: np.ndarray, preset: str, centre: tuple[int, int]) -> None:
    """A crop of ``preset`` across region borders, enlarged 2×: the marks stop dead (texture fade 0) or fade in."""
    import cv2

    graph = nodes.load_preset(preset)
    executor = nodes.Executor()
    faded = executor.run(graph, photo).output.copy()
    for node in graph.nodes.values():
        if node.type == "poisson_fuse":
            node.params["texture_fade"] = 0.0
    hard = executor.run(graph, photo).output
    y, x = centre
    box = (slice(y - 60, y + 60), slice(x - 80, x + 80))
    cells = [cv2.resize(image[box], None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST) for image in (hard, faded)]
    texts = ["texture fade 0: the hatching stops on the border", "the preset's texture fade: it fades in"]
    save("seams.jpg", gallery.grid(gallery.labelled_all(cells, texts), 2))


def media_pages() -> None:
    """Each medium on the same photo, for docs/guide/media.md: the astronaut at 1 MP, one 1:1 crop per medium."""
    import cv2

    look = look_tool()
    label, rgb, centre = look.load_photo("astronaut@0.45,0.25", 1.0)
    box = look.crop_box(rgb.shape, centre, 400)
    folder = HERE / "guide" / "media"
    folder.mkdir(parents=True, exist_ok=True)
    pictures = {"photo": rgb} | {name: engine.filters.apply(name, rgb) for name in sorted(engine.filters.FILTERS)}
    for name, picture in pictures.items():
        crop = (np.clip(picture[box][40:-40], 0, 1) * 255 + 0.5).astype(np.uint8)
        cv2.imwrite(str(folder / f"{name}.jpg"), crop[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 85])  # small files for the page
        print(folder / f"{name}.jpg")
    write_media_table(HERE / "guide" / "media.md")


def write_media_table(page: Path, columns: int = 3) -> None:
    """The page's table of the media: each one's picture, label, name and help, from the filters' declarations."""
    cells = [("![photo](media/photo.jpg)", "**the photo** (skimage's astronaut at 1 MP, 1:1)")]
    for name in sorted(engine.filters.FILTERS):
        spec = engine.filters.get(name)
        cells.append((f"![{name}](media/{name}.jpg)", f"**{spec.label}** `{name}`: {spec.help}"))
    rows = ["|" + " |" * columns, "|" + "---|" * columns]
    for first in range(0, len(cells), columns):
        group = cells[first:first + columns]
        rows += ["| " + " | ".join(picture for picture, _ in group) + " |", "| " + " | ".join(text for _, text in group) + " |"]
    text = page.read_text(encoding="utf-8")
    start = text.index("| | | |")
    end = text.index("\n\n", start)
    page.write_text(text[:start] + "\n".join(rows) + text[end:], encoding="utf-8")
    print(page)


#: The references beside the presets in the look sheets: (label, G'MIC's or OpenCV's counterpart of this medium).
LOOK_REFERENCES = (("G'MIC watercolour", "gmic", "watercolor"), ("G'MIC brushify", "gmic", "oil"),
                   ("OpenCV stylization", "opencv", "watercolor"), ("OpenCV oilPainting", "opencv", "oil"),
                   ("OpenCV pencilSketch", "opencv", "pencil"))
#: Renders an earlier mixmedia's preset: PHOTO PRESET OUT.
BEFORE_SCRIPT = ("import sys; from mixmedia import engine, nodes; from mixmedia.engine.io.images import Picture; "
                 "rgb = engine.read(sys.argv[1]).rgb; "
                 "engine.write(sys.argv[3], Picture(nodes.Executor().run(nodes.load_preset(sys.argv[2]), rgb).output))")


def render_before(python: str, label: str, rgb: np.ndarray, preset: str) -> np.ndarray:
    """``preset`` on ``rgb`` by the mixmedia of ``python`` (an earlier version), cached like G'MIC's results."""
    CACHE.mkdir(parents=True, exist_ok=True)
    source, result = CACHE / f"{label}_{rgb.shape[1]}x{rgb.shape[0]}.png", CACHE / f"{label}_before_{preset}.png"
    if not result.exists():
        engine.write(source, Picture(rgb))
        subprocess.run([python, "-c", BEFORE_SCRIPT, str(source), preset, str(result)], check=True)
    return engine.read(result).rgb


def look_columns(spec: str, gmic: str, before: str) -> tuple[list[np.ndarray], list[str], tuple[slice, slice]]:
    """One unseen photo: the photo, each preset (before and now), the references; the labels; its crop's box."""
    look = look_tool()
    label, rgb, centre = look.load_photo(spec, None)
    pictures, texts = [rgb], [label]
    for preset in ("default", "portrait"):
        if before:
            pictures.append(render_before(before, label, rgb, preset))
            texts.append(f"{preset}, before")
        pictures.append(nodes.Executor().run(nodes.load_preset(preset), rgb, retain=False).output)
        texts.append(preset + (", now" if before else ""))
    for text, source, medium in LOOK_REFERENCES:
        reference = look.opencv_reference(medium, rgb) if source == "opencv" else (
            look.gmic_reference(gmic, medium, label, rgb, CACHE) if gmic else None)
        if reference is not None:
            pictures.append(reference)
            texts.append(text)
    return pictures, texts, look.crop_box(rgb.shape, centre, 130)


def look_sheets(specs: list[str], gmic: str, before: str, height: int = 150) -> None:
    """The presets on photos they were not tuned on, beside the references: whole (``height`` px high) and 1:1."""
    import cv2

    look = look_tool()
    whole, crops = [], []
    for spec in specs:
        pictures, texts, box = look_columns(spec, gmic, before)
        small = [cv2.resize(p, (round(p.shape[1] * height / p.shape[0]), height), interpolation=cv2.INTER_AREA)
                 for p in pictures]
        whole.append(gallery.labelled_all(small, texts))
        crops.append(gallery.labelled_all([p[box] for p in pictures], [f"{t}, 1:1" for t in texts]))
    for name, rows in (("look_full.jpg", whole), ("look_crops.jpg", crops)):
        picture = (np.clip(look.sheet(rows), 0, 1) * 255 + 0.5).astype(np.uint8)
        cv2.imwrite(str(HERE / name), picture[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 50])  # a small file for the page
        print(HERE / name)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gmic", default="", help="a Python with the gmic package, for the media sheet's reference column")
    parser.add_argument("--media-pages", action="store_true", help="only the pictures (and the table) of docs/guide/media.md")
    parser.add_argument("--unseen", nargs="+", default=[], metavar="PHOTO",
                        help="only the presets' look sheets, on these photos (FILE or FILE@X,Y)")
    parser.add_argument("--before", default="", help="a Python with an earlier mixmedia, for the look sheets' before")
    args = parser.parse_args(argv)
    if args.media_pages:
        return media_pages()
    if args.unseen:
        return look_sheets(args.unseen, args.gmic, args.before)
    portrait()
    photo = engine.read(demo_photo()).rgb  # what `mixmedia demo` renders
    graph = nodes.load_preset("default")
    result = nodes.Executor().run(graph, photo)
    save("demo.jpg", gallery.grid([photo, result.output], 2))
    save("stages.jpg", gallery.grid(stage_cells(graph, result, 300), 4))
    save("filters.jpg", gallery.filter_sheet(photo, long_side=240, columns=6))
    save("combos.jpg", gallery.combo_sheet(photo, long_side=240, columns=4))
    media_sheet(args.gmic)
    media_pencil(args.gmic)
    media_paint(args.gmic)
    mixed_media()
    seam_fade(astronaut(), "portrait", (300, 90))
    media_pages()


if __name__ == "__main__":
    main()
