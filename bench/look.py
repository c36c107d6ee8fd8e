"""Side by side, to judge by eye: for every medium, photo | mixmedia (| reference) at 1:1 crops.

    python bench/look.py PHOTO... [--media oil,cartoon] [--presets default,portrait] [--out DIR]
                         [--crop 320] [--megapixels 1] [--gmic PYTHON] [--opencv]

A PHOTO is an image file or the name of a photo bundled with scikit-image (astronaut, coffee,
chelsea, rocket, …) or scikit-learn (china, flower); ``NAME@X,Y`` centres its crop at the
fractions X, Y of the width and height (default the centre). For each medium one contact sheet,
``DIR/<medium>.png``, has a row per photo: the whole photo (small, the crop framed), then the
photo, the medium and the reference at 1:1 over the same crop. ``--presets`` adds a sheet per
mixed-media preset (the full render, not one filter), each row ending with the whole render and
its closed level map (where each medium went). ``--megapixels`` resizes every photo first,
so lengths (declared at 1 MP) are judged at the size they were tuned for.

The reference column is G'MIC's nearest filter at its defaults, run by ``--gmic PYTHON``, a Python
that has ``pip install gmic`` (keep it in its own venv: G'MIC is not a dependency of mixmedia);
its results are cached in ``DIR/reference/``. Media with no G'MIC counterpart get no reference.
``--opencv`` adds OpenCV's own NPR filter where it has one (stylization, pencilSketch, oilPainting).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np

from mixmedia import engine, nodes
from mixmedia.engine.filters import FILTERS
from mixmedia.engine.io.images import Picture
from mixmedia.nodes.apps import gallery
from mixmedia.nodes.pictures import to_picture
from mixmedia.nodes.sockets import LEVELS

#: G'MIC commands at their defaults (the GUI filters' defaults written out: ``fx_`` commands need every argument).
GMIC_REFERENCES = {
    "cartoon": "cartoon ,",
    "pencil": "sketchbw ,",
    "pencil_sketch": "sketchbw ,",
    "oil": "fx_brushify 7,0.25,4,64,25,12,0,2,4,0.2,0.5,30,1,1,1,5,0,0.2,1",
    "paint_daubs": "kuwahara 5",
    "cubism": "cubism ,",
    "watercolor": "fx_dreamy_watercolour 0,0.3,40,60,0,1,50,0,10,2,1,1,0.5,10,0,0,7,1,3,1,1,1,1,1,11,1,25,5,1,10,1,0,0,"
                  "1,0.5,0,8,1,0,128,128,128,0.5,1,8,0.2,1,1,0,27,0.75,0,1,20,40,40,1,2,1.25,0,2,1,27,1",
}
FRAME = np.array([1.0, 0.1, 0.1], np.float32)


def _opencv_pencil(bgr: np.ndarray, colour: bool) -> np.ndarray:
    grey, coloured = cv2.pencilSketch(bgr, sigma_s=60, sigma_r=0.07, shade_factor=0.05)
    return coloured if colour else cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)


#: OpenCV's NPR functions at their documented defaults, on 8-bit BGR.
OPENCV_REFERENCES = {
    "cartoon": lambda bgr: cv2.stylization(bgr, sigma_s=60, sigma_r=0.45),
    "watercolor": lambda bgr: cv2.stylization(bgr, sigma_s=60, sigma_r=0.45),
    "pencil": lambda bgr: _opencv_pencil(bgr, True),
    "pencil_sketch": lambda bgr: _opencv_pencil(bgr, False),
    "oil": lambda bgr: cv2.xphoto.oilPainting(bgr, 7, 1),
    "impressionist": lambda bgr: cv2.xphoto.oilPainting(bgr, 7, 1),
}


def opencv_reference(medium: str, rgb: np.ndarray) -> np.ndarray | None:
    """OpenCV's counterpart of ``medium`` on ``rgb``, or None when it has none."""
    function = OPENCV_REFERENCES.get(medium)
    if function is None:
        return None
    bgr = cv2.cvtColor(np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8), cv2.COLOR_RGB2BGR)
    return cv2.cvtColor(function(bgr), cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0


def load_photo(spec: str, megapixels: float | None) -> tuple[str, np.ndarray, tuple[float, float]]:
    """(name, float32 RGB, crop centre as fractions) for ``NAME[@X,Y]``."""
    name, _, at = spec.partition("@")
    centre = tuple(float(v) for v in at.split(",")) if at else (0.5, 0.5)
    if len(centre) != 2 or not all(0.0 <= v <= 1.0 for v in centre):
        raise SystemExit(f"{spec}: the crop centre must be two fractions X,Y in [0, 1]")
    if Path(name).is_file():
        rgb, label = engine.read(name).rgb, Path(name).stem
    else:
        rgb, label = bundled(name), name
    if megapixels:
        h, w = rgb.shape[:2]
        scale = (megapixels * 1e6 / (h * w)) ** 0.5
        size = (round(w * scale), round(h * scale))
        rgb = np.clip(cv2.resize(rgb, size, interpolation=cv2.INTER_CUBIC if scale > 1 else cv2.INTER_AREA), 0, 1)
    return label, np.ascontiguousarray(rgb, np.float32), centre


def bundled(name: str) -> np.ndarray:
    from skimage import data

    if name in ("china", "flower"):
        from sklearn.datasets import load_sample_image

        return (load_sample_image(f"{name}.jpg") / 255.0).astype(np.float32)
    loader = getattr(data, name, None)
    if loader is None:
        raise SystemExit(f"{name}: neither a file nor a photo bundled with scikit-image or scikit-learn")
    image = loader()
    if image.ndim == 2:
        image = np.repeat(image[..., None], 3, axis=2)
    return (image[..., :3] / 255.0).astype(np.float32)


def crop_box(shape, centre, size: int) -> tuple[slice, slice]:
    h, w = shape[:2]
    ch, cw = min(size, h), min(size, w)
    y = int(np.clip(round(centre[1] * h - ch / 2), 0, h - ch))
    x = int(np.clip(round(centre[0] * w - cw / 2), 0, w - cw))
    return slice(y, y + ch), slice(x, x + cw)


def overview(rgb: np.ndarray, box: tuple[slice, slice], side: int) -> np.ndarray:
    """The whole photo shrunk to ``side`` px high, the crop framed in red."""
    scale = side / rgb.shape[0]
    small = cv2.resize(rgb, (max(8, round(rgb.shape[1] * scale)), side), interpolation=cv2.INTER_AREA)
    y0, y1 = (round(s * scale) for s in (box[0].start, box[0].stop))
    x0, x1 = (round(s * scale) for s in (box[1].start, box[1].stop))
    cv2.rectangle(small, (x0, y0), (max(x0, x1 - 1), max(y0, y1 - 1)), FRAME.tolist(), 2)
    return small


def gmic_reference(python: str, medium: str, label: str, rgb: np.ndarray, cache: Path) -> np.ndarray | None:
    """G'MIC's counterpart of ``medium`` on ``rgb`` (cached per photo and size), or None when it has none."""
    command = GMIC_REFERENCES.get(medium)
    if command is None:
        return None
    cache.mkdir(parents=True, exist_ok=True)
    size = f"{rgb.shape[1]}x{rgb.shape[0]}"
    source, result = cache / f"{label}_{size}.png", cache / f"{label}_{size}_{medium}.png"
    if not result.exists():
        if not source.exists():
            engine.write(source, Picture(rgb))
        script = "import sys, gmic; gmic.run(f'{sys.argv[1]} ' + sys.argv[2] + f' output {sys.argv[3]}')"
        run = subprocess.run([python, "-c", script, str(source), command, str(result)], capture_output=True, text=True)
        if run.returncode != 0:
            print(f"G'MIC {command.split()[0]} failed on {label}: {run.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
            return None
    return engine.read(result).rgb


def row(photo: np.ndarray, painted: np.ndarray, reference: np.ndarray | None, box, medium: str, label: str,
        opencv: np.ndarray | None = None) -> list[np.ndarray]:
    side = box[0].stop - box[0].start
    cells = [overview(photo, box, side), photo[box], painted[box]]
    texts = [label, "photo 1:1", f"{medium} 1:1"]
    for image, text in ((reference, "G'MIC reference 1:1"), (opencv, "OpenCV reference 1:1")):
        if image is not None:
            cells.append(image[box])
            texts.append(text)
    return gallery.labelled_all(cells, texts)


def sheet(rows: list[list[np.ndarray]], gap: int = 6) -> np.ndarray:
    """Rows of labelled cells (widths may differ), left-aligned on white."""
    width = max(sum(c.shape[1] + gap for c in r) + gap for r in rows)
    lines = []
    for cells in rows:
        h = max(c.shape[0] for c in cells)
        line = np.ones((h + gap, width, 3), np.float32)
        x = gap
        for c in cells:
            line[gap:gap + c.shape[0], x:x + c.shape[1]] = c
            x += c.shape[1] + gap
        lines.append(line)
    return np.vstack(lines + [np.ones((gap, width, 3), np.float32)])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("photos", nargs="+", help="image files or bundled photo names, each optionally NAME@X,Y")
    parser.add_argument("--media", default="", help="comma-separated filter names (default: every filter)")
    parser.add_argument("--presets", default="", help="comma-separated presets to render as well, e.g. default,portrait")
    parser.add_argument("--out", default="look", help="folder for the contact sheets (created)")
    parser.add_argument("--crop", type=int, default=320, help="side of the 1:1 crops in px")
    parser.add_argument("--megapixels", type=float, default=None, help="resize every photo to this size first")
    parser.add_argument("--gmic", default="", help="a Python with the gmic package, for the reference column")
    parser.add_argument("--opencv", action="store_true", help="add OpenCV's NPR filter as a second reference where it has one")
    args = parser.parse_args(argv)
    media = [m for m in args.media.split(",") if m] or ([] if args.presets else sorted(FILTERS))
    unknown = sorted(set(media) - set(FILTERS))
    if unknown:
        parser.error(f"unknown filter(s): {', '.join(unknown)} (valid: {', '.join(sorted(FILTERS))})")
    presets = [p for p in args.presets.split(",") if p]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    photos = [load_photo(spec, args.megapixels) for spec in args.photos]

    for medium in media:
        rows = []
        for label, rgb, centre in photos:
            box = crop_box(rgb.shape, centre, args.crop)
            reference = gmic_reference(args.gmic, medium, label, rgb, out / "reference") if args.gmic else None
            opencv = opencv_reference(medium, rgb) if args.opencv else None
            rows.append(row(rgb, engine.filters.apply(medium, rgb), reference, box, medium, label, opencv))
        engine.write(out / f"{medium}.png", Picture(sheet(rows)))
        print(out / f"{medium}.png")
    for preset in presets:
        graph = nodes.load_preset(preset)
        rows = []
        for label, rgb, centre in photos:
            result = nodes.Executor().run(graph, rgb)
            render, box = result.output, crop_box(rgb.shape, centre, args.crop)
            side = box[0].stop - box[0].start
            levels = to_picture(LEVELS, result.results["close"]["levels"])  # where each medium went
            cells = row(rgb, render, None, box, f"preset {preset}", label)
            cells += gallery.labelled_all([overview(render, box, side), overview(levels, box, side)], ["the render", "levels, closed"])
            rows.append(cells)
            engine.write(out / f"preset_{preset}_{label}.png", Picture(render))
        engine.write(out / f"preset_{preset}.png", Picture(sheet(rows)))
        print(out / f"preset_{preset}.png")


if __name__ == "__main__":
    main()
