"""Face benchmark: face_mask at 1 MP against one OpenCV cascade scan of the same image, and the
detector's rates on all 200 lfw_subset crops.

    python bench/face.py [--runs 3]

Prints a table of medians (and the floor, the fastest run) with the ratio to the reference.
"""

from __future__ import annotations

import argparse
import warnings

import cv2
import numpy as np
from skimage import data
from timing import markdown_table, time_runs

from mixmedia.engine.face import detect_faces, face_mask
from mixmedia.engine.face.detect import CASCADES, smallest_face

FLOOR_LIMIT = 1.5  # seconds for face_mask at 1 MP


def lfw_rates() -> tuple[float, float]:
    """False-negative and false-positive rates on lfw_subset (faces 0–99, non-faces 100–199)."""
    found = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # grey crops: the colour model is skipped
        for crop in data.lfw_subset():
            big = cv2.resize(crop.astype(np.float32), (75, 75), interpolation=cv2.INTER_CUBIC)
            image = np.clip(cv2.copyMakeBorder(big, 12, 12, 12, 12, cv2.BORDER_REPLICATE), 0, 1)
            found.append(len(detect_faces(image)) > 0)
    found = np.array(found)
    return 1 - found[:100].mean(), found[100:].mean()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()

    image = cv2.resize(data.astronaut().astype(np.float32) / 255, (1000, 1000), interpolation=cv2.INTER_CUBIC)
    grey = cv2.cvtColor((image * 255).astype(np.uint8), cv2.COLOR_RGB2GRAY)
    cascade = cv2.CascadeClassifier(f"{cv2.data.haarcascades}{CASCADES[0]}.xml")
    side = smallest_face(grey.shape, 0.01)
    face_mask(image)  # load the cascades once, outside the timing

    reference = time_runs(lambda: cascade.detectMultiScale(grey, 1.1, 3, minSize=(side, side)), args.runs)
    ours = time_runs(lambda: face_mask(image), args.runs)

    print(f"1000×1000 astronaut, {args.runs} runs\n")
    print(markdown_table(["what", "median s", "fastest s", "× reference"],
                         [[name, f"{t.median:.3f}", f"{t.floor:.3f}", f"{t.median / reference.median:.1f}"] for name, t in
                          [("reference: 1 cascade detectMultiScale", reference), ("face_mask (3 cascades, MDL, GrabCut)", ours)]]))
    print()
    verdict = "ok" if ours.floor <= FLOOR_LIMIT else "TOO SLOW"
    print(f"- fastest {ours.floor:.3f} s, target {FLOOR_LIMIT} s: {verdict}")

    rates = time_runs(lfw_rates, 1)
    fn, fp = rates.result
    print(f"- lfw_subset 200 crops (75 px + 12 px pad): false negatives {fn:.1%}, false positives {fp:.1%} "
          f"({rates.floor:.1f} s)")


if __name__ == "__main__":
    main()
