"""The standard mixed-media graph and the presets bundled in ``nodes/presets/``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping, Sequence

from ..engine.errors import MixmediaError
from . import graph as graphs
from .graph import Graph
from .node_types import FILTER_PREFIX

PRESET_DIR = Path(__file__).with_name("presets")
#: The paper's default look (its Figure 1), low → high detail: a watercolour ground, oil paint in between,
#: coloured-pencil cross-hatching where the detail is.
DEFAULT_FILTERS = ("watercolor", "oil", "pencil")
NO_FILTER = "none"
#: The default look's settings of its media, where they differ from the media's own defaults (each tuned alone, at
#: 1:1). Mixed, a medium is judged at full view beside the others: the watercolour ground granulates faintly (its own
#: deep tooth reads, seen whole, as grit on a clear sky or a blurred backdrop); the oil lays broader dabs and repaints
#: less of the photo's fine modelling (with its own defaults it retraces it, and the picture's centre reads as a
#: photo); the pencil draws broad, long strokes that read as drawn seen whole (with its own, the top level's strokes
#: are finer than a full view shows and it reads as the photo's own fine detail), rubs in less graphite and leaves more
#: of the lights as paper.
DEFAULT_LOOK = {
    "watercolor": {"granulation": 0.45},
    "oil": {"brush": 18.0, "detail": 0.2},
    "pencil": {"smudge": 0.1, "stroke_length": 60.0, "stroke_width": 5.0, "white": 0.8},
}
DEFAULT_PRESET = "default"


def default_filters(levels: int) -> list[str]:
    """DEFAULT_FILTERS spread over ``levels`` levels, low detail first."""
    if levels == 1:
        return [DEFAULT_FILTERS[0]]
    last = len(DEFAULT_FILTERS) - 1
    return [DEFAULT_FILTERS[round(i * last / (levels - 1))] for i in range(levels)]


def standard_graph(filter_names: Sequence[str] = DEFAULT_FILTERS, *, face_filter: str | None = None, alpha: float = 0.5,
                   name: str = "", description: str = "", look: Mapping[str, Mapping] | None = None) -> Graph:
    """Photo → detail map → cluster → close; one filter per level; staged Poisson fusion; colour mix.

    ``filter_names[k]`` paints level k (0 = lowest detail); ``"none"`` leaves the photo there.
    ``look`` gives a filter's parameters by its name (:data:`DEFAULT_LOOK`; by default each filter's own defaults).
    With ``face_filter`` the facial area is found first, kept out of the detail levels, painted
    with that filter and fused last.
    """
    from ..engine import filters

    if not filter_names:
        raise MixmediaError("a graph needs at least one level")
    for filter_name in (*filter_names, *([face_filter] if face_filter else [])):
        if filter_name != NO_FILTER:
            filters.get(filter_name)
    n = len(filter_names)
    looks = ", ".join(filter_names) + (f"; face: {face_filter}" if face_filter else "")
    g = Graph(name=name or "-".join(filter_names), description=description or f"{n} detail levels, low to high: {looks}")
    g.add("photo", "image_input", location=(0, 0))
    g.add("detail", "detail_map", location=(200, 200), image="photo.image")
    g.add("cluster", "cluster", {"count": n}, location=(400, 200), detail="detail.detail")
    if face_filter:
        g.add("face", "face_mask", location=(200, 400), image="photo.image")
        g.nodes["cluster"].inputs["faces"] = ("face", "faces")
        filter_names = (*filter_names, face_filter)
    g.add("close", "close", location=(600, 200), levels="cluster.levels")
    painted = []
    for k, filter_name in enumerate(filter_names):
        if filter_name == NO_FILTER:
            painted.append("photo.image")
        else:
            g.add(f"paint{k}", FILTER_PREFIX + filter_name, dict((look or {}).get(filter_name, {})),
                  location=(400, -200 * k - 100), image="photo.image")
            painted.append(f"paint{k}.image")
    result = painted[0]
    for k in range(1, len(filter_names)):
        g.add(f"mask{k}", "level_mask", {"level": k}, location=(800, 200 - 200 * k), levels="close.levels")
        g.add(f"fuse{k}", "poisson_fuse", location=(1000, -200 * k), base=result, source=painted[k], mask=f"mask{k}.mask")
        result = f"fuse{k}.image"
    g.add("color", "color_mix", {"alpha": alpha}, location=(1200, 0), filtered=result, original="photo.image")
    g.add("output", "output", location=(1400, 0), image="color.image")
    return g


def preset_names() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.json"))


def load_preset(name_or_path: str) -> Graph:
    """A bundled preset by name, or a preset file by path: a name ending in .json or holding a folder
    separator (``./mine`` for a file named ``mine``). A file in the current folder called like a
    bundled preset does not hide it."""
    if name_or_path.endswith(".json") or os.sep in name_or_path or "/" in name_or_path:
        return graphs.load(name_or_path)
    path = PRESET_DIR / f"{name_or_path}.json"
    if not path.is_file():
        raise MixmediaError(f"unknown preset {name_or_path!r} (bundled: {', '.join(preset_names())}; or give a .json file)")
    return graphs.load(path)
