"""Contact sheets: every filter on one photo, and a design gallery of mixed-media renderings.

The design gallery — the interface the paper names as future work — is a grid of real renders
of the pipeline at preview size, one per combination of filters over the detail levels, each
labelled with its filters, so a user can pick a look by eye.
"""

from __future__ import annotations

from typing import Callable, Sequence

import cv2
import numpy as np

from ...engine import filters
from ...engine.params import PIXEL_LENGTHS, scale_lengths
from ..executor import Executor
from ..presets import NO_FILTER, standard_graph
from ..pictures import fitted_size

#: A varied set of three-level looks, low → high detail.
COMBOS = (
    ("watercolor", "oil", "pencil"),
    ("oil", "watercolor", "ink_outlines"),
    ("impressionist", "watercolor", "pencil"),
    ("paint_daubs", "crystallize", "ink_outlines"),
    ("soft_glow", "watercolor", "accented_edges"),
    ("cubism", "oil", "pencil"),
    ("pointillize", "impressionist", NO_FILTER),
    ("watercolor", "cartoon", "ink_outlines"),
    ("apply_canvas", "oil", "angled_strokes"),
    ("crystallize", "watercolor", "pencil"),
    ("oil", "value_propagate", "ink_outlines"),
    ("stylization", "watercolor", "pencil_sketch"),
    ("soft_glow", "pointillize", "pencil"),
    ("paint_daubs", "impressionist", "cartoon"),
    ("watercolor", "newsprint", "ink_outlines"),
    ("watercolor", "angled_strokes", "pencil"),
)
LABEL_HEIGHT = 22


def preview_size(rgb: np.ndarray, long_side: int) -> np.ndarray:
    """``rgb`` at most ``long_side`` pixels on its longer side (area-averaged), at least 8 on each."""
    return cv2.resize(rgb, fitted_size(rgb.shape, long_side, smallest=8), interpolation=cv2.INTER_AREA)


LABEL_FONT = cv2.FONT_HERSHEY_SIMPLEX


def label_scale(texts: Sequence[str], width: int) -> float:
    """One font scale for every label of a sheet: the largest (up to 0.45) at which the longest fits ``width``."""
    widest = max(cv2.getTextSize(text, LABEL_FONT, 1.0, 1)[0][0] for text in texts)
    return min(0.45, (width - 8) / max(1, widest))


def labelled(rgb: np.ndarray, text: str, scale: float) -> np.ndarray:
    """The picture with ``text`` written in a white strip under it."""
    strip = np.full((LABEL_HEIGHT, rgb.shape[1], 3), 255, np.uint8)
    cv2.putText(strip, text, (4, LABEL_HEIGHT - 7), LABEL_FONT, scale, (25, 25, 25), 1, cv2.LINE_AA)
    return np.vstack([rgb, strip.astype(np.float32) / 255.0])


def labelled_all(pictures: Sequence[np.ndarray], texts: Sequence[str]) -> list[np.ndarray]:
    """Each picture labelled with its text, all in one font size."""
    scale = label_scale(texts, min(p.shape[1] for p in pictures))
    return [labelled(picture, text, scale) for picture, text in zip(pictures, texts)]


def grid(cells: Sequence[np.ndarray], columns: int, gap: int = 6) -> np.ndarray:
    h, w = cells[0].shape[:2]
    rows = -(-len(cells) // columns)
    sheet = np.ones((rows * (h + gap) + gap, columns * (w + gap) + gap, 3), np.float32)
    for i, cell in enumerate(cells):
        y, x = gap + (i // columns) * (h + gap), gap + (i % columns) * (w + gap)
        sheet[y:y + h, x:x + w] = cell
    return sheet


def thumbnail_lengths(name: str, small: np.ndarray, rgb: np.ndarray) -> dict:
    """Filter ``name``'s lengths in pixels of ``small``, a thumbnail of ``rgb``: the marks of ``rgb``'s own
    render, shrunk with it (on the thumbnail itself their size floor would make them huge)."""
    spec = filters.get(name)
    lengths = scale_lengths(spec.params, spec.defaults(), small.shape, preview_of=rgb.shape)
    return {p.name: lengths[p.name] for p in spec.params if p.length}


def filter_sheet(rgb: np.ndarray, long_side: int = 320, columns: int = 5, progress: Callable[[int, int, str], None] | None = None) -> np.ndarray:
    """The photo and every registered filter applied to it, labelled."""
    small = preview_size(rgb, long_side)
    names = sorted(filters.FILTERS)
    pictures = [small]
    for i, name in enumerate(names):
        if progress:
            progress(i, len(names), name)
        pictures.append(filters.apply(name, small, thumbnail_lengths(name, small, rgb), pixel_lengths=True))
    return grid(labelled_all(pictures, ["photo", *names]), columns)


def combo_sheet(rgb: np.ndarray, combos: Sequence[Sequence[str]] = COMBOS, long_side: int = 320, columns: int = 4,
                progress: Callable[[int, int, str], None] | None = None) -> np.ndarray:
    """A design gallery: one real preview render of the pipeline per filter combination."""
    small = preview_size(rgb, long_side)
    usable = [c for c in combos if all(n == NO_FILTER or n in filters.FILTERS for n in c)]
    executor = Executor()  # shared: the detail map and segmentation are computed once
    pictures = []
    for i, combo in enumerate(usable):
        if progress:
            progress(i, len(usable), " + ".join(combo))
        graph = standard_graph(combo)
        for level, name in enumerate(combo):
            if name != NO_FILTER:
                graph.nodes[f"paint{level}"].params.update(thumbnail_lengths(name, small, rgb), **{PIXEL_LENGTHS.name: True})
        pictures.append(executor.run(graph, small, preview=True).output)
    return grid(labelled_all(pictures, [" / ".join(combo) for combo in usable]), columns)
