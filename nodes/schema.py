"""The JSON Schema (draft 2020-12) of a preset, generated from the node declarations.

For editors and other tools: it says what :func:`~mixmedia.nodes.graph.from_dict` accepts node by
node — each type's parameters (type, default, range, choices, help) and its input sockets, each
linkable to the outputs of its socket type. What a schema cannot say (unique node ids, links
pointing at nodes that exist, cycles, one Output node and not muted, a muted node's readers getting
a value) is left to loading, which checks all of it.
"""

from __future__ import annotations

import re
from typing import Any

from ..engine.params import Param
from .graph import FORMAT, NODE_ID, VERSION
from .node_types import NODE_TYPES, NodeType, Socket


def whole(pattern: str) -> str:
    """A pattern the whole string must match; ``(?!\n)`` because Python's ``$`` (which tools such as
    the jsonschema package use) also matches before a final newline, ECMA's does not."""
    return f"^(?:{pattern})$(?!\n)"


def link_schema(socket: Socket) -> dict[str, Any]:
    """An input link: ``"<node id>.<output>"`` to an output of the socket's type."""
    outputs = sorted({o.name for t in NODE_TYPES.values() for o in t.outputs if o.type == socket.type})
    return {"type": "string", "pattern": whole(rf"{NODE_ID}\.(?:{'|'.join(map(re.escape, outputs))})"),
            "description": f"{socket.type.name}: {socket.help or socket.name}"}


def param_schema(param: Param) -> dict[str, Any]:
    """One parameter: its JSON type, default, range or choices, and help."""
    schema: dict[str, Any] = {"title": param.title, "description": param.help + param.unit, "default": param.default}
    if param.kind == "choice":
        schema["enum"] = list(param.choices)
    elif param.kind in ("float", "int"):
        schema["type"] = "number" if param.kind == "float" else "integer"
        schema.update({key: bound for key, bound in (("minimum", param.min), ("maximum", param.max)) if bound is not None})
    else:
        schema["type"] = {"bool": "boolean", "string": "string"}[param.kind]
    return schema


def node_schema(node_type: NodeType) -> dict[str, Any]:
    """One node of ``node_type``: its parameters and input links (required ones unless it is muted)."""
    inputs = {s.name: link_schema(s) for s in node_type.inputs}
    required = [s.name for s in node_type.inputs if s.required]
    schema: dict[str, Any] = {
        "title": node_type.label,
        "description": node_type.help,
        "type": "object",
        "required": ["id", "type"],
        "properties": {
            "id": {"type": "string", "pattern": whole(NODE_ID)},
            "type": {"const": node_type.id},
            "params": {"type": "object", "properties": {p.name: param_schema(p) for p in node_type.params}, "additionalProperties": False},
            "inputs": {"type": "object", "properties": inputs, "additionalProperties": False},
            "location": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
            "muted": {"type": "boolean", "description": "bypassed: each output passes on the first linked input of its type"},
        },
    }
    if required:  # a muted node does not run, so it may leave them unlinked
        schema["if"] = {"required": ["muted"], "properties": {"muted": {"const": True}}}
        schema["else"] = {"required": ["inputs"], "properties": {"inputs": {"required": required}}}
    return schema


def preset_schema() -> dict[str, Any]:
    """The whole preset document, one node schema per registered node type."""
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": f"mixmedia node graph, format version {VERSION}",
        "type": "object",
        "required": ["format", "version", "nodes"],
        "properties": {
            "format": {"const": FORMAT},
            "version": {"const": VERSION},
            "name": {"type": "string"},
            "description": {"type": "string"},
            "nodes": {"type": "array", "items": {"oneOf": [{"$ref": f"#/$defs/{t.id}"} for t in NODE_TYPES.values()]}},
        },
        "$defs": {t.id: node_schema(t) for t in NODE_TYPES.values()},
    }
