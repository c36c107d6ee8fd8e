"""How big Blender draws a Mixed Media node, and a layout of a graph in which no two nodes overlap.

Headless, ``node.dimensions`` is 0 (nothing is drawn), so a node's size is estimated the way Blender
(4.2 to 5.x) lays a Python node out: its header, a row per socket, a row per drawn button row (the
View row, the Image node's image chooser, one per parameter) and the preview picture. The constants
are editor units at UI scale 1, measured with ``node.dimensions`` in a real Blender 4.3.2 window
(tests/test_blender_window.py checks every node type against them). This module imports no bpy.
"""

from __future__ import annotations

import math
from typing import Iterable

from mixmedia.nodes import NodeType

from .names import IMAGE_INPUT

#: Header and the padding above the first and below the last row.
FRAME_HEIGHT = 29.0
SOCKET_HEIGHT = 24.0
BUTTON_ROW_HEIGHT = 26.0
#: The Image node's image chooser (template_ID) is a little taller than a property row.
IMAGE_CHOOSER_HEIGHT = 29.0
#: The node's result, drawn with ``template_icon(scale=PREVIEW_SCALE)``: a square of PREVIEW_SCALE units.
PREVIEW_SCALE = 6.0
PREVIEW_HEIGHT = PREVIEW_SCALE * 20.0 + 11.0
#: ``node.dimensions`` is 1/24 wider than the node's ``width`` (measured: 145.8 for 140, 177.1 for 170).
WIDTH_SCALE = 1.05
#: Average advance of Blender's UI font (11 pt at scale 1) per character, and what a field adds around its text.
CHAR_WIDTH = 6.2
FIELD_PADDING = 36.0
#: Around a menu's title, and around a menu's value (which also holds the menu's arrow).
MENU_LABEL_PADDING, MENU_PADDING = 12.0, 28.0
MIN_WIDTH, MAX_WIDTH = 140.0, 300.0
IMAGE_NODE_WIDTH = 220.0
#: Free space kept between two columns and between two nodes of a column.
GAP_X, GAP_Y = 60.0, 30.0


def value_text(param) -> str:
    """The widest text Blender shows for the parameter's value (its default, its longest choice)."""
    if param.kind == "float":
        return f"{param.default:.3f}"
    if param.kind == "choice":
        return max((c.replace("_", " ").capitalize() for c in param.choices), key=len)
    return str(param.default)  # a string: its default (a file path's is empty)


def node_width(node_type: NodeType) -> float:
    """A width at which every label of the node is drawn whole: its title, each "Title: value" field, and
    each menu (drawn as the title on one half of the row and the menu on the other)."""
    widths = [len(node_type.label + "    ") * CHAR_WIDTH]  # the header also holds the collapse arrow
    for param in node_type.params:
        if param.kind == "choice":
            widths.append(2 * max(len(param.title) * CHAR_WIDTH + MENU_LABEL_PADDING, len(value_text(param)) * CHAR_WIDTH + MENU_PADDING))
        else:
            widths.append(len(f"{param.title}: {value_text(param)}") * CHAR_WIDTH)
    widest = max(widths) + FIELD_PADDING
    minimum = IMAGE_NODE_WIDTH if node_type.id == IMAGE_INPUT else MIN_WIDTH
    return float(min(MAX_WIDTH, max(minimum, 10 * math.ceil(widest / 10))))


def button_rows(node_type: NodeType) -> int:
    """Rows that ``draw_buttons`` draws besides the Image node's chooser: the View row and one per parameter."""
    return 1 + len(node_type.params)


def node_height(node_type: NodeType, preview: bool = True) -> float:
    sockets = len(node_type.inputs) + len(node_type.outputs)
    height = FRAME_HEIGHT + SOCKET_HEIGHT * sockets + BUTTON_ROW_HEIGHT * button_rows(node_type)
    if node_type.id == IMAGE_INPUT:
        height += IMAGE_CHOOSER_HEIGHT
    return height + (PREVIEW_HEIGHT if preview else 0.0)


def node_size(node_type: NodeType, width: float | None = None, preview: bool = True) -> tuple[float, float]:
    """(width, height) as drawn, ``width`` being the node's own (default: the node type's)."""
    return (width if width is not None else node_width(node_type)) * WIDTH_SCALE, node_height(node_type, preview)


def arrange(boxes: dict[str, tuple[float, float, float, float]]) -> dict[str, tuple[float, float]]:
    """Top-left corners (Blender's ``node.location``) at which no two boxes ``(x, y, width, height)`` overlap.

    The arrangement keeps the given one's reading order and moves nodes only as far as needed: nodes
    whose left edges lie within half a column width of each other form a column; a column moves right
    until it clears the one before it, and within a column each node moves down until it clears the
    node above. Boxes that do not overlap keep their place. O(n log n).
    """
    columns: list[list[str]] = []
    column_left = column_width = 0.0
    for key in sorted(boxes, key=lambda k: (boxes[k][0], -boxes[k][1])):
        x, _, width, _ = boxes[key]
        if columns and x < column_left + column_width / 2:
            columns[-1].append(key)
            column_width = max(column_width, width)
        else:
            columns.append([key])
            column_left, column_width = x, width
    placed: dict[str, tuple[float, float]] = {}
    right_edge = -math.inf
    for column in columns:
        left = min(boxes[k][0] for k in column)
        shift = max(0.0, right_edge + GAP_X - left)
        bottom = math.inf
        for key in sorted(column, key=lambda k: -boxes[k][1]):
            x, y, _, height = boxes[key]
            y = min(y, bottom - GAP_Y)
            placed[key] = (x + shift, y)
            bottom = y - height
        right_edge = max(placed[k][0] + boxes[k][2] for k in column)
    return placed


def overlapping(boxes: Iterable[tuple[str, float, float, float, float]]) -> list[tuple[str, str]]:
    """Pairs of ``(name, x, y, width, height)`` boxes (y the top edge, growing upwards) that overlap."""
    items = sorted(boxes, key=lambda b: b[1])
    pairs = []
    for i, (name, x, y, width, height) in enumerate(items):
        for other, x2, y2, _, height2 in items[i + 1:]:
            if x2 >= x + width:
                break
            if y2 > y - height and y > y2 - height2:
                pairs.append((name, other))
    return pairs
