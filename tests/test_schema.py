"""The JSON Schema of presets (nodes/schema.py) agrees with loading, node type by node type."""

import copy
import json
import subprocess
import sys

import jsonschema
import pytest

from mixmedia import nodes
from mixmedia.engine.errors import MixmediaError
from mixmedia.nodes.schema import preset_schema

VALIDATOR = jsonschema.Draft202012Validator(preset_schema())


def loads_ok(document: dict) -> bool:
    try:
        nodes.from_dict(copy.deepcopy(document))
        return True
    except MixmediaError:
        return False


def documents() -> dict[str, dict]:
    portrait = nodes.standard_graph(["oil", "pencil"], face_filter="watercolor")
    muted = nodes.standard_graph(["oil", "pencil"])
    muted.nodes["paint0"].muted = muted.nodes["close"].muted = True
    muted.add("spare", "filter.oil").muted = True  # a muted node need not be linked
    named = {name: nodes.load_preset(name).to_dict() for name in nodes.preset_names()}
    return {**named, "portrait": portrait.to_dict(), "muted": muted.to_dict()}


def test_the_schema_is_valid_and_accepts_every_preset():
    jsonschema.Draft202012Validator.check_schema(preset_schema())
    for name, document in documents().items():
        assert loads_ok(document), name
        VALIDATOR.validate(document)


def edited(path: tuple, value) -> dict:
    """The default preset with one value set (a path of keys / node ids), or deleted (value None)."""
    document = nodes.load_preset("default").to_dict()
    target = document
    for key in path[:-1]:
        target = next(n for n in target if n["id"] == key) if isinstance(target, list) else target.setdefault(key, {})
    if value is None:
        target.pop(path[-1])
    else:
        target[path[-1]] = value
    return document


BAD = {
    "out of range": (("nodes", "color", "params", "alpha"), 1.5),
    "not a number": (("nodes", "cluster", "params", "count"), "three"),
    "not whole": (("nodes", "cluster", "params", "count"), 2.5),
    "number as bool": (("nodes", "close", "params", "pixel_lengths"), 1),
    "link to an output of another type": (("nodes", "fuse1", "inputs", "mask"), "detail.detail"),
    "id with a final newline": (("nodes", "detail", "id"), "detail\n"),
    "link with a final newline": (("nodes", "close", "inputs", "levels"), "cluster.levels\n"),
    "location of booleans": (("nodes", "detail", "location"), [True, False]),
    "name not a string": (("name",), 7),
    "unknown choice": (("nodes", "fuse1", "params", "method"), "quick"),
    "unknown parameter": (("nodes", "close", "params", "radios"), 3),
    "unknown input": (("nodes", "close", "inputs", "image"), "photo.image"),
    "link without output": (("nodes", "close", "inputs", "levels"), "cluster"),
    "missing required input": (("nodes", "fuse1", "inputs", "mask"), None),
    "unknown node type": (("nodes", "detail", "type"), "blur_everything"),
    "bad id": (("nodes", "detail", "id"), "1 detail"),
    "muted not a bool": (("nodes", "detail", "muted"), "yes"),
    "bad location": (("nodes", "detail", "location"), [1, 2, 3]),
    "format": (("format",), "something.else"),
    "version": (("version",), 2),
}


@pytest.mark.parametrize("case", list(BAD))
def test_the_schema_rejects_what_loading_rejects(case):
    document = edited(*BAD[case])
    assert not loads_ok(document)
    assert not VALIDATOR.is_valid(document)


GOOD = {
    "int given as a whole float": (("nodes", "cluster", "params", "count"), 3.0),
    "muted with its inputs gone": (("nodes", "close", "muted"), True),
    "extra key on a node": (("nodes", "detail", "comment"), "kept out of the graph"),
    "no location": (("nodes", "detail", "location"), None),
    "no name": (("name",), None),
}


@pytest.mark.parametrize("case", list(GOOD))
def test_the_schema_accepts_what_loading_accepts(case):
    document = edited(*GOOD[case])
    if case == "muted with its inputs gone":
        next(n for n in document["nodes"] if n["id"] == "close")["inputs"].clear()
        for reader in document["nodes"]:  # its reader takes the levels from the cluster node directly
            reader["inputs"] = {k: ("cluster.levels" if v == "close.levels" else v) for k, v in reader.get("inputs", {}).items()}
    assert loads_ok(document)
    VALIDATOR.validate(document)


@pytest.mark.parametrize("node_type", [t for t in nodes.NODE_TYPES.values() if t.params], ids=lambda t: t.id)
def test_every_parameter_bound_and_default_follow_the_declaration(node_type):
    def some_output(socket):
        return next(o.name for t in nodes.NODE_TYPES.values() for o in t.outputs if o.type == socket.type)

    inputs = {s.name: f"x.{some_output(s)}" for s in node_type.inputs if s.required}
    for param in node_type.params:
        entry = {"id": "n", "type": node_type.id, "params": {param.name: param.default}, "inputs": inputs}
        schema = preset_schema()["$defs"][node_type.id]
        assert jsonschema.Draft202012Validator(schema).is_valid(entry), param.name
        for bound, outside in ((param.max, 1), (param.min, -1)):
            if bound is not None:
                entry["params"][param.name] = bound + outside
                assert not jsonschema.Draft202012Validator(schema).is_valid(entry), param.name
                with pytest.raises(MixmediaError, match="out of range"):
                    param.check(bound + outside, "test")


def test_the_cli_prints_the_schema_and_writes_it_atomically(tmp_path):
    printed = subprocess.run([sys.executable, "-m", "mixmedia.nodes.apps.cli", "schema"], capture_output=True, text=True, check=True)
    assert json.loads(printed.stdout) == preset_schema()
    target = tmp_path / "mixmedia.schema.json"
    subprocess.run([sys.executable, "-m", "mixmedia.nodes.apps.cli", "schema", "-o", str(target)], check=True, capture_output=True)
    assert json.loads(target.read_text()) == preset_schema() and not list(tmp_path.glob("*.part"))
