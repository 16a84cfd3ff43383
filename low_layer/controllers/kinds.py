"""The compiled dispatch over the controllers: one kernel call for any controller kind.

Each controller's module defines its ``torque`` formula once, as a compiled kernel with the
signature :data:`KERNEL_ARGS` (:func:`~.assist_as_needed.assist_torque`,
:func:`~.passive_tracking.tracking_torque`, :func:`~.resistive.resistive_torque`,
:func:`~.transparent.transparent_torque`); the class calls it from ``torque(obs)``, and the compiled
block loop calls :func:`controller_torque` with the class's :attr:`~.base.Controller.kind`. A new
controller is its module, one entry in :data:`low_layer.controllers.CONTROLLERS` and one branch here.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import NDArray

from ..jit import compiled
from .assist_as_needed import AssistAsNeeded, assist_torque
from .passive_tracking import PassiveTracking, tracking_torque
from .resistive import Resistive, resistive_torque
from .transparent import Transparent, transparent_torque

__all__ = ["KERNEL_ARGS", "controller_torque"]

#: What every controller kernel takes: its constants and state arrays, the exo's encoders and
#: cuff torques, the reference (``kernel(c, s, q0, q1, v0, v1, i0, i1, r0, r1, rv0, rv1, ra0, ra1)``).
KERNEL_ARGS: Final = ("c", "s", "q0", "q1", "v0", "v1", "i0", "i1", "r0", "r1", "rv0", "rv1", "ra0", "ra1")

if (AssistAsNeeded.kind, PassiveTracking.kind, Resistive.kind, Transparent.kind) != (0, 1, 2, 3):
    raise ImportError("controllers: the kinds of the compiled dispatch must be 0 to 3 in the order of its branches")


@compiled
def controller_torque(
    kind: int,
    c: NDArray[np.float64],
    s: NDArray[np.float64],
    q0: float,
    q1: float,
    v0: float,
    v1: float,
    i0: float,
    i1: float,
    r0: float,
    r1: float,
    rv0: float,
    rv1: float,
    ra0: float,
    ra1: float,
) -> tuple[float, float]:
    """The command of the controller of ``kind`` with constants ``c`` and state ``s`` (advanced in place)."""
    if kind == 0:
        return assist_torque(c, s, q0, q1, v0, v1, i0, i1, r0, r1, rv0, rv1, ra0, ra1)
    if kind == 1:
        return tracking_torque(c, s, q0, q1, v0, v1, i0, i1, r0, r1, rv0, rv1, ra0, ra1)
    if kind == 2:
        return resistive_torque(c, s, q0, q1, v0, v1, i0, i1, r0, r1, rv0, rv1, ra0, ra1)
    return transparent_torque(c, s, q0, q1, v0, v1, i0, i1, r0, r1, rv0, rv1, ra0, ra1)
