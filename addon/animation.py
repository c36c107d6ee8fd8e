"""Moving pictures from a .blend file: a tree of the file applied to the frames of a shot, coherent in time.

What ``python -m mixmedia.addon.render FILE.blend -i frames/ -o out/ --sequence --frame-range 10 20`` runs: the
tree becomes a graph, as for a photo, and the frames (image files in name order, or a video) go through
:func:`mixmedia.nodes.sequence.render_sequence` with coherence on, so a frame range of a Blender render or of
footage is painted as ``mixmedia render --sequence`` paints it.
"""

from __future__ import annotations

from pathlib import Path

from mixmedia.nodes import sequence


def render_tree_sequence(tree, inputs: list[str], output: str, frame_range: tuple[int, int] | None = None,
                         extension: str = "png") -> list[Path]:
    """Render frames ``frame_range`` (first, last; from 1) of ``inputs`` with ``tree`` into ``output`` (a folder or a
    video); the files written. Raises MixmediaError on bad input, with nothing written."""
    from .binding import absolute_paths, painted_images
    from .convert import tree_to_graph

    graph, _ = tree_to_graph(tree)
    graph.validate()
    absolute_paths(graph)
    return sequence.render_sequence(graph, inputs, output, frame_range=frame_range, extension=extension,
                                    images=painted_images(tree))
