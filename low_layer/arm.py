"""MuJoCo wrapper of the arm-exoskeleton model in ``assets/arm_exo/``: named, copying access to the state.

:class:`ArmExo` holds a compiled model and its data and gives named access that copies out of
``MjData``: angles, velocities, torques, interaction torques from the cuff springs, body poses; it
also checks MuJoCo's warning counters and detects a diverging simulation. :class:`ArmIndex` names
the addresses of the model's joints, actuators, tendons and bodies, so that a hot loop can bind
``MjData`` views once and still read them by name.

Two physical quantities are defined here, once, as pure functions used by every reader (the
wrapper's methods, the block runner's hot loop and its trace):

- :func:`cuff_torques`: the generalized force the cuff springs apply, from ``qfrc_passive``;
- :func:`divergence`: why a state is not a valid simulation state.

The model's files and compilation are in :mod:`low_layer.model`, the anthropometric tables in
:mod:`low_layer.anthropometry` and the rigid-body model a controller may know in
:mod:`low_layer.rigid`. Joint order is ``(shoulder, elbow)`` everywhere; angles in rad, torques in N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, TypeVar

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .jit import compiled
from .model import BODY_NAMES, CUFF_TENDONS, EXO_ACTUATORS, EXO_JOINTS, HUMAN_ACTUATORS, HUMAN_JOINTS, load_model

__all__ = ["MAX_SPEED", "ArmExo", "ArmIndex", "cuff_torques", "divergence", "is_diverged"]

#: Joint speed taken as divergence, rad/s (a human arm peaks near 10-15 rad/s in a throw).
MAX_SPEED: Final = 50.0

_WARNING_NAMES: Final = {int(v): k for k, v in mujoco.mjtWarning.__members__.items() if k != "mjNWARNING"}

_T = TypeVar("_T", float, NDArray[np.float64])


@compiled
def cuff_torques(qfrc_passive: _T, qvel: _T, dof_damping: _T) -> _T:
    """Generalized force of the cuff springs: ``qfrc_passive + dof_damping * qvel``.

    ``qfrc_passive`` is the joint springs and dampers plus the tendon (cuff) springs and dampers;
    adding back the joint damping ``-b dq`` leaves the cuffs' share. Valid for a model without
    gravity compensation or fluid forces (:class:`ArmExo` checks this).

    Parameters
    ----------
    qfrc_passive, qvel, dof_damping : float or ndarray, shape (..., nv)
        Elementwise: one dof as floats (the hot loop), or whole rows of ``MjData.qfrc_passive``,
        ``MjData.qvel`` and ``MjModel.dof_damping`` (a trace, shape (T, nv)).

    Returns
    -------
    float or ndarray, shape (..., nv)
        N m at hinges; at a human dof the torque the cuffs apply to the human joint (positive =
        flexing), at an exo dof what the exo's joint torque sensor reads.
    """
    return qfrc_passive + dof_damping * qvel


def divergence(qpos: ArrayLike, qvel: ArrayLike, max_speed: float = MAX_SPEED) -> str | None:
    """Why a state is invalid (non-finite, or a joint faster than ``max_speed`` rad/s), else None.

    Parameters
    ----------
    qpos : array_like, shape (nq,)
    qvel : array_like, shape (nv,)
    max_speed : float
        rad/s.

    Notes
    -----
    The decision is :func:`is_diverged` (what the compiled block loop checks every control period);
    this function names the reason.
    """
    qp, qv = np.asarray(qpos, dtype=np.float64), np.asarray(qvel, dtype=np.float64)
    if not is_diverged(qp, qv, float(max_speed)):
        return None
    if not (np.isfinite(qp).all() and np.isfinite(qv).all()):
        return "non-finite qpos/qvel"
    return f"joint speed {float(np.abs(qv).max()):.3g} rad/s exceeds {max_speed} rad/s"


@compiled
def is_diverged(qpos: NDArray[np.float64], qvel: NDArray[np.float64], max_speed: float) -> bool:
    """Whether a state is not a valid simulation state: a non-finite value, or a joint faster than ``max_speed``."""
    for x in qpos:
        if not math.isfinite(x):
            return True
    for x in qvel:  # noqa: SIM110 (a plain loop: compiled)
        if not (math.isfinite(x) and -max_speed <= x <= max_speed):
            return True
    return False


@dataclass(frozen=True)
class ArmIndex:
    """Addresses of the named elements in a compiled arm-exo model (joint order shoulder, elbow).

    Attributes
    ----------
    human_qpos, exo_qpos : tuple of int, length 2
        ``qpos`` addresses of :data:`~low_layer.model.HUMAN_JOINTS` / :data:`~low_layer.model.EXO_JOINTS`.
    human_dof, exo_dof : tuple of int, length 2
        ``qvel`` (dof) addresses of the same joints.
    human_actuators, exo_actuators : tuple of int, length 2
        ``ctrl`` indices of :data:`~low_layer.model.HUMAN_ACTUATORS` / :data:`~low_layer.model.EXO_ACTUATORS`.
    cuff_tendons : tuple of int, length 4
        Tendon ids of :data:`~low_layer.model.CUFF_TENDONS`.
    bodies : tuple of int, length B
        Body ids of :data:`~low_layer.model.BODY_NAMES`.
    """

    human_qpos: tuple[int, int]
    exo_qpos: tuple[int, int]
    human_dof: tuple[int, int]
    exo_dof: tuple[int, int]
    human_actuators: tuple[int, int]
    exo_actuators: tuple[int, int]
    cuff_tendons: tuple[int, ...]
    bodies: tuple[int, ...]

    @classmethod
    def of(cls, m: mujoco.MjModel) -> ArmIndex:
        """Look every name up in ``m`` (a ``KeyError`` names a missing element)."""

        def pair(values: list[int]) -> tuple[int, int]:
            return int(values[0]), int(values[1])

        return cls(
            human_qpos=pair([m.joint(n).qposadr[0] for n in HUMAN_JOINTS]),
            exo_qpos=pair([m.joint(n).qposadr[0] for n in EXO_JOINTS]),
            human_dof=pair([m.joint(n).dofadr[0] for n in HUMAN_JOINTS]),
            exo_dof=pair([m.joint(n).dofadr[0] for n in EXO_JOINTS]),
            human_actuators=pair([m.actuator(n).id for n in HUMAN_ACTUATORS]),
            exo_actuators=pair([m.actuator(n).id for n in EXO_ACTUATORS]),
            cuff_tendons=tuple(int(m.tendon(n).id) for n in CUFF_TENDONS),
            bodies=tuple(int(m.body(n).id) for n in BODY_NAMES),
        )


class ArmExo:
    """A compiled arm-exo model and its data, with named access that copies out of ``MjData``.

    Parameters
    ----------
    model : mujoco.MjModel, optional
        Defaults to :func:`~low_layer.model.load_model`.

    Attributes
    ----------
    model : mujoco.MjModel
    data : mujoco.MjData
    index : ArmIndex
        Addresses of the named elements.
    human_range, exo_range : ndarray, shape (2, 2)
        Joint ranges ``[[lo, hi], [lo, hi]]``, rad.
    exo_torque_limit : ndarray, shape (2,)
        Exo motor limits, N m.

    Raises
    ------
    ValueError
        If the model has gravity compensation or fluid forces (:func:`cuff_torques` would be wrong).
    """

    def __init__(self, model: mujoco.MjModel | None = None) -> None:
        self.model = load_model() if model is None else model
        m = self.model
        if m.ngravcomp or m.opt.density or m.opt.viscosity:
            raise ValueError("model: expected no gravity compensation or fluid forces (cuff torques use qfrc_passive)")
        self.data = mujoco.MjData(m)
        self.index = ix = ArmIndex.of(m)
        self._hq, self._eq = np.array(ix.human_qpos), np.array(ix.exo_qpos)
        self._hv, self._ev = np.array(ix.human_dof), np.array(ix.exo_dof)
        self._hu, self._eu = np.array(ix.human_actuators), np.array(ix.exo_actuators)
        self._ten, self._bodies = np.array(ix.cuff_tendons), np.array(ix.bodies)
        self.human_range = m.jnt_range[[m.joint(n).id for n in HUMAN_JOINTS]].copy()
        self.exo_range = m.jnt_range[[m.joint(n).id for n in EXO_JOINTS]].copy()
        self.exo_torque_limit = m.actuator_ctrlrange[self._eu, 1].copy()
        self._warnings_seen = np.zeros(len(self.data.warning), dtype=np.int64)
        self.reset()

    # state -----------------------------------------------------------------------------------
    def reset(self, qpos: ArrayLike | None = None, qvel: ArrayLike | None = None, keyframe: str = "home") -> None:
        """Reset to a keyframe, then optionally overwrite ``qpos``/``qvel`` (full vectors, shape (nq,)/(nv,))."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key(keyframe).id)
        if qpos is not None:
            self.data.qpos[:] = np.asarray(qpos, dtype=np.float64)
        if qvel is not None:
            self.data.qvel[:] = np.asarray(qvel, dtype=np.float64)
        mujoco.mj_forward(self.model, self.data)
        self._warnings_seen[:] = self.data.warning.number

    def set_pose(self, q_human: ArrayLike, q_exo: ArrayLike | None = None) -> None:
        """Place the arm (and the exo, default: aligned with the arm) at rest at the given angles, shape (2,)."""
        self.data.qpos[self._hq] = np.asarray(q_human, dtype=np.float64)
        self.data.qpos[self._eq] = self.data.qpos[self._hq] if q_exo is None else np.asarray(q_exo, dtype=np.float64)
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return float(self.data.time)

    def q(self) -> NDArray[np.float64]:
        """Human joint angles (shoulder, elbow), rad, shape (2,) (a copy)."""
        return self.data.qpos[self._hq]

    def dq(self) -> NDArray[np.float64]:
        """Human joint velocities, rad/s, shape (2,) (a copy)."""
        return self.data.qvel[self._hv]

    def q_exo(self) -> NDArray[np.float64]:
        """Exoskeleton joint angles (encoders), rad, shape (2,) (a copy)."""
        return self.data.qpos[self._eq]

    def dq_exo(self) -> NDArray[np.float64]:
        """Exoskeleton joint velocities, rad/s, shape (2,) (a copy)."""
        return self.data.qvel[self._ev]

    def qpos(self) -> NDArray[np.float64]:
        """Full ``qpos`` (a copy), shape (nq,)."""
        return self.data.qpos.copy()

    def qvel(self) -> NDArray[np.float64]:
        """Full ``qvel`` (a copy), shape (nv,)."""
        return self.data.qvel.copy()

    # actuation ---------------------------------------------------------------------------------
    def set_torques(self, tau_human: ArrayLike, tau_exo: ArrayLike) -> None:
        """Command patient muscle torques and exo motor torques, each shape (2,), N m."""
        self.data.ctrl[self._hu] = tau_human
        self.data.ctrl[self._eu] = tau_exo

    def step(self, nstep: int = 1) -> None:
        """Advance the physics by ``nstep`` steps of ``model.opt.timestep`` (in C)."""
        mujoco.mj_step(self.model, self.data, nstep=nstep)

    # measurements -----------------------------------------------------------------------------
    def interaction_torque(self) -> NDArray[np.float64]:
        """Torque the cuffs apply to the human joints, N m, shape (2,) (positive = flexing)."""
        return cuff_torques(self.data.qfrc_passive, self.data.qvel, self.model.dof_damping)[self._hv]

    def exo_interaction_torque(self) -> NDArray[np.float64]:
        """Torque the cuffs apply to the exo joints, N m, shape (2,): what the exo's torque sensors read."""
        return cuff_torques(self.data.qfrc_passive, self.data.qvel, self.model.dof_damping)[self._ev]

    def cuff_forces(self) -> NDArray[np.float64]:
        """Tension of each cuff spring (``CUFF_TENDONS`` order), N, shape (4,): ``-k (L - L0) - b dL``."""
        m, d, t = self.model, self.data, self._ten
        stretch = d.ten_length[t] - m.tendon_lengthspring[t, 0]
        return -m.tendon_stiffness[t] * stretch - m.tendon_damping[t] * d.ten_velocity[t]

    def body_poses(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World positions (B, 3) and quaternions (B, 4, wxyz) of :data:`~low_layer.model.BODY_NAMES` (copies)."""
        return self.data.xpos[self._bodies], self.data.xquat[self._bodies]

    def new_warnings(self) -> tuple[str, ...]:
        """Names of MuJoCo warnings raised since the last reset or call (e.g. ``mjWARN_BADQACC``)."""
        counts = self.data.warning.number.astype(np.int64)
        fresh = np.flatnonzero(counts > self._warnings_seen)
        self._warnings_seen[:] = counts
        return tuple(_WARNING_NAMES.get(int(i), str(i)) for i in fresh)

    def divergence(self, max_speed: float = MAX_SPEED) -> str | None:
        """Why the simulation is invalid (:func:`divergence` of the state, or new MuJoCo warnings), else None."""
        why = divergence(self.data.qpos, self.data.qvel, max_speed)
        if why is not None:
            return why
        warns = self.new_warnings()
        return "MuJoCo warning: " + ", ".join(warns) if warns else None
