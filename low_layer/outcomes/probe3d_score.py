"""The 3D probe's score: its FM-UE items (:mod:`~low_layer.outcomes.fm_items`), 0-66 proxies, NIHSS item 5.

The probe (:mod:`low_layer.probe3d`) hands over its traces; :func:`score_fm_items` scores the ten items
the arm performs by the rules of :mod:`~low_layer.outcomes.fm_items`, builds the proxies below and
estimates NIHSS item 5 with the planar probe's rule
(:func:`~low_layer.outcomes.probe_score.nihss_motor_arm`) on the upper arm's elevation.

**The item-scored 0-66 proxy** (:func:`fm_proxy`): the ten scored items count their points (20 of
66). The 23 items the model cannot perform (46 points) are *imputed*, as
:func:`~low_layer.outcomes.probe_score.fugl_meyer_proxy` does, from what was measured: the items of
part A not performed (reflexes, scapula, forearm rotation, hand to lumbar spine: 18 points) and parts
B and C (wrist and hand, 24 points) score the share of part A's scored points the patient earned
times their maximum, i.e. distal function imputed from proximal function (an assumption that often
fails: hand recovery lags the shoulder's, Twitchell 1951); D's tremor item (2 points) the share of
D's scored points; and A V "normal reflex activity" (2 points) is given only if every scored item of
A IV is 2, as the manual scores it only when part IV is full, then by the part A share. So the proxy
is ``66 x`` a weighted share of the measured points, not an FM-UE assessment. It is reported as the
*item total* (``item_total``), and the FM-UE (:func:`~low_layer.outcomes.fugl_meyer.fugl_meyer_ue`)
reads it.

**The continuous proxy** (:func:`fm_proxy_points`; ``fm_proxy`` of :class:`FMItemScores` and of the
probe). The item total is a step function of what the patient does: a strength gain of a percentage
point moves no item across its threshold, so a trial endpoint built on it cannot see small change
(in a trial on ``arm4`` every arm's item total changed alike). The continuous proxy feeds the same
imputation with the items' continuous *points* instead of their scores: the same ten measured
quantities mapped to 0..2 by piecewise-linear maps that equal the item's score wherever it scores 0
or 2 (:mod:`~low_layer.outcomes.fm_items`, "Continuous points"; faulted isolated movements read how
far the moving joint got before the fault). A V is imputed only with every A IV item at 2; on
points its gate is ``clip(min(A IV points) - 1, 0, 1)``, the integer rule on integer points (1 for
2, 0 for 0 and 1) rising continuously in between. On integer points the two proxies are equal.
This mirrors the planar probe, whose proxy is a continuous composite
(:func:`~low_layer.outcomes.probe_score.fugl_meyer_proxy`) beside the item-scored FM-UE.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Final

import numpy as np
from numpy.typing import ArrayLike

from low_layer.errors import is_number

from .fm_items import (
    ABD,
    ELBOW,
    FLEX,
    MOVEMENTS,
    ROT,
    SCORED_ITEMS,
    CoordinationScore,
    CoordinationTrace,
    FMItemError,
    MovementTrace,
    _array,
    coordination_items,
    dysmetria_points,
    excursion_points,
    excursion_score,
    isolated_movement,
    isolated_points,
    reached_fraction,
    time_points,
)
from .fugl_meyer import FM_UE_MAX
from .probe_score import nihss_motor_arm

__all__ = ["IMPUTED_ITEMS", "FMItemScores", "fm_proxy", "fm_proxy_points", "score_fm_items"]

#: The items the model cannot perform, with their points and the share that imputes them ("A": part A's
#: scored share, "D": part D's, "A.V": part A's share if every scored A IV item is 2, else 0).
IMPUTED_ITEMS: Final = MappingProxyType(
    {
        "A.I.reflexes (biceps/finger flexors, triceps)": (4, "A"),
        "A.II.flexor (shoulder retraction, elevation, forearm supination)": (6, "A"),
        "A.II.extensor.forearm_pronation": (2, "A"),
        "A.III (hand to lumbar spine, pronation-supination at elbow 90)": (4, "A"),
        "A.IV.pronation_supination (elbow 0)": (2, "A"),
        "A.V.normal_reflex_activity": (2, "A.V"),
        "B wrist": (10, "A"),
        "C hand": (14, "A"),
        "D.tremor": (2, "D"),
    }
)
_SCORED_A: Final = 16  # points of the scored part-A items
_SCORED_D: Final = 4


def fm_proxy(items: Mapping[str, int]) -> tuple[float, dict[str, float]]:
    """The 0-66 proxy from the ten scored items (imputation of the module docstring).

    Parameters
    ----------
    items : mapping of str to int
        Every name of :data:`~low_layer.outcomes.fm_items.SCORED_ITEMS`, each 0, 1 or 2.

    Returns
    -------
    total : float
        Scored plus imputed points, 0..66.
    imputed : dict of str to float
        The points given to each item of :data:`IMPUTED_ITEMS`.
    """
    missing = [k for k in SCORED_ITEMS if k not in items]
    if missing:
        raise FMItemError(f"items: missing {missing[0]!r}")
    bad = {k: v for k, v in items.items() if isinstance(v, bool) or v not in (0, 1, 2)}
    if bad:
        k = next(iter(bad))
        raise FMItemError(f"items[{k!r}]: expected 0, 1 or 2, got {bad[k]!r}")
    return _impute({k: items[k] for k in SCORED_ITEMS})


def fm_proxy_points(points: Mapping[str, float]) -> tuple[float, dict[str, float]]:
    """The continuous 0-66 proxy from the ten items' points in [0, 2] (module docstring).

    :func:`fm_proxy`'s imputation on real-valued points; A V's gate is ``clip(min(A IV) - 1, 0, 1)``,
    :func:`fm_proxy`'s rule on integer points (the two totals are equal there).

    Parameters
    ----------
    points : mapping of str to float
        Exactly the names of :data:`~low_layer.outcomes.fm_items.SCORED_ITEMS`, each a number in
        [0, 2] (:func:`~low_layer.outcomes.fm_items.excursion_points`, ``isolated_points``,
        ``dysmetria_points``, ``time_points``).

    Returns
    -------
    total : float
        Points plus imputed points, 0..66.
    imputed : dict of str to float
        The points given to each item of :data:`IMPUTED_ITEMS`.
    """
    if not isinstance(points, Mapping):
        raise FMItemError(f"points: expected a mapping of item name to points, got {type(points).__name__}")
    missing = [k for k in SCORED_ITEMS if k not in points]
    if missing:
        raise FMItemError(f"points: missing {missing[0]!r}")
    unknown = [k for k in points if k not in SCORED_ITEMS]
    if unknown:
        raise FMItemError(f"points: unknown item {unknown[0]!r}; known: {list(SCORED_ITEMS)}")
    bad = [k for k in SCORED_ITEMS if not (is_number(points[k]) and 0.0 <= points[k] <= 2.0)]  # nan fails too
    if bad:
        raise FMItemError(f"points[{bad[0]!r}]: expected a number in [0, 2], got {points[bad[0]]!r}")
    return _impute({k: float(points[k]) for k in SCORED_ITEMS})


def _impute(points: Mapping[str, float]) -> tuple[float, dict[str, float]]:
    """Total and imputed points of validated item points (ints or floats in [0, 2])."""
    a_points = sum(points[k] for k in SCORED_ITEMS if k.startswith("A."))
    d_points = sum(points[k] for k in SCORED_ITEMS if k.startswith("D."))
    gate = min(max(min(points[k] for k in SCORED_ITEMS if k.startswith("A.IV.")) - 1.0, 0.0), 1.0)
    share = {"A": a_points / _SCORED_A, "D": d_points / _SCORED_D, "A.V": a_points / _SCORED_A * gate}
    imputed = {name: p * share[by] for name, (p, by) in IMPUTED_ITEMS.items()}
    total = float(sum(points[k] for k in SCORED_ITEMS) + sum(imputed.values()))
    return min(max(total, 0.0), float(FM_UE_MAX)), imputed


@dataclass(frozen=True)
class FMItemScores:
    """The FM-UE items the 3D arm performs, the 0-66 proxies and the NIHSS item-5 estimate.

    Attributes
    ----------
    items : tuple of (str, int)
        :data:`~low_layer.outcomes.fm_items.SCORED_ITEMS` and their scores 0/1/2.
    fractions : tuple of (str, float)
        Reached fraction behind each movement item (the part-D items: miss in m, extra time in s).
    points : tuple of (str, float)
        :data:`~low_layer.outcomes.fm_items.SCORED_ITEMS` and their continuous points, 0..2
        (:mod:`~low_layer.outcomes.fm_items`, "Continuous points").
    scored_points : int
        Points of the scored items, 0..20.
    imputed_points : float
        Points imputed to the other 23 items from the integer items (:func:`fm_proxy`).
    item_total : float
        ``scored_points + imputed_points``, 0..66: the item-scored total (a step function of what
        the patient does; the FM-UE of :func:`~low_layer.outcomes.fugl_meyer.fugl_meyer_ue` reads it).
    fm_proxy : float
        The continuous proxy from ``points`` (:func:`fm_proxy_points`), 0..66. A proxy, not an FM-UE
        assessment.
    nihss_motor_arm : int
        NIHSS item-5 estimate, 0..4 (:func:`~low_layer.outcomes.probe_score.nihss_motor_arm`).
    hold_angle, hold_drift : float
        Arm elevation over the last second of the hold and its target less it, rad.
    faults : tuple of (str, str)
        The isolated movements (A III, A IV) and their first fault (``""``, ``"elbow_flexion"``,
        ``"abduction"``).
    coordination : CoordinationScore
    """

    items: tuple[tuple[str, int], ...]
    fractions: tuple[tuple[str, float], ...]
    points: tuple[tuple[str, float], ...]
    scored_points: int
    imputed_points: float
    item_total: float
    fm_proxy: float
    nihss_motor_arm: int
    hold_angle: float
    hold_drift: float
    faults: tuple[tuple[str, str], ...]
    coordination: CoordinationScore

    def item(self, name: str) -> int:
        """The score of one item of :data:`~low_layer.outcomes.fm_items.SCORED_ITEMS`."""
        scores = dict(self.items)
        if name not in scores:
            raise FMItemError(f"name: unknown item {name!r}; known: {list(scores)}")
        return scores[name]


def score_fm_items(
    movements: Mapping[str, MovementTrace],
    coordination: CoordinationTrace,
    hold_elevation: ArrayLike,
    hold_target: float,
    fs: float,
) -> FMItemScores:
    """Score the ten items, their points, the two 0-66 proxies and NIHSS item 5 from the probe's traces.

    Parameters
    ----------
    movements : mapping of str to MovementTrace
        One trace per name of :data:`~low_layer.outcomes.fm_items.MOVEMENTS`.
    coordination : CoordinationTrace
        The part-D block.
    hold_elevation : array_like, shape (H,)
        The arm's elevation (angle of the upper arm from hanging) over the NIHSS hold, rad; the
        last second is scored.
    hold_target : float
        Elevation the arm was placed at, rad, > 0.
    fs : float
        Sampling rate of ``hold_elevation``, Hz.

    Returns
    -------
    FMItemScores
    """
    if not isinstance(movements, Mapping):
        raise FMItemError(f"movements: expected a mapping of movement name to MovementTrace, got {movements!r}")
    for name in MOVEMENTS:
        if not isinstance(movements.get(name), MovementTrace):
            raise FMItemError(f"movements[{name!r}]: expected a MovementTrace, got {movements.get(name)!r}")
    if isinstance(fs, bool) or not isinstance(fs, int | float) or not (math.isfinite(fs) and fs > 0):
        raise FMItemError(f"fs: must be a finite number > 0 Hz, got {fs!r}")
    if isinstance(hold_target, bool) or not isinstance(hold_target, int | float) or not hold_target > 0:
        raise FMItemError(f"hold_target: must be a number > 0 rad, got {hold_target!r}")
    hold = _array("hold_elevation", hold_elevation, (None,))
    last = max(1, round(fs))
    if hold.size < last:
        raise FMItemError(f"hold_elevation: {hold.size} samples, need at least one second ({last})")

    def frac(name: str, joint: int) -> float:
        t = movements[name]
        return reached_fraction(t.q[:, joint], t.start[joint], t.target[joint])

    fr = {
        "A.II.flexor.shoulder_abduction": frac("flexor_synergy", ABD),
        "A.II.flexor.shoulder_external_rotation": frac("flexor_synergy", ROT),
        "A.II.flexor.elbow_flexion": frac("flexor_synergy", ELBOW),
        "A.II.extensor.shoulder_adduction_internal_rotation": min(
            frac("extensor_synergy", ABD), frac("extensor_synergy", ROT)
        ),
        "A.II.extensor.elbow_extension": frac("extensor_synergy", ELBOW),
    }
    scores = {k: excursion_score(v) for k, v in fr.items()}
    points = {k: excursion_points(v) for k, v in fr.items()}
    isolated = {
        "A.III.shoulder_flexion_0_90": isolated_movement(
            movements["shoulder_flexion_0_90"], FLEX, ("elbow_flexion", "abduction")
        ),
        "A.IV.shoulder_abduction_0_90": isolated_movement(
            movements["shoulder_abduction_0_90"], ABD, ("elbow_flexion",)
        ),
        "A.IV.shoulder_flexion_90_180": isolated_movement(
            movements["shoulder_flexion_90_180"], FLEX, ("elbow_flexion", "abduction")
        ),
    }
    for k, s in isolated.items():
        scores[k], fr[k], points[k] = s.score, s.fraction, isolated_points(s)
    coord = coordination_items(coordination)
    scores["D.dysmetria"], fr["D.dysmetria"] = coord.dysmetria, float(np.median(coord.miss[coordination.aimed]))
    scores["D.time"], fr["D.time"] = coord.time, coord.extra_time
    points["D.dysmetria"] = dysmetria_points(fr["D.dysmetria"])
    points["D.time"] = time_points(coord.extra_time, float(np.mean(coord.arrived)))
    item_total, imputed = fm_proxy(scores)
    proxy, _ = fm_proxy_points(points)
    hold_angle = float(np.mean(hold[-last:]))
    drift = float(hold_target) - hold_angle
    movement_fractions = [fr[k] for k in SCORED_ITEMS if k.startswith("A.")]
    nihss = nihss_motor_arm(drift, hold_angle, float(np.mean(movement_fractions)))
    return FMItemScores(
        items=tuple((k, int(scores[k])) for k in SCORED_ITEMS),
        fractions=tuple((k, float(fr[k])) for k in SCORED_ITEMS),
        points=tuple((k, points[k]) for k in SCORED_ITEMS),
        scored_points=int(sum(scores.values())),
        imputed_points=float(sum(imputed.values())),
        item_total=item_total,
        fm_proxy=proxy,
        nihss_motor_arm=nihss,
        hold_angle=hold_angle,
        hold_drift=drift,
        faults=tuple((k, s.fault) for k, s in isolated.items()),
        coordination=coord,
    )
