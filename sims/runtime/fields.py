"""Reading a typed result back from JSON: each value checked, the path of a bad one in the error.

The ``from_json`` of a study's typed results (:mod:`sims.trial.results`,
:mod:`sims.replication.results`) build themselves with these. A missing key or a value of the wrong
kind is a :class:`~sims.errors.ResultFormatError` naming the key's path, such as
``sessions[1].probe_end.fm_proxy``. In every function ``d`` is a JSON object, ``name`` one of its
keys and ``where`` the path of ``d`` itself (``""`` at the top).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from sims.errors import ResultFormatError

__all__ = ["array", "at", "field", "floats", "floats_json", "integer", "number", "obj", "real", "string"]


def at(where: str, name: str) -> str:
    """The path of key ``name`` of the object at ``where``."""
    return f"{where}.{name}" if where else name


def obj(value: Any, where: str) -> Mapping[str, Any]:
    """``value`` if it is a JSON object."""
    if not isinstance(value, Mapping):
        raise ResultFormatError(f"{where or 'result'}: expected an object, got {type(value).__name__}")
    return value


def field(d: Mapping[str, Any], name: str, where: str) -> Any:
    """``d[name]``, which must be there."""
    if name not in d:
        raise ResultFormatError(f"{at(where, name)}: missing")
    return d[name]


def number(d: Mapping[str, Any], name: str, where: str, *, optional: bool = False) -> float | None:
    """``d[name]`` as a finite float (None stays None when ``optional``)."""
    v = field(d, name, where)
    if v is None and optional:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ResultFormatError(f"{at(where, name)}: expected a finite number, got {v!r}")
    return float(v)


def real(d: Mapping[str, Any], name: str, where: str) -> float:
    """``d[name]`` as a finite float."""
    v = number(d, name, where)
    assert v is not None
    return v


def integer(d: Mapping[str, Any], name: str, where: str) -> int:
    """``d[name]``, an integer (not a bool)."""
    v = field(d, name, where)
    if isinstance(v, bool) or not isinstance(v, int):
        raise ResultFormatError(f"{at(where, name)}: expected an integer, got {v!r}")
    return v


def string(d: Mapping[str, Any], name: str, where: str, *, optional: bool = False) -> str | None:
    """``d[name]``, a string (None stays None when ``optional``)."""
    v = field(d, name, where)
    if v is None and optional:
        return None
    if not isinstance(v, str):
        raise ResultFormatError(f"{at(where, name)}: expected a string, got {v!r}")
    return v


def array(d: Mapping[str, Any], name: str, where: str) -> list[Any]:
    """``d[name]``, a JSON array."""
    v = field(d, name, where)
    if not isinstance(v, list):
        raise ResultFormatError(f"{at(where, name)}: expected a list, got {type(v).__name__}")
    return v


def floats(d: Mapping[str, Any], name: str, where: str) -> tuple[float, ...]:
    """``d[name]``, an array of finite numbers, as a tuple of floats."""
    path = at(where, name)
    return tuple(real({"": x}, "", f"{path}[{i}]") for i, x in enumerate(array(d, name, where)))


def floats_json(xs: Sequence[float]) -> list[float]:
    """A sequence of floats as a JSON array."""
    return [float(x) for x in xs]
