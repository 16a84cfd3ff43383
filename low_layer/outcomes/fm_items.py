"""Fugl-Meyer upper-extremity items scored 0/1/2 from the 3D arm's unassisted blocks.

The FM-UE (Fugl-Meyer et al. 1975, Scand J Rehabil Med 7:13) scores 33 items 0 (cannot be
performed), 1 (performed partly) or 2 (performed faultlessly); the item wording and the scoring
rules used here are those of the standardized form of Gladstone, Danells & Black (2002), Neurorehabil
Neural Repair 16:232 (their appendix). The four-joint arm ``arm4`` (shoulder flexion, abduction, axial
rotation, elbow; no scapula, forearm rotation, wrist or fingers) performs ten of the items; the
probe (:mod:`low_layer.probe3d`) runs one unassisted block per movement and this module scores the
block traces with the rules below. Joint order everywhere: ``shoulder_flex``, ``shoulder_abd``,
``shoulder_rot``, ``elbow`` (positive: flexion, abduction, internal rotation, elbow flexion), rad.

**Reached fraction.** Each block moves from a start posture towards the item's target posture.
The reached fraction of a joint is the largest share of its excursion ``target - start`` the joint
covered at any moment of the block, in [0, 1] (a move the wrong way counts 0). A component is scored
with the project's thresholds for "none" and "full" (:data:`~low_layer.outcomes.fugl_meyer.NONE`,
:data:`~low_layer.outcomes.fugl_meyer.FULL`): 0 below 5 % of the excursion, 2 from 90 %, else 1.
The two numbers are assumptions (the manual says "cannot be performed", "partial", "full": a 10 %
tolerance on "full" allows for the goniometric error of a rater, and 5 % for motor noise).

Items scored (Gladstone et al. 2002 wording in quotes):

- **A II flexor synergy** (hand from the extended position to the ipsilateral ear): "shoulder
  abduction" (to 90 deg), "shoulder external rotation", "elbow flexion"; each the reached fraction of
  its own joint. The exo's stops cut abduction at 80 deg and external rotation at 60 deg, so the
  target is the exo's range less a margin and "full" is full within it.
- **A II extensor synergy** (hand from the ear to the contralateral knee): "shoulder adduction/internal
  rotation" (one item: both components demanded, so the smaller of the two fractions), "elbow
  extension". Gravity helps both movements from the ear, for a patient as for the model.
- **A III movement combining synergies**: "shoulder flexion 0-90 deg, elbow at 0 deg": 0 "immediate
  abduction or elbow flexion", 1 "abduction or elbow flexion during the late phase of the movement",
  2 faultless.
- **A IV movement out of synergy**: "shoulder abduction 0-90 deg, elbow at 0 deg" (0 "immediate
  ... elbow flexion", 1 "elbow flexion during the late phase", 2 faultless; the forearm's supination
  of the wording is not modelled; the exo's 80 deg stop cuts the range), and "shoulder flexion
  90-180 deg, elbow at 0 deg" (faults as A III; the exo's flexion stop is at 120 deg, so only 90-~114
  deg of the item's 90 are tested, and "full" means full within the exo).
- **D coordination/speed** (finger from knee to nose, five times, as fast as possible): "dysmetria"
  (0 pronounced or unsystematic, 1 slight and systematic, 2 none) and "time" (0 six or more seconds
  slower than the unaffected side, 1 two to five seconds slower, 2 less than two seconds' difference).

**Faults of the isolated movements.** A kept joint counts as faulted once it has moved in the fault's
direction by more than its tolerance from its start: elbow flexion beyond :data:`ELBOW_FAULT_DEG`,
abduction beyond :data:`ABDUCTION_FAULT_DEG` (assumptions: about twice a rater's goniometric error of
5-8 deg, so that motor noise does not fault a healthy arm). The fault is "immediate" when the moving
joint had covered less than :data:`LATE_PHASE` of its excursion at the first faulted sample (the
manual's "immediate" and "late phase" are not quantified: the midpoint is an assumption), and "late"
otherwise. Score: 0 for an immediate fault, at most 1 for a late one, otherwise the excursion score.

**Part D.** The hand (the model's ``hand`` site) moves between two points, knee and face, in
segments of a minimum-jerk reach and a hold. Per segment: the miss is the hand's closest approach to
the segment's target; it *arrives* when it first comes within :data:`ARRIVAL_RADIUS_M`; its lag is
the arrival time less the reference's (the reach's end), and a segment never arrived counts its whole
hold as lag. Dysmetria: median miss of the movements to the face at most :data:`DYSMETRIA_NONE_M` scores 2, at most
:data:`DYSMETRIA_SLIGHT_M` 1, else 0 (assumptions: a fingertip on the nose is within about 2 cm; 5
cm is a clear but small miss). Time: the summed lag over the ten movements stands for "slower than the
unaffected side" (the model has no unaffected side; the reference's pace stands for it): under
:data:`TIME_FULL_S` (2 s) scores 2, under :data:`TIME_NONE_S` (6 s) 1, else 0, the manual's bounds
(its gap between 5 and 6 s is given to 1); and 0 if any movement never arrives (the task was not
performed, the manual's 0 "cannot be performed").

**Continuous points.** Each item's measured quantity also maps to 0..2 *points*, a monotone
piecewise-linear map that equals the item's score wherever it scores 0 or 2 and runs linearly across
the band where it scores 1 (so the points differ from the score only there, by at most one point;
the time item also when a movement never arrived, by up to 1.8). They feed the continuous proxy of
:mod:`low_layer.outcomes.probe3d_score`, which a small change of the patient moves where the items
do not:

- excursion items, reached fraction ``f`` (:func:`excursion_points`): 0 at ``f <= NONE``, 2 at
  ``f >= FULL``, linear between (1 at the partial band's midpoint, 47.5 %). A map from 1 at ``NONE``
  would jump there; this one is continuous and equals the score below ``NONE`` and from ``FULL``;
- isolated movements (A III, A IV, :func:`isolated_points`) without a fault: the excursion map of the
  moving joint's fraction. With a fault the item scores 0 ("immediate") or at most 1 ("late"), so
  the points read how far the moving joint got before the fault, ``p``
  (``IsolatedScore.fault_progress``): 0 at ``p <= NONE``, 1 from :data:`LATE_PHASE`, linear between.
  That is continuous across the immediate/late boundary, equals the faulted score at ``p <= NONE``
  and from ``LATE_PHASE``, and never exceeds the unfaulted value (``p`` is at most the fraction).
  The one jump left is the item's own: the kept joint crossing its tolerance, where the score jumps
  as well;
- dysmetria, median miss ``m`` (:func:`dysmetria_points`): 2 at ``m <= DYSMETRIA_NONE_M``, 0 from
  ``DYSMETRIA_SLIGHT_M``, linear between;
- time, extra time ``x`` (:func:`time_points`): 2 at ``x <= TIME_FULL_S``, 0 from ``TIME_NONE_S``,
  linear between, times the share of the movements that arrived. The item scores 0 if any movement
  never arrives; the points lose each missing arrival's share instead (0 when none arrives, the
  item's rule when all do), so one more arrival moves them by at most 0.2 rather than 2.

The 0-66 proxies built from these items and points, and the probe's whole score (with NIHSS item 5),
are :mod:`low_layer.outcomes.probe3d_score`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from low_layer.errors import LowLayerError, is_number

from .fugl_meyer import FULL, NONE

__all__ = [
    "ABDUCTION_FAULT_DEG",
    "ARRIVAL_RADIUS_M",
    "DYSMETRIA_NONE_M",
    "DYSMETRIA_SLIGHT_M",
    "ELBOW_FAULT_DEG",
    "LATE_PHASE",
    "MOVEMENTS",
    "SCORED_ITEMS",
    "TIME_FULL_S",
    "TIME_NONE_S",
    "CoordinationScore",
    "CoordinationTrace",
    "FMItemError",
    "IsolatedScore",
    "MovementTrace",
    "coordination_items",
    "dysmetria_points",
    "excursion_points",
    "excursion_score",
    "isolated_movement",
    "isolated_points",
    "reached_fraction",
    "time_points",
]

#: Joint indices in ``arm4``'s order.
FLEX, ABD, ROT, ELBOW = 0, 1, 2, 3
#: The movement blocks the items read, by name.
MOVEMENTS: Final = (
    "flexor_synergy",
    "extensor_synergy",
    "shoulder_flexion_0_90",
    "shoulder_abduction_0_90",
    "shoulder_flexion_90_180",
)
#: The ten items scored from the blocks, in the form's order.
SCORED_ITEMS: Final = (
    "A.II.flexor.shoulder_abduction",
    "A.II.flexor.shoulder_external_rotation",
    "A.II.flexor.elbow_flexion",
    "A.II.extensor.shoulder_adduction_internal_rotation",
    "A.II.extensor.elbow_extension",
    "A.III.shoulder_flexion_0_90",
    "A.IV.shoulder_abduction_0_90",
    "A.IV.shoulder_flexion_90_180",
    "D.dysmetria",
    "D.time",
)
#: Elbow flexion beyond the start that faults an item demanding the elbow at 0 deg, deg (assumption).
ELBOW_FAULT_DEG: Final = 15.0
#: Abduction beyond the start that faults a shoulder-flexion item, deg (assumption).
ABDUCTION_FAULT_DEG: Final = 15.0
#: Share of the excursion covered before which a fault is "immediate" (assumption).
LATE_PHASE: Final = 0.5
#: The hand has arrived at a part-D target within this distance, m (assumption).
ARRIVAL_RADIUS_M: Final = 0.05
#: Median miss of part D scored "no dysmetria" (2) and "slight" (1), m (assumptions).
DYSMETRIA_NONE_M, DYSMETRIA_SLIGHT_M = 0.02, 0.05
#: Summed lag of part D scored 2 below the first and 1 below the second, s (Gladstone et al. 2002).
TIME_FULL_S, TIME_NONE_S = 2.0, 6.0

_N_JOINTS: Final = 4


class FMItemError(LowLayerError):
    """Bad input to the FM-UE item scoring; the message names the argument."""


def _array(name: str, value: ArrayLike, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise FMItemError(f"{name}: not a numeric array") from None
    want = "(" + ", ".join("T" if s is None else str(s) for s in shape) + ")"
    if a.ndim != len(shape) or any(s is not None and a.shape[i] != s for i, s in enumerate(shape)):
        raise FMItemError(f"{name}: expected shape {want}, got {a.shape}")
    if a.size == 0:
        raise FMItemError(f"{name}: empty")
    if not np.isfinite(a).all():
        raise FMItemError(f"{name}: non-finite values")
    return a


@dataclass(frozen=True)
class MovementTrace:
    """One movement block: the arm's joint angles, and the posture it started from and aimed at.

    Attributes
    ----------
    q : ndarray, shape (T, 4)
        Joint angles over the block, rad (``arm4`` order).
    start, target : ndarray, shape (4,)
        The item's start and target postures, rad.
    """

    q: NDArray[np.float64]
    start: NDArray[np.float64]
    target: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _array("q", self.q, (None, _N_JOINTS)))
        object.__setattr__(self, "start", _array("start", self.start, (_N_JOINTS,)))
        object.__setattr__(self, "target", _array("target", self.target, (_N_JOINTS,)))


@dataclass(frozen=True)
class CoordinationTrace:
    """The part-D block: the hand's path and the segments' targets.

    Attributes
    ----------
    hand : ndarray, shape (T, 3)
        The ``hand`` site's position, m.
    targets : ndarray, shape (S, 3)
        Each segment's target (knee or face), m.
    starts : ndarray of int, shape (S,)
        First sample of each segment (a segment runs to the next one's start, the last to the end).
    aimed : ndarray of bool, shape (S,)
        The segments whose miss counts for dysmetria (the movements to the face).
    reach_time : float
        The reference's reach per segment, s (it arrives at the target then).
    fs : float
        Sampling rate, Hz.
    """

    hand: NDArray[np.float64]
    targets: NDArray[np.float64]
    starts: NDArray[np.intp]
    aimed: NDArray[np.bool_]
    reach_time: float
    fs: float

    def __post_init__(self) -> None:
        hand = _array("hand", self.hand, (None, 3))
        targets = _array("targets", self.targets, (None, 3))
        starts = np.asarray(self.starts)
        if starts.shape != (targets.shape[0],) or not np.issubdtype(starts.dtype, np.integer):
            raise FMItemError(f"starts: expected {targets.shape[0]} integer sample indices, got {self.starts!r}")
        if starts[0] < 0 or np.any(np.diff(starts) <= 0) or starts[-1] >= hand.shape[0]:
            raise FMItemError(f"starts: expected increasing indices in [0, {hand.shape[0]}), got {starts.tolist()}")
        aimed = np.asarray(self.aimed)
        if aimed.shape != starts.shape or aimed.dtype != np.bool_ or not aimed.any():
            raise FMItemError(f"aimed: expected {starts.size} booleans, at least one True, got {self.aimed!r}")
        for name in ("reach_time", "fs"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
                raise FMItemError(f"{name}: must be a finite number > 0, got {v!r}")
        object.__setattr__(self, "hand", hand)
        object.__setattr__(self, "targets", targets)
        object.__setattr__(self, "starts", starts.astype(np.intp))
        object.__setattr__(self, "aimed", aimed)


def _progress(q: NDArray[np.float64], start: float, target: float, name: str) -> NDArray[np.float64]:
    span = target - start
    if abs(span) < 1e-9:
        raise FMItemError(f"{name}: target equals start ({start} rad), no excursion to score")
    return (q - start) / span


def reached_fraction(q: ArrayLike, start: float, target: float) -> float:
    """The largest share of the excursion ``target - start`` a joint covered, in [0, 1].

    Parameters
    ----------
    q : array_like, shape (T,)
        The joint's angle over the block, rad.
    start, target : float
        Its start and target angles, rad (different).

    Returns
    -------
    float
    """
    a = _array("q", q, (None,))
    return float(np.clip(_progress(a, float(start), float(target), "target").max(), 0.0, 1.0))


def excursion_score(fraction: float) -> int:
    """0 below :data:`~low_layer.outcomes.fugl_meyer.NONE` of the excursion, 2 from ``FULL``, else 1."""
    if isinstance(fraction, bool) or not isinstance(fraction, int | float) or not 0.0 <= fraction <= 1.0:
        raise FMItemError(f"fraction: expected a number in [0, 1], got {fraction!r}")
    return 2 if fraction >= FULL else (1 if fraction >= NONE else 0)


def _number(name: str, value: object, lo: float, hi: float) -> float:
    """``value`` as a float, or an :class:`FMItemError` naming ``name`` unless a finite real number in [lo, hi]."""
    if not is_number(value) or not (math.isfinite(value) and lo <= value <= hi):
        raise FMItemError(f"{name}: expected a finite number in [{lo:g}, {hi:g}], got {value!r}")
    return float(value)


def _ramp(x: float, zero: float, two: float) -> float:
    """0 at ``x`` on ``zero``'s side, 2 at ``two``'s side, linear between (either order of the two)."""
    return 2.0 * min(max((x - zero) / (two - zero), 0.0), 1.0)


def excursion_points(fraction: float) -> float:
    """Continuous points of a reached fraction: 0 at or below ``NONE``, 2 from ``FULL``, linear between.

    Equals :func:`excursion_score` wherever that is 0 or 2; the module docstring says why.

    Parameters
    ----------
    fraction : float
        Reached fraction, in [0, 1].

    Returns
    -------
    float
        Points, 0..2.
    """
    return _ramp(_number("fraction", fraction, 0.0, 1.0), NONE, FULL)


@dataclass(frozen=True)
class IsolatedScore:
    """An isolated movement's score (A III, A IV).

    Attributes
    ----------
    score : int
        0, 1 or 2.
    fraction : float
        Reached fraction of the moving joint.
    fault : str
        ``""`` (none) or the first faulted joint (``"elbow_flexion"``, ``"abduction"``).
    fault_progress : float
        Share of the excursion covered when the fault appeared (nan without a fault).
    """

    score: int
    fraction: float
    fault: str
    fault_progress: float


_FAULTS: Final = {"elbow_flexion": (ELBOW, ELBOW_FAULT_DEG), "abduction": (ABD, ABDUCTION_FAULT_DEG)}


def isolated_movement(trace: MovementTrace, joint: int, kept: tuple[str, ...]) -> IsolatedScore:
    """Score a movement of one joint that must keep others still (the faults of the module docstring).

    Parameters
    ----------
    trace : MovementTrace
    joint : int
        The moving joint's index (0-3).
    kept : tuple of str
        The faults checked, from ``"elbow_flexion"`` and ``"abduction"``.

    Returns
    -------
    IsolatedScore
    """
    if not isinstance(trace, MovementTrace):
        raise FMItemError(f"trace: expected a MovementTrace, got {type(trace).__name__}")
    if isinstance(joint, bool) or joint not in range(_N_JOINTS):
        raise FMItemError(f"joint: expected a joint index 0-3, got {joint!r}")
    unknown = [k for k in kept if k not in _FAULTS]
    if unknown:
        raise FMItemError(f"kept: unknown fault {unknown[0]!r}; known: {sorted(_FAULTS)}")
    q = trace.q
    covered = np.maximum.accumulate(
        np.clip(_progress(q[:, joint], trace.start[joint], trace.target[joint], "trace.target"), 0.0, 1.0)
    )
    fraction = float(covered[-1])
    first, which = q.shape[0], ""
    for name in kept:
        j, tol = _FAULTS[name]
        hit = np.flatnonzero(q[:, j] - trace.start[j] > math.radians(tol))
        if hit.size and hit[0] < first:
            first, which = int(hit[0]), name
    score = excursion_score(fraction)
    if not which:
        return IsolatedScore(score, fraction, "", math.nan)
    at = float(covered[first])
    return IsolatedScore(0 if at < LATE_PHASE else min(score, 1), fraction, which, at)


def isolated_points(score: IsolatedScore) -> float:
    """Continuous points of an isolated movement (A III, A IV), respecting its fault.

    Without a fault the excursion map of the moving joint's fraction (:func:`excursion_points`);
    with one, 0 at a fault progress at or below ``NONE``, 1 from :data:`LATE_PHASE` (the most a
    faulted item scores), linear between (module docstring).

    Parameters
    ----------
    score : IsolatedScore
        From :func:`isolated_movement`.

    Returns
    -------
    float
        Points, 0..2 (0..1 with a fault).
    """
    if not isinstance(score, IsolatedScore):
        raise FMItemError(f"score: expected an IsolatedScore, got {type(score).__name__}")
    fraction = _number("score.fraction", score.fraction, 0.0, 1.0)
    if score.fault == "":
        return excursion_points(fraction)
    if score.fault not in _FAULTS:
        raise FMItemError(f"score.fault: expected '' or one of {sorted(_FAULTS)}, got {score.fault!r}")
    progress = _number("score.fault_progress", score.fault_progress, 0.0, fraction)
    return 0.5 * _ramp(progress, NONE, LATE_PHASE)


@dataclass(frozen=True)
class CoordinationScore:
    """Part D's two scored items.

    Attributes
    ----------
    dysmetria, time : int
        0, 1 or 2.
    miss : ndarray, shape (S,)
        Closest approach to each segment's target, m.
    lag : ndarray, shape (S,)
        Each segment's arrival lag, s (a segment never arrived: its whole hold).
    arrived : ndarray of bool, shape (S,)
    extra_time : float
        Summed lag, s.
    """

    dysmetria: int
    time: int
    miss: NDArray[np.float64]
    lag: NDArray[np.float64]
    arrived: NDArray[np.bool_]
    extra_time: float

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CoordinationScore):
            return NotImplemented
        return all(np.array_equal(getattr(self, f), getattr(other, f)) for f in self.__dataclass_fields__)

    __hash__ = None  # type: ignore[assignment]


def coordination_items(trace: CoordinationTrace) -> CoordinationScore:
    """Score dysmetria and time of part D from the hand's path (rules in the module docstring)."""
    if not isinstance(trace, CoordinationTrace):
        raise FMItemError(f"trace: expected a CoordinationTrace, got {type(trace).__name__}")
    stops = np.append(trace.starts[1:], trace.hand.shape[0])
    miss, lag, arrived = [], [], []
    for a, b, target in zip(trace.starts, stops, trace.targets, strict=True):
        d = np.linalg.norm(trace.hand[a:b] - target, axis=1)
        miss.append(float(d.min()))
        inside = np.flatnonzero(d <= ARRIVAL_RADIUS_M)
        arrived.append(bool(inside.size))
        t_arrive = (inside[0] if inside.size else b - a) / trace.fs
        lag.append(max(t_arrive - trace.reach_time, 0.0))
    extra = float(np.sum(lag))
    median_miss = float(np.median(np.array(miss)[trace.aimed]))
    dysmetria = 2 if median_miss <= DYSMETRIA_NONE_M else (1 if median_miss <= DYSMETRIA_SLIGHT_M else 0)
    time = 0 if not all(arrived) else (2 if extra < TIME_FULL_S else (1 if extra < TIME_NONE_S else 0))
    return CoordinationScore(dysmetria, time, np.array(miss), np.array(lag), np.array(arrived), extra)


def dysmetria_points(median_miss: float) -> float:
    """Continuous points of dysmetria from the median miss at the face.

    2 at a miss up to :data:`DYSMETRIA_NONE_M`, 0 from :data:`DYSMETRIA_SLIGHT_M`, linear between.

    Parameters
    ----------
    median_miss : float
        Median closest approach to the face, m, >= 0.

    Returns
    -------
    float
        Points, 0..2.
    """
    miss = _number("median_miss", median_miss, 0.0, math.inf)
    return _ramp(miss, DYSMETRIA_SLIGHT_M, DYSMETRIA_NONE_M)


def time_points(extra_time: float, arrived: float = 1.0) -> float:
    """Continuous points of part D's time from the extra time and the movements that arrived.

    2 up to :data:`TIME_FULL_S` of extra time, 0 from :data:`TIME_NONE_S`, linear between, times the
    share of the movements that arrived.

    Parameters
    ----------
    extra_time : float
        Summed lag, s, >= 0.
    arrived : float
        Share of the movements that arrived at their target, in [0, 1] (the item scores 0 below 1;
        the points lose that share instead, module docstring).

    Returns
    -------
    float
        Points, 0..2.
    """
    extra = _number("extra_time", extra_time, 0.0, math.inf)
    share = _number("arrived", arrived, 0.0, 1.0)
    return share * _ramp(extra, TIME_NONE_S, TIME_FULL_S)
