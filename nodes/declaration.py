"""What a node type is: its sockets, parameters and run function, declared once with :func:`declare`.

The built-in node types (:mod:`.catalog`) and a host's own declare themselves here; :mod:`.node_types`
is where every part of mixmedia looks them up (:data:`~.node_types.NODE_TYPES`), loading the built-in
ones on first use. This module imports none of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

from ..engine.params import PIXEL_LENGTHS, Param, scale_lengths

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
    one_shot: bool = False  # a render that keeps nothing for the next run: nodes let go of their work memory
    proxy_of: tuple[int, ...] | None = None  # a reduced-size run standing for one on an image of this shape (.proxy)


@dataclass(frozen=True)
class NodeType:
    """``run(inputs, context, **params) -> {output name: value}``; it must never modify its inputs.

    The node layer resolves and checks the parameters against ``params`` and scales their lengths
    (:meth:`arguments`) before ``run``, which takes them as keyword arguments: lengths arrive in pixels
    of the node's image. A node type with a length parameter is given the :data:`PIXEL_LENGTHS` switch
    here, unless ``scales_lengths`` is off: then its lengths arrive as declared (px at 1 MP), for an
    engine call that scales them itself (:func:`engine.face.face_masks` takes the lengths of its public
    interface that way).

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
    run: Callable[..., dict[str, Any]]
    inputs: tuple[Socket, ...] = ()
    outputs: tuple[Socket, ...] = ()
    params: tuple[Param, ...] = ()
    fingerprint: Callable[[Mapping[str, Any], RunContext], str] | None = None
    tags: frozenset[str] = field(default_factory=frozenset)
    scales_lengths: bool = True
    across_frames: str = ""  # how a sequence carries the node from frame to frame: one of ACROSS_FRAMES

    def __post_init__(self):
        if self.across_frames not in ACROSS_FRAMES:
            raise TypeError(f"node type {self.id!r}: across_frames must be one of {ACROSS_FRAMES}, not {self.across_frames!r}")
        if self.has_lengths and not self.inputs:
            raise TypeError(f"node type {self.id!r}: its lengths are scaled to its first input's image, and it has no input")
        if self.has_lengths and PIXEL_LENGTHS not in self.params:
            object.__setattr__(self, "params", (*self.params, PIXEL_LENGTHS))

    @property
    def has_lengths(self) -> bool:
        """Whether the node layer scales lengths for this node type (and it has the :data:`PIXEL_LENGTHS` switch)."""
        return self.scales_lengths and any(p.length for p in self.params)

    def arguments(self, values: Mapping[str, Any], inputs: Mapping[str, Any], proxy_of: Sequence[int] | None = None
                  ) -> dict[str, Any]:
        """The keyword arguments of ``run``: the resolved ``values`` with every length in pixels of the image the node
        works on, its first input (unless :data:`PIXEL_LENGTHS` pins them); the switch itself is not passed on.
        ``proxy_of``: that image stands for one of this shape, so its lengths are the full image's, shrunk."""
        if not self.has_lengths:
            return dict(values)
        arguments = dict(values)
        pinned = arguments.pop(PIXEL_LENGTHS.name)
        return scale_lengths(self.params, arguments, image_shape(inputs[self.inputs[0].name]), pinned=pinned,
                             preview_of=proxy_of)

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


def image_shape(value) -> tuple[int, ...]:
    """The shape of the image a socket's value covers: an array's, or a level map's labels'."""
    return getattr(value, "labels", value).shape


CATEGORIES = ("Input", "Segment", "Portrait", "Filter", "Fuse", "Color", "Output")
#: The built-in node types a host treats apart: the photo's node, and the node that reads a painted level map.
IMAGE_INPUT = "image_input"
PAINTED_LEVELS = "painted_levels"
DETAIL_MAP = "detail_map"
#: How a node behaves across the frames of a coherent sequence (``nodes/apps/coherent.py``): run afresh on every frame
#: (""); its painting attached to the scene and painted anew only where the frame is new ("painting"); its levels'
#: thresholds fitted once and carried, each pixel's level held along the flow ("levels", on the photo's detail map); its
#: faces followed along the flow and detected again now and then ("faces"); its region kinds' shares carried and each
#: pixel's kind held along the flow ("kinds", on the photo).
ACROSS_FRAMES = ("", "painting", "levels", "faces", "kinds")
#: node type id -> NodeType, every one registered so far (the built-in ones once :mod:`.catalog` is imported)
REGISTERED: dict[str, NodeType] = {}


def register(node_type: NodeType) -> NodeType:
    if node_type.id in REGISTERED:
        raise RuntimeError(f"node type {node_type.id!r} registered twice")
    if node_type.category not in CATEGORIES:
        raise RuntimeError(f"node type {node_type.id!r}: unknown category {node_type.category!r}")
    REGISTERED[node_type.id] = node_type
    return node_type


def unregister(node_type_id: str) -> None:
    REGISTERED.pop(node_type_id, None)


def declare(id: str, label: str, category: str, help: str, *, inputs: Sequence[Socket] = (), outputs: Sequence[Socket] = (),
            params: Sequence[Param] = (), fingerprint=None, tags: Sequence[str] = (), scales_lengths: bool = True,
            across_frames: str = ""):
    """Decorator form of :func:`register` for a run function."""

    def decorate(run):
        register(NodeType(id, label, category, help, run, tuple(inputs), tuple(outputs), tuple(params), fingerprint, frozenset(tags),
                          scales_lengths, across_frames))
        return run

    return decorate
