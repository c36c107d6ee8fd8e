"""Runs a graph in topological order, caching each node's outputs by its signature.

A node's signature hashes its type, its parameter values, any outside fingerprint it declares
(a file's size and mtime, the bound image's pixels) and — recursively — the signatures of the
nodes feeding it, with the output name. Nothing large is hashed twice: a change upstream changes
every signature below it, so after a parameter change only what lies downstream re-runs.
The cache holds the outputs of the last run (kept by reference; nodes never modify inputs).
A node with a ``prepare`` step also keeps its prepared state, keyed without its live parameters.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..engine.errors import MixmediaError
from .catalog import image_key
from .graph import Graph, Node
from .registry import NODE_TYPES, NodeType, RunContext

#: progress(done, total, node_id): called before each node runs and once at the end (node_id "").
Progress = Callable[[int, int, str], None]


@dataclass
class RunResult:
    output: np.ndarray  # the Output node's image
    results: dict[str, dict[str, Any]]  # node id -> {output name: value}
    ran: list[str]  # node ids evaluated in this run (the rest came from the cache)
    seconds: dict[str, float] = field(default_factory=dict)


class Executor:
    def __init__(self) -> None:
        self._cache: dict[str, dict[str, Any]] = {}  # outputs of the last run, by node signature
        self._states: dict[str, Any] = {}  # prepared states of the last run, by their own signature
        self.evaluations: Counter[str] = Counter()  # node id -> times its run function was called
        self.preparations: Counter[str] = Counter()  # node id -> times its prepare function was called

    def run(self, graph: Graph, image: np.ndarray | None = None, progress: Progress | None = None,
            images: dict[str, np.ndarray] | None = None, preview: bool = False) -> RunResult:
        """Evaluate ``graph`` with ``image`` bound to its Image nodes that have no path.

        ``images`` binds named images (e.g. painted level maps) for the nodes that ask for one by name;
        ``preview`` lets nodes trade exactness for speed (interactive work; a final render leaves it off).
        """
        graph.validate()
        context = RunContext(image, image_key(image) if image is not None else "", dict(images or {}), preview=preview)
        order = graph.order()
        signatures: dict[str, str] = {}
        results: dict[str, dict[str, Any]] = {}
        cache: dict[str, dict[str, Any]] = {}
        states: dict[str, Any] = {}
        ran, seconds = [], {}
        for done, node_id in enumerate(order):
            if progress:
                progress(done, len(order), node_id)
            node = graph.nodes[node_id]
            node_type = NODE_TYPES[node.type]
            params = graph.resolved_params(node_id)
            upstream = {name: (signatures[src], out) for name, (src, out) in node.inputs.items()}
            fingerprint = node_type.fingerprint(params, context) if node_type.fingerprint else ""
            signatures[node_id] = signature = _signature(node.type, params, fingerprint, upstream)
            state_key = _state_signature(node_type, params, fingerprint, upstream, states, self._states)
            outputs = self._cache.get(signature)
            if outputs is None:
                start = time.perf_counter()
                inputs = {name: results[src][out] for name, (src, out) in node.inputs.items()}
                outputs = self._evaluate(node, node_type, inputs, params, context, states, state_key)
                seconds[node_id] = time.perf_counter() - start
                ran.append(node_id)
            cache[signature] = results[node_id] = outputs
        self._cache, self._states = cache, states
        if progress:
            progress(len(order), len(order), "")
        source, name = graph.output_node().inputs["image"]
        return RunResult(results[source][name], results, ran, seconds)

    def _evaluate(self, node: Node, node_type: NodeType, inputs, params, context: RunContext, states: dict, state_key: str):
        try:
            if node_type.prepare:
                if state_key not in states:
                    fixed = {p.name: params[p.name] for p in node_type.params if not p.live}
                    states[state_key] = node_type.prepare(inputs, fixed, context)
                    self.preparations[node.id] += 1
                context.state = states[state_key]
            outputs = node_type.run(inputs, params, context)
        except MixmediaError as error:
            raise MixmediaError(f"node {node.id!r} ({node_type.label}): {error}") from None
        finally:
            context.state = None
        self.evaluations[node.id] += 1
        return outputs


def _state_signature(node_type: NodeType, params: dict, fingerprint: str, upstream: dict, states: dict, previous: dict) -> str:
    """The key of a node's prepared state (its params less the live ones); carries a kept state over."""
    if not node_type.prepare:
        return ""
    fixed = {p.name: params[p.name] for p in node_type.params if not p.live}
    key = _signature(node_type.id, fixed, "prepare:" + fingerprint, upstream)
    if key in previous:
        states[key] = previous[key]
    return key


def _signature(node_type: str, params: dict, fingerprint: str, inputs: dict) -> str:
    text = json.dumps([node_type, params, fingerprint, sorted(inputs.items())], sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()
