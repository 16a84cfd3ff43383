"""The base class of every error a user of :mod:`low_layer` can act on.

Bad patient, controller, exercise, block, recovery and probe parameters raise a subclass of
:class:`LowLayerError` (``PatientError``, ``PatientParamsError``, ``StrategyError``,
``ControllerError``, ``UnstableDesignError``, ``ExerciseError``, ``BlockError``,
``ModelParameterError``, ``RecoveryError``, ``ProbeError``, ``ProbeScoreError``,
``SmoothnessError``, ``ChainError``, ``TaskError``, ``WorkAreaError``, ``Probe3DError``,
``FMItemError``, ``SynergyParamsError``, ``WorkAreaTestError``) with a one-line message naming the
parameter. It derives from :class:`ValueError`, so ``except ValueError`` keeps working; front ends
(the ``camdp`` command) catch :class:`LowLayerError` to tell bad input from a bug. This module imports nothing of the
package, so that every module can import it. :func:`is_number` is the one test of "a real number" (a
bool is not one, although Python counts it as an ``int``).
"""

from __future__ import annotations

import numbers
from typing import TypeGuard

__all__ = ["LowLayerError", "is_number"]


def is_number(value: object) -> TypeGuard[int | float]:
    """Whether ``value`` is a real number: a Python or numpy int or float, not a bool (finiteness not checked)."""
    kind = type(value)
    if kind is float or kind is int:  # the common case, without the abstract-class check (~700 per block setup)
        return True
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


class LowLayerError(ValueError):
    """Bad input to the low layer; the message is one line that names the parameter and its value."""
