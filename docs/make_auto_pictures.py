"""The pictures of docs/guide/auto.md: python docs/make_auto_pictures.py (writes docs/guide/auto/*.jpg).

Each photo at 1 MP: the photo, its region kinds (the Region Kinds node's levels in the colours of the legend), the
``auto`` preset's render and the ``default`` preset's; then 1:1 crops of the photo and both renders.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import cv2
import numpy as np

from mixmedia import engine, nodes
from mixmedia.engine.io.images import Picture
from mixmedia.engine.segment.regions import KINDS
from mixmedia.nodes.apps import gallery

HERE = Path(__file__).parent / "guide" / "auto"
#: The legend's colour of each kind, in the order of KINDS.
KIND_COLOURS = np.array([[0.86, 0.84, 0.76], [0.45, 0.68, 1.0], [1.0, 0.62, 0.52], [0.62, 0.45, 0.28], [0.2, 0.66, 0.22],
                         [0.78, 0.15, 0.75]], np.float32)
#: (photo, crop centre as fractions): photos of every kind (the rules were set on these: see docs/guide/auto.md).
PHOTOS = (("china", (0.62, 0.72)), ("astronaut", (0.47, 0.22)), ("chelsea", (0.45, 0.2)), ("motorcycle_left", (0.72, 0.22)),
          ("coffee", (0.6, 0.62)))
WIDTH = 420
CROP = 300


def look_tool():
    """bench/look.py, the side-by-side tool (a script, not a package)."""
    spec = importlib.util.spec_from_file_location("look", Path(__file__).parent.parent / "bench" / "look.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def load(name: str) -> tuple[np.ndarray, str]:
    look = look_tool()
    if name == "motorcycle_left":
        from skimage import data

        rgb = (data.stereo_motorcycle()[0] / 255.0).astype(np.float32)
        h, w = rgb.shape[:2]
        scale = (1e6 / (h * w)) ** 0.5
        return np.clip(cv2.resize(rgb, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_CUBIC), 0, 1), "motorcycle"
    label, rgb, _ = look.load_photo(name, 1.0)
    return rgb, label


def shrink(rgb: np.ndarray) -> np.ndarray:
    return cv2.resize(rgb, (WIDTH, round(WIDTH * rgb.shape[0] / rgb.shape[1])), interpolation=cv2.INTER_AREA)


def legend(width: int) -> np.ndarray:
    strip = np.ones((34, width, 3), np.float32)
    step = width // len(KINDS)
    for k, (name, colour) in enumerate(zip(KINDS, KIND_COLOURS)):
        x = k * step + 6
        cv2.rectangle(strip, (x, 8), (x + 18, 26), colour.tolist(), -1)
        cv2.putText(strip, name, (x + 24, 23), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0.1, 0.1, 0.1), 1, cv2.LINE_AA)
    return strip


def main() -> None:
    HERE.mkdir(parents=True, exist_ok=True)
    look = look_tool()
    overview, crops = [], []
    for name, centre in PHOTOS:
        rgb, label = load(name)
        auto = nodes.Executor().run(nodes.load_preset("auto"), rgb)
        default = nodes.run(nodes.load_preset("default"), rgb)
        kinds = KIND_COLOURS[auto.value("kinds", "levels").labels]
        cells = [shrink(rgb), shrink(kinds), shrink(auto.output), shrink(default.output)]
        overview.append(gallery.labelled_all(cells, [f"{label} (1 MP)", "region kinds", "auto preset", "default preset"]))
        box = look.crop_box(rgb.shape, centre, CROP)
        crops.append(gallery.labelled_all([rgb[box], kinds[box], auto.output[box], default.output[box]],
                                          [f"{label} 1:1", "kinds 1:1", "auto 1:1", "default 1:1"]))
    for file, rows in (("auto_overview.jpg", overview), ("auto_crops.jpg", crops)):
        sheet = look.sheet(rows)
        sheet = np.vstack([legend(sheet.shape[1]), sheet])
        engine.write(HERE / file, Picture(sheet))
        print(HERE / file)


if __name__ == "__main__":
    main()
