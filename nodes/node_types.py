"""The node types by id: :data:`NODE_TYPES`, from which the JSON preset schema, preset validation,
``mixmedia nodes`` and the Blender node classes are all generated, so a node type declared once
(:mod:`.declaration`) appears everywhere with no further code.

The built-in ones (:mod:`.catalog`, which imports the engine) are registered the first time
:data:`NODE_TYPES` is read, so a command that only prints its help never imports them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

from ..engine.errors import MixmediaError
from .declaration import CATEGORIES, FILTER_PREFIX, REGISTERED, NodeType, RunContext, Socket, declare, register, unregister


class NodeTypes(Mapping):
    """Node type id -> NodeType; reading it first registers the built-in node types."""

    def __init__(self) -> None:
        self._built_in = False

    def _all(self) -> dict[str, NodeType]:
        if not self._built_in:
            self._built_in = True
            try:
                from . import catalog  # noqa: F401  (registers the built-in node types)
            except BaseException:
                self._built_in = False
                raise
        return REGISTERED

    def __getitem__(self, node_type_id: str) -> NodeType:
        return self._all()[node_type_id]

    def __iter__(self) -> Iterator[str]:
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())


NODE_TYPES = NodeTypes()


def get(node_type_id: str, where: str = "") -> NodeType:
    try:
        return NODE_TYPES[node_type_id]
    except KeyError:
        prefix = f"{where}: " if where else ""
        raise MixmediaError(f"{prefix}unknown node type {node_type_id!r} (see `mixmedia nodes`)") from None


#: The declaration side (:mod:`.declaration`) is part of this module's interface: one import for a host.
__all__ = ["CATEGORIES", "FILTER_PREFIX", "NODE_TYPES", "NodeType", "NodeTypes", "RunContext", "Socket", "declare", "get",
           "register", "unregister"]
