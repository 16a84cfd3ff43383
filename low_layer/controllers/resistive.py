"""Resistive mode: the exo carries itself and opposes the patient's motion.

``tau = exo compensation - B_r dq``

A viscous resistance ``B_r`` (the classic resistive-training law, ``tau = -B_r dq``) on top of the
exo's self-compensation. The arm's weight is not supported, so the patient also works against
gravity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from ..jit import inlined
from .base import (
    OBSERVATION_ROWS,
    Controller,
    ControllerParams,
    Observation,
    Pair,
    check_param,
    check_per_joint,
)
from .compensation import COMPENSATION, compensation, compensation_constants
from .design import check_coupled_loop

__all__ = ["LAYOUT", "Resistive", "ResistiveParams", "resistive_torque"]


@dataclass(frozen=True)
class ResistiveParams(ControllerParams):
    """Parameters of :class:`Resistive`.

    Attributes
    ----------
    damping : tuple of float, length 2 or n_joints
        Resistance ``B_r`` per joint, N m s/rad, >= 0 (default: 4 N m at 1 rad/s at the shoulder); a
        ``(shoulder, elbow)`` pair on an arm of more joints is spread by the joints' groups.
    friction_scale, friction_velocity : float
        Exo friction compensation.
    """

    damping: tuple[float, ...] = (4.0, 2.0)
    friction_scale: float = 0.8
    friction_velocity: float = 0.05

    def __post_init__(self) -> None:
        check_per_joint("damping", self.damping, 0.0, 100.0)
        check_param("friction_scale", self.friction_scale, 0.0, 1.0)
        check_param("friction_velocity", self.friction_velocity, 1e-4, 10.0)


#: The constants of :func:`resistive_torque`: the exo compensation; per joint the resistance ``B_r``.
LAYOUT: Final = COMPENSATION.extend("resistive constants", joints=("resistance",))
_BR = LAYOUT.index("resistance")
_Q, _DQ = OBSERVATION_ROWS.index("q"), OBSERVATION_ROWS.index("dq")


class Resistive(Controller):
    """Viscous resistance to motion on top of the exo's self-compensation."""

    name = "resistive"
    kind = 2
    Params = ResistiveParams
    layout = LAYOUT

    def _check_design(self) -> None:
        p: ResistiveParams = self.params  # type: ignore[assignment]
        damping = self.plant.per_joint(p.damping, "ResistiveParams.damping")
        for j, joint in enumerate(self.plant.coupled_joints()):
            check_coupled_loop(joint, kp=0.0, kd=damping[j], kf=0.0, dt=self.plant.dt, controller=self.name)
        comp = compensation_constants(self.plant, p.friction_scale, p.friction_velocity)
        self._set_constants({**comp, "resistance": damping})

    def torque(self, obs: Observation) -> Pair:  # noqa: D102
        return self._command(resistive_torque, obs)


@inlined
def resistive_torque(
    c: NDArray[np.float64],
    cj: NDArray[np.float64],
    s: NDArray[np.float64],
    sj: NDArray[np.float64],
    obs: NDArray[np.float64],
    work: NDArray[np.float64],
) -> None:
    """``compensation - B_r dq`` into ``work[0]`` (the formula; ``c``, ``cj``: :data:`LAYOUT`)."""
    out, dq = work[0], obs[_DQ]
    compensation(c, cj, obs[_Q], dq, out)
    for j in range(out.shape[0]):
        out[j] = out[j] - cj[j, _BR] * dq[j]
