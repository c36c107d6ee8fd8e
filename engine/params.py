"""Parameter declarations: the one place a parameter's type, default, range and help are written.

Filters (``engine.filters``) and node types (``nodes``) declare their parameters with
:class:`Param`; the JSON schema, preset validation, the CLI help and the Blender UI are all
derived from these declarations.

A parameter marked ``length=True`` is a distance in pixels *as measured on a one-megapixel
image*; :func:`scale_lengths` converts it to pixels of the actual image, so a preset looks the
same on a 1 MP and on a 24 MP image. A length also marked ``mark=True`` is the size of a medium's
mark (a stroke's width or length, a hatch's spacing, a brush's radius): it shrinks with the image
only down to :data:`MARK_SCALE_FLOOR` of its 1-MP size (see there why). A caller may pin lengths to
plain pixels instead (:data:`PIXEL_LENGTHS`, the one declaration of that switch).
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from .errors import MixmediaError

#: Lengths are declared in pixels of an image of this many pixels.
REFERENCE_PIXELS = 1_000_000

#: The least factor a mark's length is scaled by (``Param.mark``): below 0.64 MP marks stop shrinking with the
#: image. Scaled all the way down, a small photo's marks fall under the size at which a medium reads: at 0.27 MP
#: (sklearn's china.jpg) a pencil stroke would be 1.2 px wide and an oil brush half its 1-MP radius, and at 1:1
#: the render reads as a lightly processed photo, not as strokes. A floor on the factor, not a minimum in pixels
#: per parameter, so a length a user sets is honoured as given at 1 MP and above, and the marks of one medium
#: keep their proportions to each other. Region geometry (the closing, the face, the blend) is not a mark and
#: scales freely, so where each medium goes stays the same at every size.
MARK_SCALE_FLOOR = 0.8

_TYPES = {"float": float, "int": int, "bool": bool, "choice": str, "string": str}


@dataclass(frozen=True)
class Param:
    """One parameter: ``kind`` is one of float, int, bool, choice, string."""

    name: str
    kind: str
    default: Any
    help: str
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] = field(default_factory=tuple)
    length: bool = False
    mark: bool = False
    label: str = ""
    unlimited_at_max: bool = False  # a length whose maximum stands for no limit: scaled to ``math.inf``

    def __post_init__(self):
        if self.unlimited_at_max and (not self.length or self.max is None):
            raise TypeError(f"parameter {self.name!r}: only a length with a maximum can stand for no limit there")
        if self.mark and not self.length:
            raise TypeError(f"parameter {self.name!r}: a mark's size must be a length")
        if self.kind not in _TYPES:
            raise TypeError(f"parameter {self.name!r}: unknown kind {self.kind!r}")
        if self.kind == "choice" and self.default not in self.choices:
            raise TypeError(f"parameter {self.name!r}: default {self.default!r} not in its choices")
        self.check(self.default, "declaration")

    @property
    def title(self) -> str:
        return self.label or self.name.replace("_", " ").capitalize()

    @property
    def unit(self) -> str:
        """What the number means, for help texts: " (px at 1 MP, …)" for a length, else nothing."""
        if self.mark:
            return f" (px at 1 MP, scaled with the image, never below {MARK_SCALE_FLOOR:g}×)"
        return " (px at 1 MP, scaled with the image)" if self.length else ""

    def check(self, value: Any, where: str) -> Any:
        """Return ``value`` converted to this parameter's type, or raise a MixmediaError naming ``where``."""
        name = f"{where}: parameter {self.name!r}"
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise MixmediaError(f"{name} must be true or false, got {value!r}")
            return value
        if self.kind in ("float", "int"):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise MixmediaError(f"{name} must be a number, got {_short(value)}")
            if isinstance(value, float) and not math.isfinite(value):
                raise MixmediaError(f"{name} must be a finite number, got {value!r}")
            if (self.min is not None and value < self.min) or (self.max is not None and value > self.max):
                raise MixmediaError(f"{name} = {_short(value)} is out of range [{self.min}, {self.max}]")
            if self.kind == "int":
                if value != int(value):
                    raise MixmediaError(f"{name} must be a whole number, got {value!r}")
                return int(value)
            if isinstance(value, int) and abs(value) > 1e300:
                raise MixmediaError(f"{name} = {_short(value)} is too large")
            return float(value)
        if not isinstance(value, str):
            raise MixmediaError(f"{name} must be a string, got {value!r}")
        if self.kind == "choice" and value not in self.choices:
            raise MixmediaError(f"{name} = {value!r} is not one of {', '.join(self.choices)}")
        return value

    def parse(self, text: str, where: str) -> Any:
        """Parse a command-line ``key=value`` string, then check it."""
        if self.kind == "bool":
            lowered = text.strip().lower()
            if lowered not in ("1", "0", "true", "false", "yes", "no", "on", "off"):
                raise MixmediaError(f"{where}: parameter {self.name!r} must be true or false, got {text!r}")
            return lowered in ("1", "true", "yes", "on")
        if self.kind in ("float", "int"):
            try:
                number = float(text)
            except ValueError:
                raise MixmediaError(f"{where}: parameter {self.name!r} must be a number, got {_short(text)}") from None
            return self.check(number, where)
        return self.check(text, where)

    def describe(self) -> str:
        """A one-line summary for help texts: type, default, range and help."""
        if self.kind == "choice":
            domain = "{" + "|".join(self.choices) + "}"
        elif self.kind in ("float", "int"):
            domain = f"{self.kind} in [{self.min}, {self.max}]"
        else:
            domain = self.kind
        return f"{self.name}={self.default!r}  {domain}{self.unit}  {self.help}"


def _short(value: Any) -> str:
    """``repr(value)``, or for a number too long to read (an integer of 400 digits) its scientific form."""
    text = repr(value)
    if len(text) <= 40:
        return text
    if isinstance(value, int):
        return f"{float(value):.3g}" if value.bit_length() < 1000 else f"an integer of {len(str(abs(value)))} digits"
    return text[:37] + "…"


#: The switch of anything with lengths: take them in pixels of this image rather than scaling them (a node's, the
#: ``filter`` command's).
PIXEL_LENGTHS = Param("pixel_lengths", "bool", False, "take lengths in pixels of this image instead of scaling them with the image size")


def seed_param(help: str) -> Param:
    """The ``seed`` parameter of anything random: same seed, same pixels."""
    return Param("seed", "int", 0, help, min=0, max=2**31 - 1)


def resolve(params: Sequence[Param], values: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Defaults filled in, every value checked; unknown names are an error listing the valid ones."""
    known = {p.name: p for p in params}
    unknown = sorted(set(values) - set(known))
    if unknown:
        valid = ", ".join(known) or "none"
        raise MixmediaError(f"{where}: unknown parameter {unknown[0]!r} (valid: {valid})")
    return {p.name: p.check(values[p.name], where) if p.name in values else p.default for p in params}


def length_scale(shape: Sequence[int]) -> float:
    """Factor from 1-MP reference pixels to pixels of an image of ``shape`` (H, W, ...)."""
    return math.sqrt(shape[0] * shape[1] / REFERENCE_PIXELS)


def scale_lengths(params: Sequence[Param], values: Mapping[str, Any], shape: Sequence[int], pinned: bool = False,
                  preview_of: Sequence[int] | None = None) -> dict[str, Any]:
    """Convert every ``length`` parameter from 1-MP reference pixels to pixels of ``shape``, unless ``pinned``
    (:data:`PIXEL_LENGTHS`): then they are pixels of this image already. The one place lengths are scaled:
    a ``mark`` is scaled by no less than :data:`MARK_SCALE_FLOOR`, and a length at the maximum that stands for no
    limit (``unlimited_at_max``) becomes ``math.inf``, pinned or not.

    ``preview_of`` says ``shape`` is a thumbnail of an image of that shape (a contact sheet, the design
    gallery): the lengths are the full image's, floors included, shrunk with the thumbnail, so it shows
    the full render's look shrunk, not the marks of a photo that small."""
    out = dict(values)
    unlimited = [p.name for p in params if p.unlimited_at_max and out[p.name] >= p.max]
    out.update(dict.fromkeys(unlimited, math.inf))
    if pinned:
        return out
    factor = length_scale(preview_of or shape)
    shrink = length_scale(shape) / factor if preview_of else 1.0
    for p in params:
        if p.length and p.name not in unlimited:
            scaled = out[p.name] * (max(factor, MARK_SCALE_FLOOR) if p.mark else factor) * shrink
            out[p.name] = max(1, round(scaled)) if p.kind == "int" else max(scaled, p.min or 0.0)
    return out


def keywords_of(params: Sequence[Param]):
    """Decorator for ``function(image, **values)``: its signature shows the declared parameters as keywords with
    their defaults (``help()``, ``inspect.signature``), while the values are still checked against the one
    declaration (:func:`resolve`), so no second copy of the names and defaults is written."""

    def decorate(function):
        signature = inspect.signature(function)
        positional = [p for p in signature.parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
        keywords = [inspect.Parameter(p.name, inspect.Parameter.KEYWORD_ONLY, default=p.default) for p in params]
        function.__signature__ = signature.replace(parameters=positional + keywords)
        return function

    return decorate
