"""mixmedia's node graphs: the node catalogue, graph documents (JSON presets) and the executor.

>>> from mixmedia import nodes
>>> graph = nodes.load_preset("default")            # or nodes.load("my.json")
>>> result = nodes.Executor().run(graph, rgb)       # result.output, result.results[node_id]
"""

from . import catalog  # noqa: F401  (registers the built-in node types)
from .executor import Executor, RunResult
from .graph import FORMAT, VERSION, Graph, Node, from_dict, load, loads
from .presets import DEFAULT_FILTERS, load_preset, preset_names, standard_graph
from .registry import CATEGORIES, NODE_TYPES, NodeType, Socket, declare, register, unregister
from .sockets import SOCKET_TYPES, LevelMap


def run(graph: Graph, rgb, progress=None) -> RunResult:
    """Run ``graph`` once on ``rgb`` (float32 H×W×3) with a fresh executor."""
    return Executor().run(graph, rgb, progress)


__all__ = ["CATEGORIES", "DEFAULT_FILTERS", "Executor", "FORMAT", "Graph", "LevelMap", "NODE_TYPES", "Node", "NodeType", "RunResult",
           "SOCKET_TYPES", "Socket", "VERSION", "declare", "from_dict", "load", "load_preset", "loads", "preset_names", "register",
           "run", "standard_graph", "unregister"]
