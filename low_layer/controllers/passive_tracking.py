"""Passive tracking: computed torque moves the arm along the reference whatever the patient does.

``tau = M_hat(q) (ddq_ref + Kd de + Kp e + Ki int e) + h_hat(q, dq) + friction compensation``,
``e = q_ref - q``

``M_hat``, ``h_hat`` are the rigid model of the arm (estimated from height and mass) plus the exo's
own links, ``q`` the exo's encoders. ``Kp``, ``Kd``, ``Ki`` place the linearized loop's poles at
``-omega_n`` and the pair of damping ratio ``zeta`` and natural frequency ``omega_n``
(:func:`~.design.design_pid`); the coupled exo-cuff-arm loop, sampled at the control period, is
checked for stability at construction. The integral term (clamped at ``integral_limit`` rad s,
anti-windup) removes the steady error that the patient's tone, the model error of the arm estimate
and the cuffs' sag would leave; the patient's torque is rejected with a stiffness ``M Kp`` of
several hundred N m/rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..jit import compiled
from ..rigid import GRAVITY, chain_terms
from .base import Controller, ControllerParams, ControllerState, Observation, Pair, check_param
from .design import check_coupled_loop, design_pid

__all__ = ["PassiveTracking", "PassiveTrackingParams", "tracking_torque"]


@dataclass(frozen=True)
class PassiveTrackingParams(ControllerParams):
    """Parameters of :class:`PassiveTracking`.

    Attributes
    ----------
    zeta : float
        Damping ratio of the tracking loop, > 0 (1: critically damped).
    omega_n : float
        Natural frequency, rad/s (default 2.5 Hz, above the 0.5-1 Hz content of therapy reaches).
    integral_limit : float
        Anti-windup clamp of the integrated error per joint, rad s.
    friction_scale, friction_velocity : float
        Exo friction compensation, as in :class:`~.transparent.TransparentParams`.
    """

    zeta: float = 1.0
    omega_n: float = 2.0 * math.pi * 2.5
    integral_limit: float = 0.2
    friction_scale: float = 0.8
    friction_velocity: float = 0.05

    def __post_init__(self) -> None:
        check_param("zeta", self.zeta, 0.0, 10.0)
        check_param("omega_n", self.omega_n, 0.0, 1000.0)
        check_param("integral_limit", self.integral_limit, 0.0, 100.0)
        check_param("friction_scale", self.friction_scale, 0.0, 1.0)
        check_param("friction_velocity", self.friction_velocity, 1e-4, 10.0)


class PassiveTracking(Controller):
    """Computed-torque position control of the arm-plus-exo along the reference."""

    name = "passive_tracking"
    kind = 1
    Params = PassiveTrackingParams

    def _initial_assistance(self, state: ControllerState | None) -> float:
        return 1.0

    def _check_design(self) -> None:
        p: PassiveTrackingParams = self.params  # type: ignore[assignment]
        gains = design_pid(p.zeta, p.omega_n, self.plant.dt)
        self.gains = gains
        m, e = self.plant.exo + self.plant.arm, self.plant.exo
        # the kernel's constants: gains, clamp, period; the arm-plus-exo chain; the exo's friction
        self.constants = np.array(
            (
                gains.kp, gains.kd, gains.ki, p.integral_limit, self.plant.dt,
                m.m1, m.l1, m.c1, m.i1, m.m2, m.c2, m.i2, *m.armature, GRAVITY,
                p.friction_scale, p.friction_velocity, *e.damping, *e.frictionloss,
            ),
            dtype=np.float64,
        )  # fmt: skip
        inertia = self.plant.total_inertia()
        for j, joint in enumerate(self.plant.coupled_joints()):
            check_coupled_loop(
                joint,
                kp=gains.kp * inertia[j],
                kd=gains.kd * inertia[j],
                kf=0.0,
                dt=self.plant.dt,
                controller=self.name,
            )

    def torque(self, obs: Observation) -> Pair:  # noqa: D102
        (q0, q1), (v0, v1), (i0, i1) = obs.q, obs.dq, obs.tau_int
        (r0, r1), (rv0, rv1), (ra0, ra1) = obs.q_ref, obs.dq_ref, obs.ddq_ref
        return tracking_torque(self.constants, self._s, q0, q1, v0, v1, i0, i1, r0, r1, rv0, rv1, ra0, ra1)


@compiled
def tracking_torque(
    c: NDArray[np.float64], s: NDArray[np.float64],
    q0: float, q1: float, v0: float, v1: float, i0: float, i1: float,
    r0: float, r1: float, rv0: float, rv1: float, ra0: float, ra1: float,
) -> tuple[float, float]:  # fmt: skip
    """Computed torque with a clamped integral; advances the integrals ``s[1:3]``.

    ``c``: ``kp, kd, ki``, the integral clamp, the period; the chain ``m1, l1, c1, i1, m2, c2, i2``, its
    armature and gravity (:func:`~low_layer.rigid.chain_terms`); friction scale and velocity, the exo's
    damping and Coulomb friction per joint.
    """
    kp, kd, ki, lim, dt = c[0], c[1], c[2], c[3], c[4]
    e0, e1 = r0 - q0, r1 - q1
    n0 = s[1] + e0 * dt
    n1 = s[2] + e1 * dt
    n0 = lim if n0 > lim else -lim if n0 < -lim else n0
    n1 = lim if n1 > lim else -lim if n1 < -lim else n1
    s[1], s[2] = n0, n1
    a0 = ra0 + kd * (rv0 - v0) + kp * e0 + ki * n0
    a1 = ra1 + kd * (rv1 - v1) + kp * e1 + ki * n1
    m11, m12, m22, h0, h1 = chain_terms(c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12], c[13], c[14], q0, q1, v0, v1)
    fs, fv = c[15], c[16]
    f0 = fs * (c[17] * v0 + c[19] * math.tanh(v0 / fv))
    f1 = fs * (c[18] * v1 + c[20] * math.tanh(v1 / fv))
    return m11 * a0 + m12 * a1 + h0 + f0, m12 * a0 + m22 * a1 + h1 + f1
