"""Runs a graph in topological order, caching each node's outputs by its signature.

A node's signature hashes its type, its parameter values, any outside fingerprint it declares
(a file's size and mtime, the bound image's pixels) and — recursively — the signatures of the
nodes feeding it, with the output name. Nothing large is hashed twice: a change upstream changes
every signature below it, so after a parameter change only what lies downstream re-runs.
The cache holds the outputs of the last run (kept by reference; nodes never modify inputs), and
the memos nodes made of their expensive parts (see :meth:`Executor.memo`).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..engine.runtime import tiles
from ..engine.errors import MixmediaError
from ..engine.io.images import check_image
from . import overlap, spill
from .fingerprints import image_key
from .graph import Graph
from .node_types import NODE_TYPES, RunContext

#: progress(done, total, node_id): called before each node runs and once at the end (node_id "").
Progress = Callable[[int, int, str], None]


@dataclass
class RunResult:
    output: np.ndarray  # the Output node's image
    results: dict[str, dict[str, Any]]  # node id -> {output name: value}
    ran: list[str]  # node ids evaluated in this run (the rest came from the cache)
    seconds: dict[str, float] = field(default_factory=dict)

    def value(self, node_id: str, output: str) -> Any:
        """One output of one node, or a MixmediaError saying why there is none."""
        outputs = self.results.get(node_id)
        if outputs is None:
            raise MixmediaError(f"node {node_id!r} has no results from this run")
        if output not in outputs:
            raise MixmediaError(f"node {node_id!r} gave no output {output!r} in this run (it gave: {', '.join(outputs) or 'none'}; "
                                "a muted node passes nothing on to an output with no linked input of its type)")
        return outputs[output]


class Executor:
    def __init__(self) -> None:
        self._cache: dict[str, dict[str, Any]] = {}  # outputs of the last run, by node signature
        self._memos: dict[str, Any] = {}  # memos of the last run, by their key
        self._memo_keys: dict[str, list[str]] = {}  # node signature -> the memo keys its run made
        self.evaluations: Counter[str] = Counter()  # node id -> times its run function was called
        self.preparations: Counter[str] = Counter()  # node id -> times one of its memos was computed

    def run(self, graph: Graph, image: np.ndarray | None = None, progress: Progress | None = None,
            images: dict[str, np.ndarray] | None = None, preview: bool = False, retain: bool = True,
            targets: Sequence[str] = (), given: Mapping[str, dict[str, Any]] | None = None,
            around: Callable[[str, dict[str, Any], Callable[[dict[str, Any]], dict[str, Any]]], dict[str, Any]] | None = None,
            proxy_of: Sequence[int] | None = None) -> RunResult:
        """Evaluate ``graph`` with ``image`` bound to its Image nodes that have no path.

        Only the nodes the Output node (and the nodes named in ``targets``, e.g. one being viewed) depend
        on are run; the rest of the graph is validated but costs nothing.

        ``images`` binds named images (e.g. painted level maps) for the nodes that ask for one by name;
        ``preview`` lets nodes trade exactness for speed (interactive work; a final render leaves it off).
        ``proxy_of`` (the shape of a photo ``image`` is a reduced copy of) gives every node the lengths of that photo,
        shrunk, so the run shows that photo's render in small (:mod:`.proxy`).
        ``given`` fixes the outputs of some nodes (node id -> {output name: value}): they are not run, and what lies
        downstream sees those values (a sequence carries a level map fitted on earlier frames forward this way).
        ``around(node_id, inputs, run)`` gives what a node passes downstream in place of ``run(inputs)``, its own run
        (``run`` takes inputs of any size and keeps the arguments of the node's own, its lengths in pixels among them:
        a sequence paints a filter on crops of the frame where the frame is new, and carries the rest of the layer along
        the flow, this way); only with ``retain=False``, as nothing is cached under signatures that do not know of it.
        ``retain=False`` is for one-shot renders: nodes run in :func:`depth_first_order`, each result is
        let go once the last node that reads it has run, and nothing is cached, so a large image needs
        far less memory; ``results`` then holds only the Output node's source.
        """
        if around and retain:
            raise ValueError("around is for one-shot runs (retain=False)")
        graph.validate()
        if image is not None:
            check_image(image, "the photo")
        for name, picture in (images or {}).items():
            check_image(picture, f"image {name!r}")
        context = RunContext(image, image_key(image) if image is not None else "", dict(images or {}), preview=preview,
                             one_shot=not retain, proxy_of=tuple(proxy_of) if proxy_of else None)
        source, name = graph.output_node().inputs["image"]
        roots = [graph.output_node().id, *targets]
        needed = upstream_of(graph, roots)
        order = [node_id for node_id in graph.order() if node_id in needed] if retain else depth_first_order(graph, roots)
        run = _Run(self, graph, context, order, retain, given, around)
        run.readers[source] += 1  # the output itself is always kept
        if not retain and not around and overlap.allowed(context.image, graph):
            overlap.run_overlapped(order, graph, run.begin, run.end, progress)
        else:
            run.spilling = not retain and not around and spill.worth_it(context.image)
            try:
                for done, node_id in enumerate(order):
                    if progress:
                        progress(done, len(order), node_id)
                    job = run.begin(node_id)
                    if job is not None:
                        run.end(node_id, *job())
            except BaseException:
                if retain:  # stopped (Esc) or failed: what it finished is kept beside the last run's, for the next run
                    self._cache = {**self._cache, **run.cache}
                    self._memos.update(run.memos)
                    self._memo_keys.update(run.memo_keys)
                raise
        results, cache, memos, memo_keys, ran, seconds = run.results, run.cache, run.memos, run.memo_keys, run.ran, run.seconds
        spill.restore(results, [(node_id, name) for node_id, outputs in results.items() for name in outputs])
        self._cache, self._memos, self._memo_keys = (cache, memos, memo_keys) if retain else ({}, {}, {})
        if progress:
            progress(len(order), len(order), "")
        return RunResult(results[source][name], results, ran, seconds)

    def _spare_inputs(self, node, results: dict, readers: Counter, ran: list, context: RunContext) -> list:
        """The input arrays of a one-shot run's ``node`` that it may write over (see :func:`..engine.runtime.tiles.spare`):
        those it is the last reader of, made in this run by a node that ran, sharing no memory with anything
        still alive — another result, a bound image, a memo or a cached output of an earlier run."""
        links = list(node.inputs.values())
        kept = self._kept(context)
        spare = []
        for src, out in set(links):
            value = results[src].get(out)
            if src not in ran or readers[src] > sum(1 for s, _ in links if s == src) or not isinstance(value, np.ndarray):
                continue
            others = kept + [v for node_id, outputs in results.items() for name, v in outputs.items() if (node_id, name) != (src, out)]
            if not any(isinstance(other, np.ndarray) and np.may_share_memory(value, other) for other in others):
                spare.append(value)
        return spare

    def _kept(self, context: RunContext) -> list:
        """What stays alive beyond a run's results: the bound images, the memos and the cached outputs of earlier runs."""
        return [context.image, *context.images.values(), *self._memos.values(),
                *(value for outputs in self._cache.values() for value in outputs.values())]

    def _memoiser(self, node_id: str, node_type: str, upstream: dict, memos: dict, keys: list):
        def memo(label: str, compute: Callable[[], Any], inputs: Sequence[str] = (), params: Mapping | None = None) -> Any:
            """``compute()``, or its value from an earlier run with the same named inputs and params."""
            key = _signature(node_type, dict(params or {}), label, {name: upstream[name] for name in inputs})
            keys.append(key)
            if key not in memos:
                if key in self._memos:
                    memos[key] = self._memos[key]
                else:
                    memos[key] = compute()
                    self.preparations[node_id] += 1
            return memos[key]

        return memo


class _Run:
    """One run's bookkeeping: :meth:`begin` a node (its signature, and its outputs at once where it runs nothing, else the
    job that evaluates it), :meth:`end` it with the job's outputs. Both are called on the thread of
    :meth:`Executor.run`; only a job may run on another (:mod:`.overlap`)."""

    def __init__(self, executor: "Executor", graph: Graph, context: RunContext, order: list, retain: bool, given, around):
        self.executor, self.graph, self.context, self.retain, self.given, self.around = executor, graph, context, retain, given, around
        self.signatures: dict[str, str] = {}
        self.results: dict[str, dict[str, Any]] = {}
        self.cache: dict[str, dict[str, Any]] = {}
        self.memos: dict[str, Any] = {}
        self.memo_keys: dict[str, list[str]] = {}
        self.ran: list[str] = []
        self.seconds: dict[str, float] = {}
        self.readers = Counter(src for node_id in order for src, _ in graph.nodes[node_id].inputs.values())
        self.spilling = False  # whether images waiting for later nodes are kept on disk meanwhile (:mod:`.spill`)

    def begin(self, node_id: str) -> Callable[[], tuple[dict[str, Any], float]] | None:
        """The job that evaluates ``node_id`` (it returns the outputs and the seconds they took), or None when the
        node's outputs are known without one (muted, given, cached: then they are in place already)."""
        executor, graph, context, results = self.executor, self.graph, self.context, self.results
        node = graph.nodes[node_id]
        node_type = NODE_TYPES[node.type]
        if self.spilling:
            spill.restore(results, node.inputs.values())
        upstream = {name: (self.signatures[src], out) for name, (src, out) in node.inputs.items()}
        if node.muted:  # passes its inputs on, runs nothing
            self.signatures[node_id] = _signature(node.type, {}, "muted", upstream)
            self._keep(node_id, passed_on(node, node_type, results))
            return None
        if self.given and node_id in self.given:
            self.signatures[node_id] = _signature(node.type, {}, _given_key(self.given[node_id]), upstream)
            self._keep(node_id, self.given[node_id])
            return None
        params = graph.resolved_params(node_id)
        fingerprint = node_type.fingerprint(params, context) if node_type.fingerprint else ""
        fingerprint += f"@{context.proxy_of}" if context.proxy_of else ""
        self.signatures[node_id] = signature = _signature(node.type, params, fingerprint, upstream)
        outputs = None if self.around else executor._cache.get(signature)
        if outputs is not None:  # keep what the cached run memoised, for the next slider move
            self.memo_keys[signature] = executor._memo_keys.get(signature, [])
            self.memos.update((key, executor._memos[key]) for key in self.memo_keys[signature] if key in executor._memos)
            self._keep(node_id, outputs)
            return None
        keys = self.memo_keys[signature] = []
        if self.spilling:  # before the node's own working set is made: what only later nodes read goes to disk
            spill.spill_idle(results, set(node.inputs.values()), self.ran, executor._kept(context))
        own = replace(context, memo=executor._memoiser(node_id, node.type, upstream, self.memos if self.retain else {}, keys))
        inputs = {name: results[src][out] for name, (src, out) in node.inputs.items() if out in results[src]}
        spare = () if self.retain or self.around else executor._spare_inputs(node, results, self.readers, self.ran, context)
        arguments = node_type.arguments(params, inputs, context.proxy_of)
        run = lambda inputs: node_type.run(inputs, own, **arguments)
        around = self.around

        def job() -> tuple[dict[str, Any], float]:
            start = time.perf_counter()
            try:
                with tiles.spare(spare):
                    outputs = around(node_id, inputs, run) if around else run(inputs)
            except MixmediaError as error:
                raise MixmediaError(f"node {node_id!r} ({node_type.label}): {error}") from None
            return outputs, time.perf_counter() - start

        return job

    def end(self, node_id: str, outputs: dict[str, Any], seconds: float) -> None:
        self.seconds[node_id] = seconds
        self.executor.evaluations[node_id] += 1
        self.ran.append(node_id)
        self._keep(node_id, outputs)

    def _keep(self, node_id: str, outputs: dict[str, Any]) -> None:
        """The node's outputs among the run's results (and cached, when the run retains them); its inputs let go once
        nothing else will read them (when it does not)."""
        self.results[node_id] = outputs
        if self.retain:
            self.cache[self.signatures[node_id]] = outputs
        else:
            _release(self.results, self.graph.nodes[node_id].inputs.values(), self.readers)


def upstream_of(graph: Graph, node_ids: Sequence[str]) -> set[str]:
    """``node_ids`` and every node they read from, directly or not."""
    unknown = [node_id for node_id in node_ids if node_id not in graph.nodes]
    if unknown:
        raise MixmediaError(f"the graph has no node {unknown[0]!r}")
    needed, pending = set(), list(node_ids)
    while pending:
        node_id = pending.pop()
        if node_id not in needed:
            needed.add(node_id)
            pending.extend(src for src, _ in graph.nodes[node_id].inputs.values())
    return needed


def upstream_counts(graph: Graph) -> dict[str, int]:
    """Each node's ``len(upstream_of(graph, [node]))``, for all nodes at once: the sets as bits of an integer, made in
    topological order (raises on a cycle), so a big graph costs no walk per node."""
    bit = {node_id: 1 << index for index, node_id in enumerate(graph.nodes)}
    reach = {}
    for node_id in graph.order():
        bits = bit[node_id]
        for src, _ in graph.nodes[node_id].inputs.values():
            bits |= reach[src]
        reach[node_id] = bits
    return {node_id: bits.bit_count() for node_id, bits in reach.items()}


def depth_first_order(graph: Graph, roots: Sequence[str]) -> list[str]:
    """The nodes ``roots`` need, each right after the last of its inputs (a depth-first post-order).

    What a node makes is read soon after: of a fusion's three inputs, each is made just before it
    and the fusion lets them go, rather than every filter's painting waiting, alive, for the first
    fusion. The order ``graph.order()`` gives may hold all the layers at once. A node's inputs are
    visited the one with the most nodes upstream first (Sethi–Ullman's order): the long chain that
    makes a small mask runs before the one node that makes a large painting, not beside it.
    """
    upstream = upstream_counts(graph)
    order, seen = [], set()
    for root in roots:
        pending = [(root, False)]
        while pending:
            node_id, inputs_done = pending.pop()
            if inputs_done:
                order.append(node_id)
            elif node_id not in seen:
                seen.add(node_id)
                pending.append((node_id, True))
                sources = sorted(dict.fromkeys(src for src, _ in graph.nodes[node_id].inputs.values()),
                                 key=upstream.__getitem__, reverse=True)
                pending.extend((src, False) for src in reversed(sources))
    return order


def passed_on(node, node_type, results: dict) -> dict[str, Any]:
    """A muted node's outputs: each the value on its pass-through input, where that is linked and has one."""
    outputs = {}
    for socket in node_type.outputs:
        link = node.inputs.get(node_type.pass_through(socket.name, node.inputs))
        if link is not None and link[1] in results[link[0]]:
            outputs[socket.name] = results[link[0]][link[1]]
    return outputs


def _release(results: dict, links, readers: Counter) -> None:
    """Count down the readers of each linked node; drop a result nobody will read any more."""
    for src in {src for src, _ in links}:
        readers[src] -= sum(1 for s, _ in links if s == src)
        if readers[src] <= 0:
            results.pop(src, None)


def _given_key(outputs: dict[str, Any]) -> str:
    """Fingerprint of given outputs: the pixels of every array in them (a level map's labels included)."""
    keys = []
    for name, value in sorted(outputs.items()):
        array = value if isinstance(value, np.ndarray) else getattr(value, "labels", None)
        keys.append(f"{name}={image_key(array) if array is not None else repr(value)}:{getattr(value, 'count', '')}")
    return "given:" + ",".join(keys)


def _signature(node_type: str, params: dict, fingerprint: str, inputs: dict) -> str:
    text = json.dumps([node_type, params, fingerprint, sorted(inputs.items())], sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()
