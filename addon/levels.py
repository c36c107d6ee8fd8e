"""The paper's simple interface read from the tree it looks at: which node paints each detail level, and a level's
medium changed in place.

A level is found by the stage that fuses it: the Poisson Fuse whose mask comes from the Level Mask of level ``k``
takes level ``k``'s painting as its source; level 0's painting is the base of the lowest stage (below any stages
chained under it). A level's medium is the filter node that paints it ("none" when its painting is the photo itself,
or a muted filter node, which passes the photo on). Changing the medium swaps that node for a node of the other
filter, keeping its name, place, links and every setting the two filters share; "none" mutes it, keeping it all.
A tree not made of such stages has no levels here; Build makes the standard one.
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy

from mixmedia.nodes import NODE_TYPES
from mixmedia.nodes.host_api import FILTERS
from mixmedia.nodes.node_types import FILTER_PREFIX
from mixmedia.nodes.presets import DEFAULT_FILTERS, default_filters

from .convert import place_below, upstream
from .names import IMAGE_INPUT, PARAM_PREFIX, node_idname
from .state import building

#: The medium of a level painted by the photo itself.
NO_FILTER = "none"
#: The most levels the simple interface offers.
MAX_LEVELS = 8


@dataclass
class Level:
    """One detail level of a tree: the input socket its painting feeds, and the output socket that feeds it."""

    socket: object  # a Poisson Fuse's base or source input
    feed: object | None  # the output socket feeding it (through reroutes), or None

    @property
    def node(self):
        """The node painting the level, or None (unlinked)."""
        return self.feed.node if self.feed is not None else None

    @property
    def medium(self) -> str | None:
        """The filter painting the level, ``"none"`` for the photo itself or a muted filter, or None for another node."""
        node = self.node
        node_type = getattr(node, "mm_type", "")
        if node is None or node_type == IMAGE_INPUT:
            return NO_FILTER
        if node_type.startswith(FILTER_PREFIX) and node_type[len(FILTER_PREFIX):] in FILTERS:
            return NO_FILTER if node.mute else node_type[len(FILTER_PREFIX):]
        return None


def downstream(socket):
    """The input sockets ``socket`` feeds, through reroutes."""
    for link in socket.links:
        if link.is_muted:
            continue
        if link.to_node.bl_idname == "NodeReroute":
            yield from downstream(link.to_node.outputs[0])
        else:
            yield link.to_socket


def stages(tree) -> dict[int, object]:
    """Level number -> the Poisson Fuse node whose mask is that level's Level Mask."""
    found = {}
    for node in tree.nodes:
        if getattr(node, "mm_type", "") != "level_mask":
            continue
        for target in downstream(node.outputs["mask"]):
            if getattr(target.node, "mm_type", "") == "poisson_fuse" and target.identifier == "mask":
                found[node.mm_level] = target.node
    return found


def tree_levels(tree) -> list[Level]:
    """The tree's levels, lowest detail first; none if its stages are not levels 1, 2, … fused one after the other."""
    fused = stages(tree)
    if not fused or sorted(fused) != list(range(1, len(fused) + 1)):
        return []
    base = fused[1].inputs["base"]
    while (feed := upstream(base)) is not None and getattr(feed.node, "mm_type", "") == "poisson_fuse":
        base = feed.node.inputs["base"]
    sockets = [base] + [fused[k].inputs["source"] for k in sorted(fused)]
    return [Level(socket, upstream(socket)) for socket in sockets]


def level_titles(tree, count: int) -> list[str]:
    """What the sidebar calls each of ``count`` levels: Low, Level 2, …, High, and Face for the levels a Cluster node
    fed faces gives the faces (after its detail levels)."""
    cluster = next((n for n in tree.nodes if getattr(n, "mm_type", "") == "cluster"), None)
    detail = cluster.mm_count if cluster is not None and cluster.inputs["faces"].is_linked else count
    detail = min(detail, count)
    return ["Low" if k == 0 else "High" if k == detail - 1 else "Face" if k >= detail else f"Level {k + 1}" for k in range(count)]


def set_medium(tree, level: Level, medium: str) -> None:
    """Paint ``level`` with ``medium`` (a filter's name or "none"), changing its node in place."""
    node = level.node
    if medium == level.medium:
        return
    with building(tree):
        if medium == NO_FILTER:
            node.mute = True
        elif level.medium == NO_FILTER and getattr(node, "mm_type", "") == FILTER_PREFIX + medium:
            node.mute = False
        elif level.medium == NO_FILTER and getattr(node, "mm_type", "") in ("", IMAGE_INPUT):
            insert_filter(tree, level, FILTER_PREFIX + medium)
        else:
            swap_type(tree, node, FILTER_PREFIX + medium).mute = False


def insert_filter(tree, level: Level, type_id: str):
    """A new filter node painting ``level``, fed what fed the level (else the photo), placed among the other filters."""
    new = tree.nodes.new(node_idname(type_id))
    new.select = False
    painters = [n for n in tree.nodes if n != new and getattr(n, "mm_type", "").startswith(FILTER_PREFIX)]
    place_below(tree, painters[-1] if painters else level.socket.node, new)  # in the column of the other filters
    feed = level.feed or next((n.outputs["image"] for n in tree.nodes if getattr(n, "mm_type", "") == IMAGE_INPUT), None)
    if feed is not None:
        tree.links.new(feed, new.inputs["image"])
    tree.links.new(new.outputs["image"], level.socket)
    return new


def swap_type(tree, old, type_id: str):
    """Replace node ``old`` by a node of type ``type_id`` with its name, place, frame, links and shared settings."""
    new = tree.nodes.new(node_idname(type_id))
    new.parent = old.parent
    for attribute in ("location", "width", "label", "hide", "select", "mute"):
        setattr(new, attribute, getattr(old, attribute))
    copy_shared_params(old, new)
    new.mm_view = old.mm_view
    for old_sockets, new_sockets in ((old.inputs, new.inputs), (old.outputs, new.outputs)):
        for socket in old_sockets:
            counterpart = next((s for s in new_sockets if s.identifier == socket.identifier), None)
            for link in list(socket.links) if counterpart is not None else ():
                if socket.is_output:
                    tree.links.new(counterpart, link.to_socket)
                else:
                    tree.links.new(link.from_socket, counterpart)
    was_active, name = tree.nodes.active == old, old.name
    tree.nodes.remove(old)
    new.name = name
    if was_active:
        tree.nodes.active = new
    return new


def copy_shared_params(old, new) -> None:
    """The settings ``old`` was given that ``new``'s type has too (same name and kind, and a value it accepts)."""
    kinds = {param.name: param for param in NODE_TYPES[old.mm_type].params}
    for param in NODE_TYPES[new.mm_type].params:
        source = kinds.get(param.name)
        prop = PARAM_PREFIX + param.name
        if source is None or source.kind != param.kind or not old.is_property_set(prop):
            continue
        value = getattr(old, prop)
        if param.kind == "choice" and value not in param.choices:
            continue
        setattr(new, prop, value)  # Blender clamps it into the other filter's range


# --- the tree's properties of the simple interface -------------------------------------------------------------------


def interface_properties(filter_items) -> dict:
    """The tree's Levels and its filter menus, which show the tree (set: change it in place), and what was chosen for
    Build where the tree has no such levels. ``filter_items``: the menus' enum items, "none" and every filter."""
    props = {
        "levels": bpy.props.IntProperty(name="Levels", min=2, max=MAX_LEVELS, get=_get_levels, set=_set_levels,
                                        description="Number of detail levels, low to high (the tree's, until Build makes another)"),
        "mm_chosen_levels": bpy.props.IntProperty(name="Chosen Levels", options={"HIDDEN"},
                                                  description="Levels chosen to Build, if not the tree's (0: the tree's)"),
        "mm_chosen_filters": bpy.props.StringProperty(name="Chosen Filters", options={"HIDDEN"},
                                                      description="Filters chosen to Build for levels the tree has not (comma-separated)"),
    }
    for k in range(MAX_LEVELS):
        getter, setter = level_filter_accessors(k, filter_items)
        props[f"filter_{k}"] = bpy.props.EnumProperty(name=f"Level {k + 1}", items=filter_items, get=getter, set=setter,
                                                     description=f"Filter painting detail level {k + 1} (1 = lowest detail); "
                                                                 "choosing one changes the tree's node in place")
    return props


def _get_levels(tree) -> int:
    return tree.mm_chosen_levels or min(MAX_LEVELS, len(tree_levels(tree))) or len(DEFAULT_FILTERS)


def _set_levels(tree, value: int) -> None:
    tree.mm_chosen_levels = 0 if value == len(tree_levels(tree)) else value


def chosen_filter(tree, k: int) -> str:
    """The filter chosen for level ``k`` where the tree has no such level (by default the default look's)."""
    chosen = tree.mm_chosen_filters.split(",")
    return chosen[k] if k < len(chosen) and chosen[k] else default_filters(tree.levels)[min(k, tree.levels - 1)]


def choose_filter(tree, k: int, name: str) -> None:
    chosen = (tree.mm_chosen_filters.split(",") + [""] * MAX_LEVELS)[:MAX_LEVELS]
    chosen[k] = name
    tree.mm_chosen_filters = ",".join(chosen)


def level_filter_accessors(k: int, items):
    """The get and set of level ``k``'s filter menu: the medium of the tree's node painting level ``k`` (set: changed
    in place), else the filter chosen for Build."""
    numbers = {name: number for name, _, _, number in items}
    names = {number: name for name, number in numbers.items()}

    def get(tree) -> int:
        found = tree_levels(tree)
        medium = found[k].medium if k < len(found) else None
        return numbers[medium or chosen_filter(tree, k)]

    def set(tree, value: int) -> None:
        found = tree_levels(tree)
        if k < len(found) and found[k].medium is not None:
            set_medium(tree, found[k], names[value])
        choose_filter(tree, k, names[value])

    return get, set
