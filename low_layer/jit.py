"""The one way the low layer compiles a formula: :func:`compiled` (``numba.njit``, cached per machine).

Compiled functions are nopython code, cached on disk next to their module (``cache=True``: compiled
once per machine and source version, loaded in later processes), with numpy's floating-point error
model (``x / 0`` is ``inf``, as for arrays; the inputs are validated before they get here) and no
fast-math: IEEE-754 ``+ - * /`` and ``sqrt`` round as in Python, ``sin``, ``cos``, ``tanh`` come from
the C library as Python's :mod:`math` does, so a compiled formula gives Python's float results bit
for bit (``tests/low_layer/test_batch.py``). They stay callable from Python, with floats or arrays.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar, cast

from numba import njit

__all__ = ["compiled"]

_F = TypeVar("_F", bound=Callable[..., object])


def compiled(fn: _F) -> _F:
    """``fn`` compiled by numba (same signature for type checkers)."""
    return cast(_F, njit(cache=True, error_model="numpy")(fn))
