"""Node types, each declared once: sockets, parameters with type, default, range and help, and a run function.

The JSON preset schema, preset validation, ``mixmedia nodes`` and the Blender node classes are
all generated from these declarations (:data:`NODE_TYPES`); a node type registered here appears
everywhere with no further code. The built-in ones (:mod:`.catalog`, which imports the engine) are
registered the first time :data:`NODE_TYPES` is read, so a command that only prints its help never
imports them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

from ..engine.errors import MixmediaError
from ..engine.params import Param

if TYPE_CHECKING:
    from .sockets import SocketType

#: Filter node types are ``filter.<filter name>``.
FILTER_PREFIX = "filter."


@dataclass(frozen=True)
class Socket:
    name: str
    type: SocketType
    help: str = ""
    required: bool = True


@dataclass
class RunContext:
    """What a run gives every node besides its inputs: the image bound to the graph's input."""

    image: Any = None  # float32 H×W×3 or None
    image_key: str = ""  # fingerprint of ``image`` for the cache
    images: dict = field(default_factory=dict)  # named images a host binds to the run (Blender: bpy.data.images)
    preview: bool = False  # an interactive preview: nodes may trade exactness for speed (the fuse's fast mode)
    memo: Callable[..., Any] = None  # set by the executor for each node: see Executor.memo


@dataclass(frozen=True)
class NodeType:
    """``run(inputs, params, context) -> {output name: value}``; it must never modify its inputs.

    ``fingerprint(params, context) -> str`` is for nodes whose output depends on something outside
    the graph (a file, the bound image); it enters the cache key.

    A node whose expensive part depends on only some of its inputs and parameters (a Poisson solve
    under a blend slider, the lαβ conversions under the colour slider) wraps that part in
    ``context.memo(label, compute, inputs=…, params=…)``: kept across runs, keyed by exactly what it
    names, so moving the slider costs only the cheap remainder.
    """

    id: str
    label: str
    category: str
    help: str
    run: Callable[[Mapping[str, Any], Mapping[str, Any], RunContext], dict[str, Any]]
    inputs: tuple[Socket, ...] = ()
    outputs: tuple[Socket, ...] = ()
    params: tuple[Param, ...] = ()
    fingerprint: Callable[[Mapping[str, Any], RunContext], str] | None = None
    tags: frozenset[str] = field(default_factory=frozenset)

    def input(self, name: str) -> Socket | None:
        return next((s for s in self.inputs if s.name == name), None)

    def output(self, name: str) -> Socket | None:
        return next((s for s in self.outputs if s.name == name), None)

    def pass_through(self, output: str, linked=()) -> str | None:
        """The input a muted node passes on to ``output``, Blender's rule: of the inputs of the same
        socket type, the first of those in ``linked`` (names of the linked inputs), else the first."""
        socket = self.output(output)
        same = [s.name for s in self.inputs if socket is not None and s.type == socket.type]
        return next((name for name in same if name in linked), same[0] if same else None)


class NodeTypes(Mapping):
    """Node type id -> NodeType; reading it first registers the built-in node types."""

    def __init__(self) -> None:
        self.registered: dict[str, NodeType] = {}
        self._built_in = False

    def _all(self) -> dict[str, NodeType]:
        if not self._built_in:
            self._built_in = True
            try:
                from . import catalog  # noqa: F401  (registers the built-in node types)
            except BaseException:
                self._built_in = False
                raise
        return self.registered

    def __getitem__(self, node_type_id: str) -> NodeType:
        return self._all()[node_type_id]

    def __iter__(self) -> Iterator[str]:
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())


NODE_TYPES = NodeTypes()
CATEGORIES = ("Input", "Segment", "Portrait", "Filter", "Fuse", "Color", "Output")


def register(node_type: NodeType) -> NodeType:
    if node_type.id in NODE_TYPES.registered:
        raise RuntimeError(f"node type {node_type.id!r} registered twice")
    if node_type.category not in CATEGORIES:
        raise RuntimeError(f"node type {node_type.id!r}: unknown category {node_type.category!r}")
    NODE_TYPES.registered[node_type.id] = node_type
    return node_type


def unregister(node_type_id: str) -> None:
    NODE_TYPES.registered.pop(node_type_id, None)


def get(node_type_id: str, where: str = "") -> NodeType:
    try:
        return NODE_TYPES[node_type_id]
    except KeyError:
        prefix = f"{where}: " if where else ""
        raise MixmediaError(f"{prefix}unknown node type {node_type_id!r} (see `mixmedia nodes`)") from None


def declare(id: str, label: str, category: str, help: str, *, inputs: Sequence[Socket] = (), outputs: Sequence[Socket] = (),
            params: Sequence[Param] = (), fingerprint=None, tags: Sequence[str] = ()):
    """Decorator form of :func:`register` for a run function."""

    def decorate(run):
        register(NodeType(id, label, category, help, run, tuple(inputs), tuple(outputs), tuple(params), fingerprint, frozenset(tags)))
        return run

    return decorate
