"""MuJoCo wrapper of the arm-exoskeleton model in ``assets/arm_exo/``: named, copying access to the state.

:class:`ArmExo` holds a compiled model and its data and gives named access that copies out of
``MjData``: angles, velocities, torques, interaction torques from the cuff springs, body poses; it
also checks MuJoCo's warning counters and detects a diverging simulation. :class:`ArmIndex` names
the addresses of the model's joints, actuators, tendons and bodies, so that a hot loop can bind
``MjData`` views once and still read them by name. Both read the element names from an arm's
:class:`~low_layer.model.ArmSpec` (any number of joints); the default is the planar arm.

Two physical quantities are defined here, once, as pure functions used by every reader (the
wrapper's methods, the block runner's hot loop and its trace):

- :func:`cuff_torques`: the generalized force the cuff springs apply, from ``qfrc_passive``;
- :func:`divergence`: why a state is not a valid simulation state.

The model's files and compilation are in :mod:`low_layer.model`, the anthropometric tables in
:mod:`low_layer.anthropometry` and the rigid-body model a controller may know in
:mod:`low_layer.rigid` (any chain's: :mod:`low_layer.rigid_chain`). Joint order is the spec's
(``(shoulder, elbow)`` for the planar arm), n joints; angles in rad, torques in N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final, TypeVar

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .jit import compiled
from .model import ARMS, DEFAULT_ARM, ArmSpec, load_model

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


#: The planar arm's spec, :class:`ArmIndex`'s and :class:`ArmExo`'s default.
_PLANAR: Final = ARMS[DEFAULT_ARM]


@dataclass(frozen=True)
class ArmIndex:
    """Addresses of the named elements of an arm's spec in a compiled model (the spec's joint order).

    Attributes
    ----------
    human_qpos, exo_qpos : tuple of int, length n
        ``qpos`` addresses of the spec's ``human_joints`` / ``exo_joints`` (planar arm:
        :data:`~low_layer.model.HUMAN_JOINTS` / :data:`~low_layer.model.EXO_JOINTS`, n = 2).
    human_dof, exo_dof : tuple of int, length n
        ``qvel`` (dof) addresses of the same joints.
    human_actuators, exo_actuators : tuple of int, length n
        ``ctrl`` indices of the spec's ``human_actuators`` / ``exo_actuators``.
    cuff_tendons : tuple of int, length C
        Tendon ids of the spec's ``cuff_tendons`` (planar arm: C = 4, arm4: C = 8).
    bodies : tuple of int, length B
        Body ids of the spec's ``body_names``.
    """

    human_qpos: tuple[int, ...]
    exo_qpos: tuple[int, ...]
    human_dof: tuple[int, ...]
    exo_dof: tuple[int, ...]
    human_actuators: tuple[int, ...]
    exo_actuators: tuple[int, ...]
    cuff_tendons: tuple[int, ...]
    bodies: tuple[int, ...]

    @property
    def n_joints(self) -> int:
        """Number of human joints (equal to the exo's), n."""
        return len(self.human_qpos)

    @classmethod
    def of(cls, m: mujoco.MjModel, spec: ArmSpec = _PLANAR) -> ArmIndex:
        """Look every name of ``spec`` (default: the planar arm) up in ``m``.

        Raises
        ------
        KeyError
            Naming the arm and the element of ``spec`` that ``m`` lacks (``m`` is another arm's model?).
        ValueError
            If the spec's human and exo joints and actuators are not all of one length.
        """
        n = len(spec.human_joints)
        lengths = {len(x) for x in (spec.exo_joints, spec.human_actuators, spec.exo_actuators)}
        if n == 0 or lengths != {n}:
            raise ValueError(
                f"arm {spec.name!r}: expected n >= 1 human and exo joints and actuators alike, got "
                f"{n}, {len(spec.exo_joints)}, {len(spec.human_actuators)}, {len(spec.exo_actuators)}"
            )

        def find(kind: str, name: str) -> Any:
            try:
                return getattr(m, kind)(name)
            except KeyError:
                raise KeyError(
                    f"arm {spec.name!r}: the model has no {kind} {name!r} (a model of another arm?)"
                ) from None

        def qpos(names: tuple[str, ...]) -> tuple[int, ...]:
            return tuple(int(find("joint", j).qposadr[0]) for j in names)

        def dof(names: tuple[str, ...]) -> tuple[int, ...]:
            return tuple(int(find("joint", j).dofadr[0]) for j in names)

        def ids(kind: str, names: tuple[str, ...]) -> tuple[int, ...]:
            return tuple(int(find(kind, x).id) for x in names)

        return cls(
            human_qpos=qpos(spec.human_joints),
            exo_qpos=qpos(spec.exo_joints),
            human_dof=dof(spec.human_joints),
            exo_dof=dof(spec.exo_joints),
            human_actuators=ids("actuator", spec.human_actuators),
            exo_actuators=ids("actuator", spec.exo_actuators),
            cuff_tendons=ids("tendon", spec.cuff_tendons),
            bodies=ids("body", spec.body_names),
        )


class ArmExo:
    """A compiled arm-exo model and its data, with named access that copies out of ``MjData``.

    Parameters
    ----------
    model : mujoco.MjModel, optional
        Defaults to ``load_model(arm=spec.name)`` (:func:`~low_layer.model.load_model`).
    spec : ArmSpec
        The arm whose element names to use (default: the planar arm, :data:`~low_layer.model.ARMS`
        ``["arm_exo"]``); ``model`` must be a model of that arm.

    Attributes
    ----------
    model : mujoco.MjModel
    data : mujoco.MjData
    spec : ArmSpec
    index : ArmIndex
        Addresses of the named elements.
    human_range, exo_range : ndarray, shape (n, 2)
        Joint ranges ``[[lo, hi], ...]`` in the spec's joint order, rad.
    exo_torque_limit : ndarray, shape (n,)
        Exo motor limits, N m.

    Raises
    ------
    ValueError
        If the model has gravity compensation or fluid forces (:func:`cuff_torques` would be wrong).
    KeyError
        If ``model`` lacks an element of ``spec`` (:meth:`ArmIndex.of`).
    """

    def __init__(self, model: mujoco.MjModel | None = None, spec: ArmSpec = _PLANAR) -> None:
        self.model = load_model(arm=spec.name) if model is None else model
        self.spec = spec
        m = self.model
        if m.ngravcomp or m.opt.density or m.opt.viscosity:
            raise ValueError("model: expected no gravity compensation or fluid forces (cuff torques use qfrc_passive)")
        self.data = mujoco.MjData(m)
        self.index = ix = ArmIndex.of(m, spec)
        self._hq, self._eq = np.array(ix.human_qpos), np.array(ix.exo_qpos)
        self._hv, self._ev = np.array(ix.human_dof), np.array(ix.exo_dof)
        self._hu, self._eu = np.array(ix.human_actuators), np.array(ix.exo_actuators)
        self._ten, self._bodies = np.array(ix.cuff_tendons), np.array(ix.bodies)
        self.human_range = m.jnt_range[[m.joint(n).id for n in spec.human_joints]].copy()
        self.exo_range = m.jnt_range[[m.joint(n).id for n in spec.exo_joints]].copy()
        self.exo_torque_limit = m.actuator_ctrlrange[self._eu, 1].copy()
        for a in (self._hq, self._eq, self._hv, self._ev, self._hu, self._eu, self._ten, self._bodies,
                  self.human_range, self.exo_range, self.exo_torque_limit):  # fmt: skip
            a.setflags(write=False)  # shared by the arm's twins
        self._warnings_seen = np.zeros(len(self.data.warning), dtype=np.int64)
        self.reset()

    def twin(self, data: mujoco.MjData | None = None) -> ArmExo:
        """Another arm of this model and spec, at the home keyframe, without looking its addresses up again.

        Parameters
        ----------
        data : mujoco.MjData, optional
            A data of this model to reuse (reset here: nothing of its past stays); default a new one.

        Returns
        -------
        ArmExo
            Sharing this arm's model, spec, index and ranges (read-only), with its own ``MjData``.
        """
        twin = object.__new__(ArmExo)
        twin.__dict__.update(self.__dict__)
        twin.data = mujoco.MjData(self.model) if data is None else data
        twin._warnings_seen = np.zeros(len(twin.data.warning), dtype=np.int64)
        twin.reset()
        return twin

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
        """Place the arm (and the exo, default: aligned with the arm) at rest at the given angles, shape (n,)."""
        self.data.qpos[self._hq] = np.asarray(q_human, dtype=np.float64)
        self.data.qpos[self._eq] = self.data.qpos[self._hq] if q_exo is None else np.asarray(q_exo, dtype=np.float64)
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return float(self.data.time)

    def q(self) -> NDArray[np.float64]:
        """Human joint angles (the spec's order), rad, shape (n,) (a copy)."""
        return self.data.qpos[self._hq]

    def dq(self) -> NDArray[np.float64]:
        """Human joint velocities, rad/s, shape (n,) (a copy)."""
        return self.data.qvel[self._hv]

    def q_exo(self) -> NDArray[np.float64]:
        """Exoskeleton joint angles (encoders), rad, shape (n,) (a copy)."""
        return self.data.qpos[self._eq]

    def dq_exo(self) -> NDArray[np.float64]:
        """Exoskeleton joint velocities, rad/s, shape (n,) (a copy)."""
        return self.data.qvel[self._ev]

    def qpos(self) -> NDArray[np.float64]:
        """Full ``qpos`` (a copy), shape (nq,)."""
        return self.data.qpos.copy()

    def qvel(self) -> NDArray[np.float64]:
        """Full ``qvel`` (a copy), shape (nv,)."""
        return self.data.qvel.copy()

    # actuation ---------------------------------------------------------------------------------
    def set_torques(self, tau_human: ArrayLike, tau_exo: ArrayLike) -> None:
        """Command patient muscle torques and exo motor torques, each shape (n,), N m."""
        self.data.ctrl[self._hu] = tau_human
        self.data.ctrl[self._eu] = tau_exo

    def step(self, nstep: int = 1) -> None:
        """Advance the physics by ``nstep`` steps of ``model.opt.timestep`` (in C)."""
        mujoco.mj_step(self.model, self.data, nstep=nstep)

    # measurements -----------------------------------------------------------------------------
    def interaction_torque(self) -> NDArray[np.float64]:
        """Torque the cuffs apply to the human joints, N m, shape (n,) (positive = flexing)."""
        return cuff_torques(self.data.qfrc_passive, self.data.qvel, self.model.dof_damping)[self._hv]

    def exo_interaction_torque(self) -> NDArray[np.float64]:
        """Torque the cuffs apply to the exo joints, N m, shape (n,): what the exo's torque sensors read."""
        return cuff_torques(self.data.qfrc_passive, self.data.qvel, self.model.dof_damping)[self._ev]

    def cuff_forces(self) -> NDArray[np.float64]:
        """Tension of each cuff spring (the spec's ``cuff_tendons`` order), N, shape (C,): ``-k (L - L0) - b dL``."""
        m, d, t = self.model, self.data, self._ten
        stretch = d.ten_length[t] - m.tendon_lengthspring[t, 0]
        return -m.tendon_stiffness[t] * stretch - m.tendon_damping[t] * d.ten_velocity[t]

    def body_poses(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World positions (B, 3) and quaternions (B, 4, wxyz) of the spec's ``body_names`` (copies)."""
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
