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
from typing import Final

import numpy as np
from numpy.typing import NDArray

from ..jit import inlined
from ..serial_chain import CHAIN_FIELDS, chain_gravity_torques
from .base import (
    OBSERVATION_ROWS,
    STATE,
    Controller,
    ControllerParams,
    ControllerState,
    Observation,
    Pair,
    check_param,
)
from .compensation import COMPENSATION, chain_gravity, chain_values, compensation, compensation_constants
from .design import check_coupled_loop, design_pd

__all__ = ["LAYOUT", "AssistAsNeeded", "AssistAsNeededParams", "assist_torque"]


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


#: The constants of :func:`assist_torque`: the exo compensation, the deadband ``e_db``, the forgetting
#: factor ``f_R`` and the learning gain ``g_R dt / e_sat``; per joint the arm's gravity coefficient
#: (:func:`~.compensation.chain_gravity`), the impedance ``K``, ``B`` and the largest gravity torque ``g_max``.
LAYOUT: Final = COMPENSATION.extend(
    "assist-as-needed constants",
    scalars=("deadband", "forgetting", "learning"),
    joints=("gravity", "stiffness", "damping", "gravity_max", *(f"arm_{f}" for f in CHAIN_FIELDS)),
)
_ARM = LAYOUT.index(f"arm_{CHAIN_FIELDS[0]}")
_GENERAL, _GX = LAYOUT.indices("general", "gravity_x")


_DB, _FORGET, _LEARN = LAYOUT.indices("deadband", "forgetting", "learning")
_GRAV, _K, _B, _GMAX = LAYOUT.indices("gravity", "stiffness", "damping", "gravity_max")
_ASSIST, _LEVEL = STATE.index("assistance"), STATE.index("memory")
_Q, _DQ, _QR, _DQR = (
    OBSERVATION_ROWS.index("q"),
    OBSERVATION_ROWS.index("dq"),
    OBSERVATION_ROWS.index("q_ref"),
    OBSERVATION_ROWS.index("dq_ref"),
)


class AssistAsNeeded(Controller):
    """Deadband impedance plus an adaptive, forgetting fraction of the arm's weight."""

    name = "assist_as_needed"
    kind = 0
    Params = AssistAsNeededParams
    layout = LAYOUT

    def _initial_assistance(self, state: ControllerState | None) -> float:
        p: AssistAsNeededParams = self.params  # type: ignore[assignment]
        n = self._sj.shape[0]
        if state is not None and state.name == self.name and state.levels is not None:
            # levels of another joint count (a state of another arm): every joint at its mean level
            self._sj[:, _LEVEL] = state.levels if len(state.levels) == n else state.assistance
        else:
            self._sj[:, _LEVEL] = p.initial_assistance
        if n == 2:
            a0, a1 = self._sj[:, _LEVEL].tolist()
            return 0.5 * (a0 + a1)
        return float(sum(self._sj[:, _LEVEL].tolist()) / n)

    def _check_design(self) -> None:
        p: AssistAsNeededParams = self.params  # type: ignore[assignment]
        gains = design_pd(p.zeta, p.omega_n, self.plant.dt)
        inertia = self.plant.total_inertia()
        self.stiffness = tuple(float(gains.kp * m) for m in inertia)
        self.damping = tuple(float(gains.kd * m) for m in inertia)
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
        if arm is not None:  # the planar closed form
            self._gmax: tuple[float, ...] = (
                9.81 * (arm.m1 * arm.c1 + arm.m2 * (arm.l1 + arm.c2)),
                9.81 * arm.m2 * arm.c2,
            )
            # the arm's gravity G1 = ga1 sin q1 + G2, G2 = ga2 sin(q1 + q2)
            ga: tuple[float, ...] = (9.81 * (arm.m1 * arm.c1 + arm.m2 * arm.l1), 9.81 * arm.m2 * arm.c2)
        else:  # any chain: its gravity from the chain's rows, the largest over the exo's range (the plant's)
            self._gmax = self.plant.gravity_max
            ga = (0.0,) * self.plant.n_joints
        self._forget = math.exp(-p.forgetting_rate * self.plant.dt)
        self._gain = p.learning_rate * self.plant.dt / p.error_saturation
        comp = compensation_constants(self.plant, p.friction_scale, p.friction_velocity)
        self._set_constants(
            {
                **comp,
                "deadband": float(p.deadband),
                "forgetting": self._forget,
                "learning": self._gain,
                "gravity": ga,
                "stiffness": self.stiffness,
                "damping": self.damping,
                "gravity_max": self._gmax,
                **chain_values("arm", self.plant.arm_chain),
            }
        )

    def torque(self, obs: Observation) -> Pair:  # noqa: D102
        return self._command(assist_torque, obs)

    @property
    def state(self) -> ControllerState:
        """Snapshot to seed the next block (per-joint levels included)."""
        return ControllerState(self.name, self.assistance, tuple(self._sj[:, _LEVEL].tolist()))


@inlined
def assist_torque(
    c: NDArray[np.float64],
    cj: NDArray[np.float64],
    s: NDArray[np.float64],
    sj: NDArray[np.float64],
    obs: NDArray[np.float64],
    work: NDArray[np.float64],
) -> None:
    """Deadband impedance plus the adaptive weight support into ``work[0]``; advances the levels and the mean.

    ``c``, ``cj``: :data:`LAYOUT`; ``sj[:, memory]`` the per-joint levels ``a_j``, ``s[assistance]`` their
    mean. ``work[1]`` receives the arm's gravity torques.
    """
    out, grav = work[0], work[1]
    q, dq, q_ref, dq_ref = obs[_Q], obs[_DQ], obs[_QR], obs[_DQR]
    db, f, g = c[_DB], c[_FORGET], c[_LEARN]
    if c[_GENERAL] > 0.0:  # any chain: the estimated arm's gravity from its rows
        chain_gravity_torques(cj, _ARM, c[_GX : _GX + 3], q, grav)
    else:
        chain_gravity(cj[:, _GRAV], q, grav)
    compensation(c, cj, q, dq, out)
    n = out.shape[0]
    total = 0.0
    for j in range(n):
        e = q_ref[j] - q[j]
        z = e - db if e > db else e + db if e < -db else 0.0
        a, gj = sj[j, _LEVEL], grav[j]
        out[j] = out[j] + a * gj + cj[j, _K] * z + cj[j, _B] * (dq_ref[j] - dq[j])
        a = f * a + g * z * gj / cj[j, _GMAX]
        a = 0.0 if a < 0.0 else 1.0 if a > 1.0 else a
        sj[j, _LEVEL] = a
        total = a if j == 0 else total + a
    s[_ASSIST] = total / n
