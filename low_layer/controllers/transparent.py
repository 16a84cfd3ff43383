"""Transparent mode: the exo carries itself and gets out of the way.

``tau = g_e(q) + c_e(q, dq) + s_f (b_e dq + f_e tanh(dq / v_f)) + k_f tau_int``

The exo's own gravity, Coriolis and friction (identified values, :class:`~.base.Plant`) are
cancelled, and the measured interaction torque is fed forward with gain ``k_f`` so the arm feels the
exo's inertia divided by ``1 + k_f`` (force-feedback transparency, e.g. Just et al. 2018 for ANYexo).
The interaction torque is near zero: only the exo's residual inertia is felt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..jit import compiled
from .base import Controller, ControllerParams, Observation, Pair, check_param, compensation, compensation_constants
from .design import check_coupled_loop

__all__ = ["Transparent", "TransparentParams", "transparent_torque"]


@dataclass(frozen=True)
class TransparentParams(ControllerParams):
    """Parameters of :class:`Transparent`.

    Attributes
    ----------
    force_gain : float
        Interaction-torque feedback gain ``k_f`` (dimensionless, >= 0).
    friction_scale : float
        Fraction of the identified friction compensated, in [0, 1].
    friction_velocity : float
        Velocity scale of the smooth Coulomb compensation, rad/s, > 0.
    """

    force_gain: float = 1.0
    friction_scale: float = 0.8
    friction_velocity: float = 0.05

    def __post_init__(self) -> None:
        check_param("force_gain", self.force_gain, 0.0, 20.0)
        check_param("friction_scale", self.friction_scale, 0.0, 1.0)
        check_param("friction_velocity", self.friction_velocity, 1e-4, 10.0)


class Transparent(Controller):
    """Gravity, friction and inertia compensation of the exo alone; no assistance."""

    name = "transparent"
    kind = 3
    Params = TransparentParams

    def _check_design(self) -> None:
        p = self.params
        assert isinstance(p, TransparentParams)
        for joint in self.plant.coupled_joints():
            check_coupled_loop(joint, kp=0.0, kd=0.0, kf=p.force_gain, dt=self.plant.dt, controller=self.name)
        comp = compensation_constants(self.plant.exo, p.friction_scale, p.friction_velocity)
        self.constants = np.append(comp, p.force_gain)  # compensation, k_f

    def torque(self, obs: Observation) -> Pair:  # noqa: D102
        (q0, q1), (v0, v1), (i0, i1) = obs.q, obs.dq, obs.tau_int
        (r0, r1), (rv0, rv1), (ra0, ra1) = obs.q_ref, obs.dq_ref, obs.ddq_ref
        return transparent_torque(self.constants, self._s, q0, q1, v0, v1, i0, i1, r0, r1, rv0, rv1, ra0, ra1)


@compiled
def transparent_torque(
    c: NDArray[np.float64], s: NDArray[np.float64],
    q0: float, q1: float, v0: float, v1: float, i0: float, i1: float,
    r0: float, r1: float, rv0: float, rv1: float, ra0: float, ra1: float,
) -> tuple[float, float]:  # fmt: skip
    """``compensation + k_f tau_int`` (the formula; ``c``: compensation constants, ``k_f``)."""
    c0, c1 = compensation(c, q0, q1, v0, v1)
    k = c[8]
    return c0 + k * i0, c1 + k * i1
