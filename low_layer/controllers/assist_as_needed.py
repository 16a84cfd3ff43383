"""Assist-as-needed: deadband impedance plus weight support learned from the error, forgetting it when errors are small.

::

    e, de   = q_ref - q, dq_ref - dq                  (exo encoders; q_ref from the exercise)
    dz(e)   = sign(e) max(|e| - e_db, 0)              (deadband: no correction for small errors)
    tau     = exo compensation + a_j g_j(q) + K dz(e) + B de
    a_j    <- clip(f_R a_j + g_R dt (dz(e_j) / e_sat) (g_j(q) / g_max_j), 0, 1),   f_R = exp(-lambda_R dt)

``g_j`` is the arm's gravity torque estimated from height and mass and ``g_max_j`` its largest
value (arm horizontal), so ``a_j`` is the fraction of the arm's weight the exo carries at joint
``j``: Wolbrecht, Chan, Reinkensmeyer & Bobrow (2008) adapt such a gravity-model feedforward from
the tracking error, with a forgetting term that lets the assistance decay whenever the patient
achieves the movement. Emken et al. (2007) show that the robot must forget faster than the patient
slacks (``f_R < f_H``) for the patient's effort to be kept: with ``lambda_R = 0.3 /s`` the robot's
forgetting factor over a 2 s repetition is ``exp(-0.6) = 0.55``, below the patient's ``f_H = 0.9``
(:mod:`low_layer.patient.slacking`). ``K``, ``B`` come from :func:`~.design.design_pd` (``zeta``,
``omega_n``) times the arm-plus-exo inertia: a soft guidance outside the deadband. The
assistance level reported is the mean of ``a_j``; the ``a_j`` carry over between blocks through
:class:`~.base.ControllerState`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..jit import compiled
from .base import (
    Controller,
    ControllerParams,
    ControllerState,
    Observation,
    Pair,
    check_param,
    compensation,
    compensation_constants,
)
from .design import check_coupled_loop, design_pd

__all__ = ["AssistAsNeeded", "AssistAsNeededParams", "assist_torque"]


@dataclass(frozen=True)
class AssistAsNeededParams(ControllerParams):
    """Parameters of :class:`AssistAsNeeded`.

    Attributes
    ----------
    zeta, omega_n : float
        Impedance design: damping ratio and natural frequency (rad/s) of the guidance.
    deadband : float
        Error deadband ``e_db``, rad (default 0.05 rad = 3 deg).
    forgetting_rate : float
        ``lambda_R``, 1/s, >= 0.
    learning_rate : float
        ``g_R``, 1/s, >= 0: growth of ``a_j`` per second at an error of ``e_sat`` beyond the deadband
        with the segment horizontal.
    error_saturation : float
        ``e_sat``, rad, > 0.
    initial_assistance : float
        ``a_j`` at the first block, in [0, 1].
    friction_scale, friction_velocity : float
        Exo friction compensation.
    """

    zeta: float = 0.7
    omega_n: float = 2.0 * math.pi * 1.0
    deadband: float = 0.05
    forgetting_rate: float = 0.3
    learning_rate: float = 0.6
    error_saturation: float = 0.2
    initial_assistance: float = 0.5
    friction_scale: float = 0.8
    friction_velocity: float = 0.05

    def __post_init__(self) -> None:
        check_param("zeta", self.zeta, 0.0, 10.0)
        check_param("omega_n", self.omega_n, 0.0, 1000.0)
        check_param("deadband", self.deadband, 0.0, 1.0)
        check_param("forgetting_rate", self.forgetting_rate, 0.0, 100.0)
        check_param("learning_rate", self.learning_rate, 0.0, 100.0)
        check_param("error_saturation", self.error_saturation, 1e-6, 10.0)
        check_param("initial_assistance", self.initial_assistance, 0.0, 1.0)
        check_param("friction_scale", self.friction_scale, 0.0, 1.0)
        check_param("friction_velocity", self.friction_velocity, 1e-4, 10.0)


class AssistAsNeeded(Controller):
    """Deadband impedance plus an adaptive, forgetting fraction of the arm's weight."""

    name = "assist_as_needed"
    kind = 0
    Params = AssistAsNeededParams

    def _initial_assistance(self, state: ControllerState | None) -> float:
        p: AssistAsNeededParams = self.params  # type: ignore[assignment]
        if state is not None and state.name == self.name and state.levels is not None:
            self._s[1], self._s[2] = state.levels
        else:
            self._s[1] = self._s[2] = p.initial_assistance
        return 0.5 * (float(self._s[1]) + float(self._s[2]))

    def _check_design(self) -> None:
        p: AssistAsNeededParams = self.params  # type: ignore[assignment]
        gains = design_pd(p.zeta, p.omega_n, self.plant.dt)
        inertia = self.plant.total_inertia()
        self.stiffness = (float(gains.kp * inertia[0]), float(gains.kp * inertia[1]))
        self.damping = (float(gains.kd * inertia[0]), float(gains.kd * inertia[1]))
        for j, joint in enumerate(self.plant.coupled_joints()):
            check_coupled_loop(
                joint,
                kp=self.stiffness[j],
                kd=self.damping[j],
                kf=0.0,
                dt=self.plant.dt,
                controller=self.name,
            )
        arm = self.plant.arm
        self._gmax = (9.81 * (arm.m1 * arm.c1 + arm.m2 * (arm.l1 + arm.c2)), 9.81 * arm.m2 * arm.c2)
        self._forget = math.exp(-p.forgetting_rate * self.plant.dt)
        self._gain = p.learning_rate * self.plant.dt / p.error_saturation
        comp = compensation_constants(self.plant.exo, p.friction_scale, p.friction_velocity)
        # the kernel's constants: compensation; deadband; arm gravity G1 = ga1 sin q1 + G2,
        # G2 = ga2 sin(q1 + q2); impedance; forgetting and learning gains; largest gravity torques
        ga = (9.81 * (arm.m1 * arm.c1 + arm.m2 * arm.l1), 9.81 * arm.m2 * arm.c2)
        impedance = (*self.stiffness, *self.damping, self._forget, self._gain)
        self.constants = np.append(comp, (float(p.deadband), *ga, *impedance, *self._gmax))

    def torque(self, obs: Observation) -> Pair:  # noqa: D102
        (q0, q1), (v0, v1), (i0, i1) = obs.q, obs.dq, obs.tau_int
        (r0, r1), (rv0, rv1), (ra0, ra1) = obs.q_ref, obs.dq_ref, obs.ddq_ref
        return assist_torque(self.constants, self._s, q0, q1, v0, v1, i0, i1, r0, r1, rv0, rv1, ra0, ra1)

    @property
    def state(self) -> ControllerState:
        """Snapshot to seed the next block (per-joint levels included)."""
        return ControllerState(self.name, self.assistance, (float(self._s[1]), float(self._s[2])))


@compiled
def assist_torque(
    c: NDArray[np.float64], s: NDArray[np.float64],
    q0: float, q1: float, v0: float, v1: float, i0: float, i1: float,
    r0: float, r1: float, rv0: float, rv1: float, ra0: float, ra1: float,
) -> tuple[float, float]:  # fmt: skip
    """Deadband impedance plus the adaptive weight support; advances the levels ``s[1:3]`` and ``s[0]``.

    ``c``: compensation constants, then ``e_db, ga1, ga2, K0, K1, B0, B1, f_R, g_R dt / e_sat, g_max0, g_max1``.
    """
    db, ga1, ga2, k0, k1, b0, b1, f, g, gm0, gm1 = (
        c[8],
        c[9],
        c[10],
        c[11],
        c[12],
        c[13],
        c[14],
        c[15],
        c[16],
        c[17],
        c[18],
    )
    e0, e1 = r0 - q0, r1 - q1
    z0 = e0 - db if e0 > db else e0 + db if e0 < -db else 0.0
    z1 = e1 - db if e1 > db else e1 + db if e1 < -db else 0.0
    g1 = ga2 * math.sin(q0 + q1)
    g0 = ga1 * math.sin(q0) + g1
    c0, c1 = compensation(c, q0, q1, v0, v1)
    a0, a1 = s[1], s[2]
    t0 = c0 + a0 * g0 + k0 * z0 + b0 * (rv0 - v0)
    t1 = c1 + a1 * g1 + k1 * z1 + b1 * (rv1 - v1)
    a0 = f * a0 + g * z0 * g0 / gm0
    a1 = f * a1 + g * z1 * g1 / gm1
    a0 = 0.0 if a0 < 0.0 else 1.0 if a0 > 1.0 else a0
    a1 = 0.0 if a1 < 0.0 else 1.0 if a1 > 1.0 else a1
    s[1], s[2] = a0, a1
    s[0] = 0.5 * (a0 + a1)
    return t0, t1
