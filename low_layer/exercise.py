"""The reaching exercise: a cyclic sequence of joint-space targets joined by minimum-jerk reaches.

Joint order is ``(shoulder, elbow)`` everywhere, angles in rad: shoulder flexion measured from the
arm hanging down (0) and lifting forward (positive), elbow flexion from the straight arm (0).

An exercise visits ``targets[0] -> targets[1] -> ... -> targets[K-1] -> targets[0] -> ...``. Each
*segment* is one reach of ``reach_time`` seconds (minimum-jerk, Flash & Hogan 1985) followed by a hold
of ``hold_time`` seconds at the new target; a *repetition* is one segment. At ``t = 0`` the reference
rests at ``targets[0]`` with zero velocity, so a block can start with the arm at the first target.

The reference is cheap to evaluate for a whole time grid at once (``exercise.reference(time)``): the
block runner precomputes it for the block rather than calling it per step, with
:func:`block_reference`, which adds a minimum-jerk lead-in when a block starts away from the first
target.

:class:`Exercise` is the planar arm's; :class:`JointExercise` is the same cyclic exercise for an arm
of any number of joints (targets of length n, validated against the arm's joint ranges), with the
same reference, repetitions and lead-in (:func:`block_reference` takes either).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from low_layer.errors import LowLayerError, is_number

__all__ = [
    "ARM4_EXERCISE",
    "DEFAULT_EXERCISES",
    "DEFAULT_EXERCISE",
    "ELBOW_RANGE",
    "LEAD_IN_TOLERANCE",
    "SHOULDER_RANGE",
    "BlockReference",
    "Exercise",
    "ExerciseError",
    "JointExercise",
    "block_reference",
    "minimum_jerk",
]

#: Human active range of motion used to validate targets (rad): shoulder flexion 0-180 deg
#: (extension to -60 deg) (AAOS normal ranges; Norkin & White).
SHOULDER_RANGE: Final = (-1.0472, 3.1416)
#: Human active range of motion used to validate targets (rad): elbow flexion 0-150 deg (AAOS
#: normal ranges; Norkin & White).
ELBOW_RANGE: Final = (0.0, 2.618)


class ExerciseError(LowLayerError):
    """An exercise is malformed; the message names the field."""


def minimum_jerk(
    t: ArrayLike, q0: ArrayLike, qf: ArrayLike, T: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Minimum-jerk point-to-point profile ``q0 + (qf - q0)(10 s^3 - 15 s^4 + 6 s^5)``, ``s = t / T``.

    Before ``t = 0`` the profile rests at ``q0``, after ``t = T`` at ``qf`` (velocity and acceleration
    zero), so it can be evaluated on any time grid.

    Parameters
    ----------
    t : array_like, shape (...)
        Time since the start of the reach, s.
    q0, qf : array_like, shape (n,) or broadcastable to (..., n)
        Start and final positions.
    T : float
        Reach duration, s, > 0.

    Returns
    -------
    q, dq, ddq : ndarray, shape (..., n)
        Position, velocity (per s) and acceleration (per s^2).
    """
    if not T > 0:
        raise ExerciseError(f"T: reach duration must be > 0, got {T}")
    s = np.clip(np.asarray(t, dtype=np.float64) / T, 0.0, 1.0)[..., None]
    q0 = np.asarray(q0, dtype=np.float64)
    delta = np.asarray(qf, dtype=np.float64) - q0
    s2 = s * s
    pos = s2 * s * (10.0 + s * (-15.0 + 6.0 * s))
    vel = s2 * (30.0 + s * (-60.0 + 30.0 * s)) / T
    acc = s * (60.0 + s * (-180.0 + 120.0 * s)) / (T * T)
    return q0 + delta * pos, delta * vel, delta * acc


class _Cycle:
    """What a cyclic reaching exercise does with its targets: minimum-jerk reaches and holds, in turn.

    Shared by :class:`Exercise` (the planar arm's two joints) and :class:`JointExercise` (n joints);
    the subclass holds ``targets`` (K, n), ``reach_time`` and ``hold_time``.
    """

    targets: tuple[tuple[float, ...], ...]
    reach_time: float
    hold_time: float

    def _check_times(self) -> None:
        # is_number first: np.isfinite raises TypeError on a str, and a bool is not a duration
        if not (is_number(self.reach_time) and np.isfinite(self.reach_time) and self.reach_time > 0):
            raise ExerciseError(f"reach_time: must be a finite number > 0 s, got {self.reach_time!r}")
        if not (is_number(self.hold_time) and np.isfinite(self.hold_time) and self.hold_time >= 0):
            raise ExerciseError(f"hold_time: must be a finite number >= 0 s, got {self.hold_time!r}")

    def _set_table(self, arr: NDArray[np.float64]) -> None:
        table = arr.copy()
        table.setflags(write=False)
        object.__setattr__(self, "_table", table)

    @property
    def segment_time(self) -> float:
        """Duration of one repetition (one reach plus its hold), s."""
        return self.reach_time + self.hold_time

    @property
    def period(self) -> float:
        """Duration of one full cycle through all targets, s."""
        return len(self.targets) * self.segment_time

    @property
    def target_array(self) -> NDArray[np.float64]:
        """The targets as a read-only array, shape (K, n)."""
        return self._table  # type: ignore[attr-defined]

    def repetition_index(self, t: ArrayLike) -> NDArray[np.intp]:
        """Index of the repetition (segment) under way at time ``t`` (0 for ``t < segment_time``).

        Parameters
        ----------
        t : array_like, shape (...)
            Time since the start of the exercise, s (negative times count as 0).

        Returns
        -------
        ndarray of intp, shape (...)
        """
        t = np.maximum(np.asarray(t, dtype=np.float64), 0.0)
        return np.floor(t / self.segment_time).astype(np.intp)

    def reference(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Reference joint trajectory at time(s) ``t``.

        Parameters
        ----------
        t : array_like, shape (...)
            Time since the start of the exercise, s (negative times give ``targets[0]`` at rest).

        Returns
        -------
        q, dq, ddq : ndarray, shape (..., n)
            Reference angles (rad), velocities (rad/s) and accelerations (rad/s^2), in the arm's joint
            order (``(shoulder, elbow)`` for an :class:`Exercise`).
        """
        t = np.maximum(np.asarray(t, dtype=np.float64), 0.0)
        seg = np.floor(t / self.segment_time)
        local = t - seg * self.segment_time
        k = seg.astype(np.intp) % len(self.targets)
        table = self.target_array
        return minimum_jerk(local, table[k], table[(k + 1) % len(self.targets)], self.reach_time)


@dataclass(frozen=True)
class Exercise(_Cycle):
    """A cyclic reaching exercise in the sagittal plane.

    Attributes
    ----------
    targets : tuple of (float, float), length K >= 2
        Joint-space targets ``(shoulder, elbow)``, rad, visited cyclically; within
        :data:`SHOULDER_RANGE` and :data:`ELBOW_RANGE`.
    reach_time : float
        Duration of each minimum-jerk reach, s, > 0.
    hold_time : float
        Hold at each target after the reach, s, >= 0.
    name : str
        Label for logs.
    """

    targets: tuple[tuple[float, float], ...]
    reach_time: float = 1.5
    hold_time: float = 0.5
    name: str = "custom"

    def __post_init__(self) -> None:
        try:
            arr = np.array(self.targets, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ExerciseError(f"targets: not a numeric (K, 2) array ({exc})") from None
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 2:
            raise ExerciseError(f"targets: expected shape (K >= 2, 2) of (shoulder, elbow), got {arr.shape}")
        for j, (joint, (lo, hi)) in enumerate((("shoulder", SHOULDER_RANGE), ("elbow", ELBOW_RANGE))):
            bad = np.flatnonzero(~((arr[:, j] >= lo) & (arr[:, j] <= hi)))
            if bad.size:
                k = int(bad[0])
                raise ExerciseError(f"targets[{k}]: {joint} angle {arr[k, j]} rad outside the human range [{lo}, {hi}]")
        self._check_times()
        object.__setattr__(self, "targets", tuple((float(a), float(b)) for a, b in arr))
        self._set_table(arr)


@dataclass(frozen=True)
class JointExercise(_Cycle):
    """A cyclic reaching exercise in the joint space of an arm of n joints (:class:`Exercise`'s rules).

    The targets are visited cyclically by minimum-jerk reaches and holds exactly as an
    :class:`Exercise`'s; only the joint count and the ranges the targets must lie in come from the arm
    (for example ``ArmExo(spec=arm_spec("arm4")).human_range``).

    Attributes
    ----------
    targets : tuple of tuple of float, shape (K >= 2, n)
        Joint-space targets, rad, in the arm's joint order, visited cyclically.
    ranges : tuple of (float, float), length n
        Each joint's allowed range ``(lo, hi)``, rad (``lo <= hi``, finite); every target lies inside.
    joints : tuple of str, length n or 0
        The joints' names for messages (default: ``joint 0``, ``joint 1``, ...).
    reach_time : float
        Duration of each minimum-jerk reach, s, > 0.
    hold_time : float
        Hold at each target after the reach, s, >= 0.
    name : str
        Label for logs.
    """

    targets: tuple[tuple[float, ...], ...]
    ranges: tuple[tuple[float, float], ...]
    joints: tuple[str, ...] = ()
    reach_time: float = 1.5
    hold_time: float = 0.5
    name: str = "custom"

    def __post_init__(self) -> None:
        try:
            limits = np.array(self.ranges, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ExerciseError(f"ranges: not a numeric (n, 2) array ({exc})") from None
        if limits.ndim != 2 or limits.shape[1] != 2 or limits.shape[0] < 1:
            raise ExerciseError(f"ranges: expected shape (n >= 1, 2) of (lo, hi) per joint, got {limits.shape}")
        bad_range = np.flatnonzero(~(np.isfinite(limits).all(axis=1) & (limits[:, 0] <= limits[:, 1])))
        if bad_range.size:
            j = int(bad_range[0])
            raise ExerciseError(f"ranges[{j}]: expected finite lo <= hi, got {tuple(limits[j])}")
        n = limits.shape[0]
        if len(self.joints) not in (0, n):
            raise ExerciseError(f"joints: expected {n} names (one per range) or none, got {len(self.joints)}")
        names = tuple(self.joints) if self.joints else tuple(f"joint {j}" for j in range(n))
        try:
            arr = np.array(self.targets, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ExerciseError(f"targets: not a numeric (K, {n}) array ({exc})") from None
        if arr.ndim != 2 or arr.shape[1] != n or arr.shape[0] < 2:
            raise ExerciseError(f"targets: expected shape (K >= 2, {n}) (one angle per range), got {arr.shape}")
        outside = ~((arr >= limits[:, 0]) & (arr <= limits[:, 1]))
        if outside.any():
            k, j = (int(i) for i in np.argwhere(outside)[0])
            lo, hi = limits[j]
            raise ExerciseError(f"targets[{k}]: {names[j]} angle {arr[k, j]} rad outside its range [{lo}, {hi}]")
        self._check_times()
        object.__setattr__(self, "targets", tuple(tuple(float(x) for x in row) for row in arr))
        object.__setattr__(self, "ranges", tuple((float(lo), float(hi)) for lo, hi in limits))
        object.__setattr__(self, "joints", tuple(self.joints))
        self._set_table(arr)

    @property
    def n_joints(self) -> int:
        """Number of joints, n."""
        return len(self.ranges)


#: Home (hand near the waist, elbow flexed ~80 deg) -> forward reach (shoulder 63 deg, elbow 17 deg)
#: -> home -> high reach (shoulder 86 deg, elbow 34 deg). A 1.5 s reach of ~1 rad is a moderate
#: therapy pace (peak joint speed about 1.3 rad/s, i.e. 75 deg/s), within the exoskeleton's range.
DEFAULT_EXERCISE: Final = Exercise(
    targets=((0.30, 1.40), (1.10, 0.30), (0.30, 1.40), (1.50, 0.60)),
    reach_time=1.5,
    hold_time=0.5,
    name="sagittal_reach",
)


#: ``arm4``'s default: the same reaches in 3D. Home (hand near the waist, upper arm 17 deg out to the
#: side, elbow flexed 80 deg) -> forward reach (shoulder flexed 63 deg, elbow 17 deg) -> home -> a
#: high reach forward and out to the side (flexion 69 deg, abduction 46 deg, elbow 34 deg); rotation
#: neutral. Inside ``arm4``'s exo ranges (``assets/arm4/README.md``).
ARM4_EXERCISE: Final = JointExercise(
    targets=((0.30, 0.30, 0.0, 1.40), (1.10, 0.30, 0.0, 0.30), (0.30, 0.30, 0.0, 1.40), (1.20, 0.80, 0.0, 0.60)),
    ranges=((-0.6981, 2.0944), (-0.5236, 1.3963), (-1.0472, 1.0472), (0.0, 2.0944)),
    joints=("shoulder_flex", "shoulder_abd", "shoulder_rot", "elbow"),  # arm_spec("arm4").human_joints
    reach_time=1.5,
    hold_time=0.5,
    name="reach_3d",
)

#: Each arm's default exercise, by arm name (:data:`low_layer.model.ARMS`).
DEFAULT_EXERCISES: Final = MappingProxyType({"arm_exo": DEFAULT_EXERCISE, "arm4": ARM4_EXERCISE})


#: A block that starts farther than this (rad, any human joint) from the exercise's first target
#: begins with a minimum-jerk lead-in back to it (see :func:`block_reference`).
LEAD_IN_TOLERANCE: Final = 0.02


@dataclass(frozen=True)
class BlockReference:
    """The reference a block plays, one row per control step.

    Attributes
    ----------
    q, dq, ddq : ndarray, shape (T, n)
        rad, rad/s, rad/s^2 (n = 2 for an :class:`Exercise`, a :class:`JointExercise`'s n).
    repetition : ndarray of intp, shape (T,)
        Repetition index; the lead-in counts as repetition -1.
    """

    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    ddq: NDArray[np.float64]
    repetition: NDArray[np.intp]


def block_reference(exercise: Exercise | JointExercise, times: ArrayLike, q_start: ArrayLike) -> BlockReference:
    """The block's reference: the exercise, after a lead-in from where the arm is if it is elsewhere.

    A block that continues from a previous one usually starts mid-exercise, away from the first
    target. As a therapist would, the block then first guides the arm back to the start with a
    minimum-jerk reach of the exercise's ``reach_time`` (from rest), and the exercise proper
    starts after it. Without the lead-in the reference would jump, and stiff controllers would
    trip the speed limit at the start of the block.

    Parameters
    ----------
    exercise : Exercise or JointExercise
    times : array_like, shape (T,)
        Block times, s.
    q_start : array_like, shape (n,)
        Human joint angles at the start, rad (n = 2 for an :class:`Exercise`).
    """
    q0 = np.asarray(exercise.target_array[0], dtype=np.float64)
    q_start = np.asarray(q_start, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    if q_start.shape != q0.shape:
        raise ExerciseError(f"q_start: expected shape {q0.shape} (one angle per joint), got {q_start.shape}")
    if np.max(np.abs(q_start - q0)) <= LEAD_IN_TOLERANCE:
        q, dq, ddq = exercise.reference(times)
        return BlockReference(q, dq, ddq, exercise.repetition_index(times))
    lead = exercise.reach_time
    q, dq, ddq = exercise.reference(times - lead)
    rep = exercise.repetition_index(times - lead)
    early = times < lead
    if early.any():
        lq, ldq, lddq = minimum_jerk(times[early], q_start, q0, lead)
        q[early], dq[early], ddq[early] = lq, ldq, lddq
        rep = np.where(early, -1, rep)
    return BlockReference(q, dq, ddq, rep)
