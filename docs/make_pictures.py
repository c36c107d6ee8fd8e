"""Regenerate the README's pictures: python docs/make_pictures.py (writes docs/*.jpg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from sklearn.datasets import load_sample_image

from mixmedia import engine, nodes
from mixmedia.engine.imageio import Picture
from mixmedia.nodes import gallery
from mixmedia.nodes.preview import to_picture
from mixmedia.nodes.registry import NODE_TYPES

HERE = Path(__file__).parent


def save(name: str, rgb: np.ndarray) -> None:
    engine.write(HERE / name, Picture(rgb))
    print(HERE / name)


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


def portrait() -> None:
    from skimage import data

    from mixmedia.nodes.cli import overlay
    from mixmedia.nodes.sockets import LEVELS

    photo = (data.astronaut() / 255.0).astype(np.float32)
    graph = nodes.load_preset("portrait")
    result = nodes.Executor().run(graph, photo)
    cells = [photo, overlay(photo, result.results["face"]["mask"]), to_picture(LEVELS, result.results["close"]["levels"]), result.output]
    labels = ["photo", "face mask", "levels (face in pink)", "portrait preset"]
    save("portrait.jpg", gallery.grid(gallery.labelled_all(cells, labels), 4))


def main() -> None:
    portrait()
    photo = (load_sample_image("china.jpg") / 255.0).astype(np.float32)
    graph = nodes.load_preset("default")
    result = nodes.Executor().run(graph, photo)
    save("demo.jpg", gallery.grid([photo, result.output], 2))
    save("stages.jpg", gallery.grid(stage_cells(graph, result, 300), 4))
    save("filters.jpg", gallery.filter_sheet(photo, long_side=240, columns=6))
    save("combos.jpg", gallery.combo_sheet(photo, long_side=240, columns=4))


if __name__ == "__main__":
    main()
