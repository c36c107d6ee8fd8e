"""A node graph as a document: nodes with parameters and links, saved as a versioned JSON preset.

Preset format (``version`` 1)::

    {"format": "mixmedia.graph", "version": 1, "name": "...", "description": "...",
     "nodes": [{"id": "detail", "type": "detail_map", "params": {"levels": 4},
                "inputs": {"image": "photo.image"}, "location": [200, 0]}, ...]}

An input is linked as ``"<node id>.<output name>"``. Parameters left out take their defaults;
``location`` (the node's place in an editor) is optional; ``"muted": true`` bypasses a node as
Blender does: each output passes on its node's first linked input of the same type, or nothing.
Loading validates the whole graph and reports every problem at once; nothing in a preset is ever
executed as code.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from graphlib import CycleError, TopologicalSorter
from pathlib import Path
from typing import Any

from ..engine.errors import MixmediaError
from ..engine.params import resolve
from .node_types import NODE_TYPES, NodeType

FORMAT = "mixmedia.graph"
VERSION = 1
#: What a node id may be: a name of letters, digits, _ or -, not starting with a digit or -.
NODE_ID = r"[A-Za-z_][A-Za-z0-9_\-]*"
_NODE_ID = re.compile(NODE_ID)


@dataclass
class Node:
    id: str
    type: str
    params: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, tuple[str, str]] = field(default_factory=dict)  # input name -> (node id, output name)
    location: tuple[float, float] | None = None
    muted: bool = False


@dataclass
class Graph:
    nodes: dict[str, Node] = field(default_factory=dict)
    name: str = ""
    description: str = ""

    def add(self, id: str, type: str, params: dict | None = None, location=None, **inputs: str) -> Node:
        """Add a node; each keyword links an input to ``"node.output"``."""
        node = Node(id, type, dict(params or {}), {k: tuple(v.split(".", 1)) for k, v in inputs.items()}, location)
        self.nodes[id] = node
        return node

    def output_node(self) -> Node:
        outputs = [n for n in self.nodes.values() if "output" in NODE_TYPES[n.type].tags]
        if len(outputs) != 1:
            raise MixmediaError(f"graph {self.name!r}: needs exactly one Output node, has {len(outputs)}")
        if outputs[0].muted:
            raise MixmediaError(f"graph {self.name!r}: the Output node {outputs[0].id!r} is muted, so there is no result")
        return outputs[0]

    def source(self, link: tuple[str, str]) -> tuple[str, str] | None:
        """Where the value on ``link`` (node id, output) comes from once muted nodes pass their
        inputs on: an output of a node that runs, or None if a muted node passes nothing on.
        (The walk stops at a node that is missing or of an unknown type: validation reports those.)"""
        seen = set()
        node = self.nodes.get(link[0])
        while node is not None and node.muted and node.type in NODE_TYPES and link not in seen:
            seen.add(link)
            passed = NODE_TYPES[node.type].pass_through(link[1], node.inputs)
            if passed not in node.inputs:
                return None
            link = node.inputs[passed]
            node = self.nodes.get(link[0])
        return link

    def order(self) -> list[str]:
        """Node ids in an order where every node comes after the nodes that feed it."""
        sorter = TopologicalSorter({n.id: {src for src, _ in n.inputs.values()} for n in self.nodes.values()})
        try:
            return list(sorter.static_order())
        except CycleError as error:
            cycle = " → ".join(error.args[1])
            raise MixmediaError(f"graph {self.name!r}: the links form a cycle: {cycle}") from None

    def validate(self) -> None:
        """Check the whole graph; raise one MixmediaError listing every problem found."""
        problems = []
        for node in self.nodes.values():
            problems += _node_problems(self, node)
        if not problems:
            try:
                self.order()
                self.output_node()
            except MixmediaError as error:
                problems.append(str(error).split(": ", 1)[1])
        if problems:
            where = f"graph {self.name!r}" if self.name else "graph"
            raise MixmediaError(f"{where}: " + "; ".join(problems))

    def resolved_params(self, node_id: str) -> dict[str, Any]:
        node = self.nodes[node_id]
        return resolve(NODE_TYPES[node.type].params, node.params, f"node {node.id!r}")

    def to_dict(self) -> dict:
        nodes = []
        for node in self.nodes.values():
            entry: dict[str, Any] = {"id": node.id, "type": node.type, "params": dict(node.params)}
            if node.inputs:
                entry["inputs"] = {k: f"{a}.{b}" for k, (a, b) in node.inputs.items()}
            if node.location is not None:
                entry["location"] = [round(float(v), 1) for v in node.location]
            if node.muted:
                entry["muted"] = True
            nodes.append(entry)
        return {"format": FORMAT, "version": VERSION, "name": self.name, "description": self.description, "nodes": nodes}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2) + "\n"


def _node_problems(graph: Graph, node: Node) -> list[str]:
    where = f"node {node.id!r}"
    node_type: NodeType | None = NODE_TYPES.get(node.type)
    if node_type is None:
        return [f"{where}: unknown node type {node.type!r}"]
    problems = []
    try:
        resolve(node_type.params, node.params, where)
    except MixmediaError as error:
        problems.append(str(error))
    for name in node.inputs:
        if node_type.input(name) is None:
            problems.append(f"{where}: no input named {name!r} (inputs: {', '.join(s.name for s in node_type.inputs) or 'none'})")
    for socket in node_type.inputs:
        link = node.inputs.get(socket.name)
        if link is None:
            if socket.required and not node.muted:  # a muted node does not run
                problems.append(f"{where}: required input {socket.name!r} is not linked")
            continue
        source = graph.nodes.get(link[0])
        if source is None:
            problems.append(f"{where}: input {socket.name!r} is linked to a missing node {link[0]!r}")
            continue
        source_type = NODE_TYPES.get(source.type)
        if source_type is None:
            continue
        output = source_type.output(link[1])
        if output is None:
            problems.append(f"{where}: input {socket.name!r} is linked to {link[0]}.{link[1]}, which is not an output of {source.type!r}")
        elif output.type != socket.type:
            problems.append(f"{where}: input {socket.name!r} takes {socket.type.name}, but {link[0]}.{link[1]} gives {output.type.name}")
        elif socket.required and not node.muted and graph.source(link) is None:
            problems.append(f"{where}: input {socket.name!r} is linked to {link[0]}.{link[1]}, but that node is muted and passes "
                            f"nothing on to it (no linked input of type {output.type.name} upstream)")
    return problems


def from_dict(data: Any, source: str = "preset") -> Graph:
    """Build and validate a graph from a parsed preset; every error names ``source``."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise MixmediaError(f"{source}: not a mixmedia graph (expected \"format\": \"{FORMAT}\")")
    version = data.get("version")
    if type(version) is not int or version != VERSION:  # not True, which == 1 in Python
        raise MixmediaError(f"{source}: unknown format version {json.dumps(version, default=str)[:20]} (this mixmedia reads version {VERSION})")
    entries = data.get("nodes")
    if not isinstance(entries, list):
        raise MixmediaError(f"{source}: \"nodes\" must be a list")
    name, description = data.get("name", ""), data.get("description", "")
    if not isinstance(name, str) or not isinstance(description, str):
        raise MixmediaError(f"{source}: \"name\" and \"description\" must be strings")
    graph = Graph(name=name, description=description)
    for position, entry in enumerate(entries):
        node = _node_from_dict(entry, f"{source}: node #{position + 1}")
        if node.id in graph.nodes:
            raise MixmediaError(f"{source}: two nodes are called {node.id!r}")
        graph.nodes[node.id] = node
    try:
        graph.validate()
    except MixmediaError as error:
        raise MixmediaError(f"{source}: {error}") from None
    return graph


def _node_from_dict(entry: Any, where: str) -> Node:
    if not isinstance(entry, dict):
        raise MixmediaError(f"{where} must be an object")
    node_id, node_type = entry.get("id"), entry.get("type")
    if not isinstance(node_id, str) or not _NODE_ID.fullmatch(node_id):
        raise MixmediaError(f"{where}: \"id\" must be a name of letters, digits, _ or -, got {node_id!r}")
    if not isinstance(node_type, str):
        raise MixmediaError(f"{where} ({node_id}): \"type\" must be a string")
    params, inputs = entry.get("params", {}), entry.get("inputs", {})
    if not isinstance(params, dict) or not isinstance(inputs, dict):
        raise MixmediaError(f"{where} ({node_id}): \"params\" and \"inputs\" must be objects")
    links = {}
    for name, link in inputs.items():
        if not isinstance(link, str) or "." not in link:
            raise MixmediaError(f"{where} ({node_id}): input {name!r} must be linked as \"node.output\", got {link!r}")
        links[name] = tuple(link.split(".", 1))
    location = entry.get("location")
    if location is not None:
        if not (isinstance(location, list) and len(location) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in location)):
            raise MixmediaError(f"{where} ({node_id}): \"location\" must be [x, y]")
        location = (float(location[0]), float(location[1]))
    muted = entry.get("muted", False)
    if not isinstance(muted, bool):
        raise MixmediaError(f"{where} ({node_id}): \"muted\" must be true or false, got {muted!r}")
    return Node(node_id, node_type, dict(params), links, location, muted)


def loads(text: str, source: str = "preset") -> Graph:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise MixmediaError(f"{source}: JSON syntax error at line {error.lineno}, column {error.colno}: {error.msg}") from None
    except RecursionError:
        raise MixmediaError(f"{source}: the JSON is nested too deeply to be a preset") from None
    except ValueError as error:  # an integer literal of more than 4300 digits
        raise MixmediaError(f"{source}: not a preset ({str(error).split(';')[0]})") from None
    try:
        return from_dict(data, source)
    except RecursionError:
        raise MixmediaError(f"{source}: a value in the preset is nested too deeply") from None


def load(path: str | Path) -> Graph:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MixmediaError(f"{path}: no such preset file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise MixmediaError(f"{path}: cannot read the preset ({error.__class__.__name__})") from None
    return loads(text, str(path))
