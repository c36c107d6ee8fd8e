"""mixmedia's node graphs: the node catalogue, graph documents (JSON presets) and the executor.

>>> from mixmedia import nodes
>>> graph = nodes.load_preset("default")            # or nodes.load("my.json")
>>> result = nodes.Executor().run(graph, rgb)       # result.output, result.results[node_id]
>>> nodes.render_batch(graph, photos, "renders/", client=None, workers=2)   # a batch, on Dask with workers > 1

Each name is imported on first use (PEP 562), so ``mixmedia --help`` loads none of the engine.
"""

from __future__ import annotations

import importlib

#: name -> the module of this package it is defined in
_HOMES = {
    "BatchResult": "apps.batch", "RenderOptions": "apps.batch", "render_batch": "apps.batch",
    "Executor": "executor", "RunResult": "executor",
    "FORMAT": "graph", "VERSION": "graph", "Graph": "graph", "Node": "graph", "from_dict": "graph", "load": "graph", "loads": "graph",
    "DEFAULT_FILTERS": "presets", "load_preset": "presets", "preset_names": "presets", "standard_graph": "presets",
    "NODE_TYPES": "node_types",
    "CATEGORIES": "declaration", "NodeType": "declaration", "Socket": "declaration", "declare": "declaration", "register": "declaration",
    "unregister": "declaration",
    "SOCKET_TYPES": "sockets", "LevelMap": "sockets",
}
_SUBMODULES = ("apps", "catalog", "declaration", "executor", "fingerprints", "graph", "host_api", "node_types", "pictures",
               "presets", "schema", "sockets")


def __getattr__(name: str):
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOMES, *_SUBMODULES})


def run(graph, rgb, progress=None):
    """Run ``graph`` once on ``rgb`` (float32 H×W×3) with a fresh executor; its RunResult."""
    from .executor import Executor

    return Executor().run(graph, rgb, progress)


__all__ = ["BatchResult", "CATEGORIES", "DEFAULT_FILTERS", "Executor", "FORMAT", "Graph", "LevelMap", "NODE_TYPES", "Node", "NodeType",
           "RenderOptions", "RunResult", "SOCKET_TYPES", "Socket", "VERSION", "declare", "from_dict", "load", "load_preset",
           "preset_names", "register", "render_batch", "standard_graph", "unregister"]
