"""What an exercise block returns and what carries over to the next one.

- :class:`LowLevelState`: everything that carries over between blocks (patient, controller memory,
  arm pose, last exo torque); pass ``result.final_state`` as ``state=`` to the next
  :func:`~low_layer.block.run_block`.
- :class:`BlockResult`: the outcome of one block (status, events, metrics, trace, final state),
  with :class:`BlockEvent`, the named scalar :class:`BlockMetrics` and the read-only time series
  :class:`BlockTrace`.
- :class:`BlockError`: a bad argument to :func:`~low_layer.block.run_block` (an invalid
  :class:`LowLevelState` is one).

All are frozen and picklable (campaign workers send them between processes); the arrays they hold
are read-only copies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from low_layer.errors import LowLayerError

from .controllers import ControllerState
from .patient import PatientState

__all__ = [
    "BlockError",
    "BlockEvent",
    "BlockMetrics",
    "BlockResult",
    "BlockTrace",
    "LowLevelState",
    "readonly",
]


class BlockError(LowLayerError):
    """Bad argument to :func:`~low_layer.block.run_block`; the message names the parameter."""


@dataclass(frozen=True)
class BlockEvent:
    """Something that happened during a block.

    Attributes
    ----------
    time : float
        Block time, s.
    kind : str
        ``"safety_stop:<reason>"``, ``"diverged"`` or ``"mujoco_warning"``.
    message : str
    """

    time: float
    kind: str
    message: str


def readonly(a: ArrayLike) -> NDArray[np.float64]:
    """``a`` as a read-only contiguous float64 array (a copy, unless ``a`` already is contiguous float64)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class LowLevelState:
    """Everything that carries over to the next block.

    Attributes
    ----------
    patient : PatientState
        Fatigue, slacking effort, reflex history, noise state.
    controller : ControllerState
        Name and assistance level of the controller that ran.
    memory : tuple of ControllerState
        The last state of every controller that has run, one per name, sorted by name: an adaptive
        controller resumes its learned assistance even when other controllers ran in between (as a
        device keeps its per-patient parameters).
    qpos : ndarray, shape (nq,), or None
        The model's joint positions (planar arm: shoulder, elbow, exo_shoulder, exo_elbow); None:
        start at rest at the exercise's first target, exo aligned.
    qvel : ndarray, shape (nv,), or None
        Joint velocities (None: zero).
    tau_exo : ndarray, shape (n_joints,)
        Last applied exo torque, N m (the next block's rate limit starts from it: bumpless switching).
    """

    patient: PatientState = field(default_factory=PatientState)
    controller: ControllerState = field(default_factory=ControllerState)
    qpos: NDArray[np.float64] | None = None
    qvel: NDArray[np.float64] | None = None
    tau_exo: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    memory: tuple[ControllerState, ...] = ()

    def __post_init__(self) -> None:
        if not all(isinstance(m, ControllerState) for m in self.memory):
            raise BlockError("state.memory: expected a tuple of ControllerState")
        object.__setattr__(self, "memory", tuple(sorted(self.memory, key=lambda m: m.name)))
        for name in ("qpos", "qvel", "tau_exo"):
            value = getattr(self, name)
            if value is None and name != "tau_exo":
                continue
            try:
                a = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):  # strings, ragged nesting, objects
                raise BlockError(
                    f"state.{name}: expected a vector of numbers (one per joint or dof), got {value!r}"
                ) from None
            if a.ndim != 1 or a.size < 1:
                raise BlockError(f"state.{name}: expected a vector (one value per joint or dof), got shape {a.shape}")
            if not np.isfinite(a).all():
                raise BlockError(f"state.{name}: must be finite, got {a}")
            object.__setattr__(self, name, readonly(a.copy()))
        if not isinstance(self.patient, PatientState):
            raise BlockError(f"state.patient: expected PatientState, got {type(self.patient).__name__}")
        if not isinstance(self.controller, ControllerState):
            raise BlockError(f"state.controller: expected ControllerState, got {type(self.controller).__name__}")


@dataclass(frozen=True)
class BlockTrace:
    """Time series of a block at the control rate (T samples), plus body poses at ~50 Hz (F frames).

    All arrays are read-only; joint order ``(shoulder, elbow)``.

    Attributes
    ----------
    time : ndarray, shape (T,)
        Block time, s.
    q, dq : ndarray, shape (T, 2)
        Human joint angles (rad) and velocities (rad/s).
    q_ref : ndarray, shape (T, 2)
        Exercise reference, rad.
    q_exo : ndarray, shape (T, 2)
        Exo joint angles, rad.
    tau_human, tau_voluntary, tau_reflex : ndarray, shape (T, 2)
        Total patient torque, its voluntary part and its reflex + tone part, N m.
    tau_exo : ndarray, shape (T, 2)
        Applied exo motor torque, N m.
    tau_interaction : ndarray, shape (T, 2)
        Torque the cuffs apply to the human joints, N m.
    fatigue : ndarray, shape (T, 2, 3)
        ``[MA, MR, MF]`` per joint.
    assistance : ndarray, shape (T,)
        The controller's assistance level (0 when it has none).
    body_names : tuple of str, length B
    body_time : ndarray, shape (F,)
    body_pos : ndarray, shape (F, B, 3)
        World positions, m.
    body_quat : ndarray, shape (F, B, 4)
        World orientations, quaternions ``(w, x, y, z)``.
    """

    time: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    q_ref: NDArray[np.float64]
    q_exo: NDArray[np.float64]
    tau_human: NDArray[np.float64]
    tau_voluntary: NDArray[np.float64]
    tau_reflex: NDArray[np.float64]
    tau_exo: NDArray[np.float64]
    tau_interaction: NDArray[np.float64]
    fatigue: NDArray[np.float64]
    assistance: NDArray[np.float64]
    body_names: tuple[str, ...]
    body_time: NDArray[np.float64]
    body_pos: NDArray[np.float64]
    body_quat: NDArray[np.float64]


@dataclass(frozen=True)
class BlockMetrics:
    """The scalar outcome of a block, computed from its trace (:func:`~low_layer.metrics.block_metrics`).

    Every field is a finite float (an empty trace gives zeros; a non-finite value is replaced by 0).
    Means and peaks run over the valid part of the block, both joints and every control step.

    Attributes
    ----------
    tracking_rmse : float
        RMS of ``q - q_ref``, rad.
    patient_effort : float
        Mean absolute voluntary torque, N m.
    exo_effort : float
        Mean absolute applied exo motor torque, N m.
    fatigue : float
        The patient's mean fatigued fraction ``MF`` at the end of the block, 0..1.
    peak_interaction_torque : float
        Largest absolute torque the cuffs apply to a human joint, N m.
    active_rom : float
        Mean over joints of the range of motion times the patient's share of the positive work done
        on the joint, rad.
    rom : float
        Mean over joints of the range of motion, rad.
    mean_interaction_torque : float
        Mean absolute cuff torque on the human joints, N m.
    reflex_torque : float
        Mean absolute reflex + tone torque, N m.
    assistance : float
        The controller's assistance level at the end, 0..1.
    effort_level : float
        The patient's slacking effort level at the end, 0..1.
    valid_duration : float
        Simulated time before a divergence, else the requested duration, s.
    """

    tracking_rmse: float
    patient_effort: float
    exo_effort: float
    fatigue: float
    peak_interaction_torque: float
    active_rom: float
    rom: float
    mean_interaction_torque: float
    reflex_torque: float
    assistance: float
    effort_level: float
    valid_duration: float

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, float) and math.isfinite(v)):
                raise BlockError(f"metrics.{f.name}: expected a finite float, got {v!r}")

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The field names, in declaration order."""
        return tuple(f.name for f in fields(cls))

    def as_dict(self) -> dict[str, float]:
        """The metrics as a plain ``dict`` (for tables and recordings), in declaration order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class BlockResult:
    """Outcome of :func:`~low_layer.block.run_block`.

    Attributes
    ----------
    controller, strategy, patient : str
        Names of what ran.
    seed : int
    duration : float
        Requested duration, s.
    status : {"ok", "safety_stop", "diverged"}
    events : tuple of BlockEvent
    metrics : BlockMetrics
        Named, finite scalar metrics (units in :class:`BlockMetrics`).
    trace : BlockTrace
    final_state : LowLevelState
    arm : str
        The arm it ran on (:data:`~low_layer.model.ARMS`; default the planar ``"arm_exo"``).
        Pass as ``state=`` to the next block.
    """

    controller: str
    strategy: str
    patient: str
    seed: int
    duration: float
    status: str
    events: tuple[BlockEvent, ...]
    metrics: BlockMetrics
    trace: BlockTrace
    final_state: LowLevelState
    arm: str = "arm_exo"
