"""Time every registered filter at a few image sizes against a reference measured in the same run.

    python bench/filters.py [--sizes 1,12] [--repeat 3] [--only NAME,...]

The photo is skimage's astronaut resized to each size (in megapixels). The reference row is
``cv2.GaussianBlur`` with sigma 5 on the same image; "ratio" is a filter's time over the
reference's, which stays comparable between machines and loads. "floor" checks s/MP against the
speed floors of the filter library (0.5 s/MP; 1.5 s/MP for the stroke-based oil, impressionist and
pencil) at every size. On a busy machine the seconds grow with the load and the ratios much less:
read the floor together with the ratio column.
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np
from skimage import data
from timing import markdown_table, median_seconds

from mixmedia.engine.filters import FILTERS, apply

FLOOR_S_PER_MP = 0.5
FLOORS = {"oil": 1.5, "impressionist": 1.5, "pencil": 1.5}
REFERENCE = "reference: GaussianBlur σ5"


def photo(megapixels: float) -> np.ndarray:
    image = data.astronaut()
    side = int(round(np.sqrt(megapixels * 1e6)))
    return (cv2.resize(image, (side, side), interpolation=cv2.INTER_CUBIC) / 255.0).astype(np.float32)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,12", help="image sizes in megapixels, comma-separated")
    parser.add_argument("--repeat", type=int, default=3, help="runs per measurement (the median is shown)")
    parser.add_argument("--only", default="", help="comma-separated filter names (default: all)")
    args = parser.parse_args(argv)
    sizes = [float(s) for s in args.sizes.split(",")]
    names = [n for n in args.only.split(",") if n] or sorted(FILTERS)
    unknown = sorted(set(names) - set(FILTERS))
    if unknown:
        parser.error(f"unknown filter(s): {', '.join(unknown)} (valid: {', '.join(sorted(FILTERS))})")

    seconds: dict[str, list[float]] = {REFERENCE: []}
    seconds.update({n: [] for n in names})
    timed_mp = []  # the megapixels actually timed (the side is rounded to whole pixels)
    for mp in sizes:
        rgb = photo(mp)
        timed_mp.append(rgb.shape[0] * rgb.shape[1] / 1e6)
        seconds[REFERENCE].append(median_seconds(lambda: cv2.GaussianBlur(rgb, (0, 0), 5.0), args.repeat))
        for name in names:
            seconds[name].append(median_seconds(lambda: apply(name, rgb), args.repeat))

    columns = [f"{mp:g} MP s" for mp in sizes] + [f"{mp:g} MP s/MP" for mp in sizes] + [f"{mp:g} MP ratio" for mp in sizes]
    rows = []
    for name, times in seconds.items():
        per_mp = [t / mp for t, mp in zip(times, timed_mp)]
        ratios = [t / r for t, r in zip(times, seconds[REFERENCE])]
        cells = [f"{t:.3f}" for t in times] + [f"{s:.3f}" for s in per_mp] + [f"{r:.1f}" for r in ratios]
        verdict = "" if name == REFERENCE else ("pass" if max(per_mp) <= FLOORS.get(name, FLOOR_S_PER_MP) else "FAIL")
        rows.append([name, *cells, verdict])
    print(markdown_table(["filter", *columns, "target"], rows))


if __name__ == "__main__":
    main()
