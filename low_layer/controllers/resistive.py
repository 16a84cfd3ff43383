"""Resistive mode: the exo carries itself and opposes the patient's motion.

``tau = exo compensation - B_r dq``

A viscous resistance ``B_r`` (the classic resistive-training law, ``tau = -B_r dq``) on top of the
exo's self-compensation. The arm's weight is not supported, so the patient also works against
gravity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..jit import compiled
from .base import Controller, ControllerParams, Observation, Pair, check_param, compensation, compensation_constants
from .design import check_coupled_loop

__all__ = ["Resistive", "ResistiveParams", "resistive_torque"]


@dataclass(frozen=True)
class ResistiveParams(ControllerParams):
    """Parameters of :class:`Resistive`.

    Attributes
    ----------
    damping : tuple of float, length 2
        Resistance ``B_r`` per joint, N m s/rad, >= 0 (default: 4 N m at 1 rad/s at the shoulder).
    friction_scale, friction_velocity : float
        Exo friction compensation.
    """

    damping: tuple[float, float] = (4.0, 2.0)
    friction_scale: float = 0.8
    friction_velocity: float = 0.05

    def __post_init__(self) -> None:
        if len(self.damping) != 2:
            raise ValueError(f"damping: expected (shoulder, elbow), got {self.damping!r}")
        check_param("damping[0]", self.damping[0], 0.0, 100.0)
        check_param("damping[1]", self.damping[1], 0.0, 100.0)
        check_param("friction_scale", self.friction_scale, 0.0, 1.0)
        check_param("friction_velocity", self.friction_velocity, 1e-4, 10.0)


class Resistive(Controller):
    """Viscous resistance to motion on top of the exo's self-compensation."""

    name = "resistive"
    kind = 2
    Params = ResistiveParams

    def _check_design(self) -> None:
        p: ResistiveParams = self.params  # type: ignore[assignment]
        for j, joint in enumerate(self.plant.coupled_joints()):
            check_coupled_loop(joint, kp=0.0, kd=p.damping[j], kf=0.0, dt=self.plant.dt, controller=self.name)
        comp = compensation_constants(self.plant.exo, p.friction_scale, p.friction_velocity)
        self.constants = np.append(comp, p.damping)  # compensation, B_r

    def torque(self, obs: Observation) -> Pair:  # noqa: D102
        (q0, q1), (v0, v1), (i0, i1) = obs.q, obs.dq, obs.tau_int
        (r0, r1), (rv0, rv1), (ra0, ra1) = obs.q_ref, obs.dq_ref, obs.ddq_ref
        return resistive_torque(self.constants, self._s, q0, q1, v0, v1, i0, i1, r0, r1, rv0, rv1, ra0, ra1)


@compiled
def resistive_torque(
    c: NDArray[np.float64], s: NDArray[np.float64],
    q0: float, q1: float, v0: float, v1: float, i0: float, i1: float,
    r0: float, r1: float, rv0: float, rv1: float, ra0: float, ra1: float,
) -> tuple[float, float]:  # fmt: skip
    """``compensation - B_r dq`` (the formula; ``c``: compensation constants, ``B_r`` per joint)."""
    c0, c1 = compensation(c, q0, q1, v0, v1)
    return c0 - c[8] * v0, c1 - c[9] * v1
