"""Fugl-Meyer upper extremity (FM-UE, 0-66) from the unassisted probe: measured items, imputed items, rater noise.

The FM-UE has 33 items scored 0 (cannot perform), 1 (performs partly) or 2 (performs fully): part A
shoulder/elbow/forearm 36 points (reflexes 4, flexor synergy 12, extensor synergy 6, movements combining
synergies 6, out of synergy 6, normal reflex activity 2), B wrist 10, C hand 14, D coordination/speed 6
(Fugl-Meyer et al. 1975, Scand J Rehabil Med 7:13).

The arm model moves the shoulder (flexion) and the elbow in the sagittal plane. The items it performs
in the probe (:mod:`low_layer.probe`) are **scored** from the probe's measured quantities with
thresholds that follow the manual's wording (0 none / 1 partial / 2 full), see :data:`MEASURED_ITEMS`:

- A II elbow flexion and A II elbow extension: the active elbow range covered within the probe's
  target range (0 below :data:`NONE`, 2 from :data:`FULL` of it, else 1);
- A III shoulder flexion 0-90 deg: the active shoulder range and the 10 s hold at 90 deg (2 needs the
  full range and the arm kept up, above :data:`HOLD_UP_DEG`);
- D dysmetria: the smoothness of the reaches (SPARC, 2 for a near minimum-jerk reach);
- D time: the peak hand speed as a fraction of the reference reach's (a slower reach takes longer).

The other 28 items (reflexes, shoulder abduction/rotation, forearm, out-of-synergy shoulder flexion
above 90 deg, wrist, hand, tremor: 56 points) cannot be performed by the model. They are **imputed**:
each scores the patient's ability on the probe (its Fugl-Meyer-like composite over 66, which weighs
range of motion 40, the hold against gravity 20, speed 3 and smoothness 3:
:func:`~low_layer.outcomes.probe_score.fugl_meyer_proxy`) times its maximum. That relies on the FM-UE
being one dimension of motor impairment (Woodbury et al. 2007, Arch Phys Med Rehabil 88:715: the motor
items fit a single Rasch dimension); it ignores that distal items
are harder (hand recovers later and less than the shoulder), so the imputed hand scores are a guess.

Rater / test-retest noise: the observed total is the true total plus a normal error with the card's SEM
(``measurement.fm_ue_sem``, 2.46 points), rounded to a whole point and kept in [0, 66]. The probe's own
motor noise adds to it (a measured item can flip between repeated probes: the error-free score of
``moderate`` spans 1.8 points over probe seeds 0-4), so repeated assessments vary a little more than the
SEM alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from low_layer.errors import LowLayerError
from low_layer.patient.recovery.card import load_card

from .probe_score import SPARC_FLOOR, SPARC_MINIMUM_JERK, ProbeScore

__all__ = [
    "FM_UE_MAX",
    "FULL",
    "HOLD_UP_DEG",
    "IMPUTED_POINTS",
    "MEASURED_ITEMS",
    "NONE",
    "FuglMeyerError",
    "FuglMeyerUE",
    "fugl_meyer_ue",
    "fm_ue_mcid",
    "fm_ue_sem",
    "measured_items",
]

#: Maximum FM-UE motor score.
FM_UE_MAX: Final = 66
#: The items scored from the probe (see the module docstring for what each reads).
MEASURED_ITEMS: Final = (
    "A.II.elbow_flexion",
    "A.II.elbow_extension",
    "A.III.shoulder_flexion_0_90",
    "D.dysmetria",
    "D.time",
)
#: Points of the items the model cannot perform (66 - 2 x 5 measured items).
IMPUTED_POINTS: Final = FM_UE_MAX - 2 * len(MEASURED_ITEMS)
#: A movement covering less than this share of its range counts as none (score 0).
NONE: Final = 0.05
#: A movement covering at least this share of its range counts as full (score 2).
FULL: Final = 0.9
#: Shoulder flexion held above this angle during the hold counts as kept up (deg).
HOLD_UP_DEG: Final = 80.0
#: Smoothness sub-score (SPARC mapped to [0, 1]) for no dysmetria (2) and for slight dysmetria (1).
SMOOTH_FULL, SMOOTH_PARTIAL = 0.8, 0.3
#: Speed fraction for no slowing (2: under 2 s slower in the manual) and for some slowing (1: 2-5 s).
SPEED_FULL, SPEED_PARTIAL = 0.7, 0.35


class FuglMeyerError(LowLayerError):
    """Bad input to the FM-UE scoring; the message names it."""


def fm_ue_sem() -> float:
    """The FM-UE standard error of measurement on the card, points."""
    return load_card().center("measurement.fm_ue_sem")


def fm_ue_mcid(chronic: bool = True) -> tuple[float, float]:
    """The FM-UE minimal clinically important difference on the card: ``(low, high)`` points.

    Chronic stroke: 4.25-7.25 (Page, Fulk & Boyne 2012); subacute: the card's lowest anchor-based
    estimate, as both ends.
    """
    card = load_card()
    if chronic:
        return card.center("measurement.fm_ue_mcid_chronic_low"), card.center("measurement.fm_ue_mcid_chronic_high")
    v = card.center("measurement.fm_ue_mcid_subacute")
    return v, v


def _three(value: float, partial: float, full: float) -> int:
    return 2 if value >= full else (1 if value >= partial else 0)


def measured_items(score: ProbeScore) -> dict[str, int]:
    """The five items the model performs, each 0/1/2, from a probe score (see the module docstring)."""
    if not isinstance(score, ProbeScore):
        raise FuglMeyerError(f"score: expected a ProbeScore, got {type(score).__name__}")
    shoulder, elbow = (float(x) for x in score.rom_fraction)
    held = math.degrees(score.hold_angle) >= HOLD_UP_DEG
    flex = _three(shoulder, NONE, FULL)
    smooth = min(max((score.sparc - SPARC_FLOOR) / (SPARC_MINIMUM_JERK - SPARC_FLOOR), 0.0), 1.0)
    return {
        "A.II.elbow_flexion": _three(elbow, NONE, FULL),
        "A.II.elbow_extension": _three(elbow, NONE, FULL),
        "A.III.shoulder_flexion_0_90": flex if (flex < 2 or held) else 1,
        "D.dysmetria": _three(smooth if math.isfinite(smooth) else 0.0, SMOOTH_PARTIAL, SMOOTH_FULL),
        "D.time": _three(float(score.speed_fraction), SPEED_PARTIAL, SPEED_FULL),
    }


@dataclass(frozen=True)
class FuglMeyerUE:
    """An FM-UE assessment from one probe.

    Attributes
    ----------
    items : tuple of (str, int)
        The measured items and their scores 0/1/2 (:data:`MEASURED_ITEMS` order).
    measured : int
        Their points, 0..10.
    ability : float
        The probe's composite over 66 (``fm_proxy / 66``; the 3D probe: ``item_total / 66``) in [0, 1],
        the imputation's person measure.
    imputed : float
        Points of the 28 items the model cannot perform, ``ability * 56``.
    true_score : float
        ``measured + imputed``, 0..66 (no rater noise).
    score : int
        What a rater records: ``true_score`` plus the SEM's normal error, rounded, in [0, 66] (without
        a generator: ``true_score`` rounded).
    """

    items: tuple[tuple[str, int], ...]
    measured: int
    ability: float
    imputed: float
    true_score: float
    score: int


def fugl_meyer_ue(
    score: ProbeScore, rng: np.random.Generator | None = None, *, sem: float | None = None
) -> FuglMeyerUE:
    """Score the FM-UE from a probe score.

    Parameters
    ----------
    score : ProbeScore or Probe3D
        From :func:`low_layer.probe.run_probe` (the planar probe: its five measured items, the rest
        imputed from the composite) or :func:`low_layer.probe3d.run_probe3d` (the 3D arm's probe: its
        ten scored items, the rest imputed as its ``item_total`` does, :mod:`low_layer.outcomes.probe3d_score`;
        its continuous ``fm_proxy`` is not read).
    rng : numpy.random.Generator, optional
        Source of the rater's error; None for the error-free score.
    sem : float, optional
        Standard error of measurement, points (default the card's :func:`fm_ue_sem`).

    Returns
    -------
    FuglMeyerUE
    """
    three_d = hasattr(score, "scored_points") and not isinstance(score, ProbeScore)  # low_layer.probe3d.Probe3D
    if not (three_d or isinstance(score, ProbeScore)):
        raise FuglMeyerError(f"score: expected a ProbeScore or a Probe3D, got {type(score).__name__}")
    field = "item_total" if three_d else "fm_proxy"  # the 3D probe's item-scored total, not its continuous proxy
    proxy = float(getattr(score, field))
    if not (math.isfinite(proxy) and 0.0 <= proxy <= FM_UE_MAX):
        raise FuglMeyerError(f"score.{field}: expected a number in [0, 66], got {proxy!r}")
    ability = proxy / FM_UE_MAX
    if three_d:  # the 3D probe's own items
        items = {str(k): int(v) for k, v in getattr(score, "items")}  # noqa: B009 (a Probe3D, typed ProbeScore here)
        measured = sum(items.values())
        imputed = proxy - measured
        true = proxy
    else:
        items = measured_items(score)
        measured = sum(items.values())
        imputed = ability * IMPUTED_POINTS
        true = float(measured + imputed)
    sem = fm_ue_sem() if sem is None else sem
    if isinstance(sem, bool) or not isinstance(sem, int | float) or not (math.isfinite(sem) and sem >= 0):
        raise FuglMeyerError(f"sem: expected a finite number of points >= 0, got {sem!r}")
    if rng is not None and not isinstance(rng, np.random.Generator):
        raise FuglMeyerError(f"rng: expected a numpy Generator or None, got {type(rng).__name__}")
    noisy = true + (float(rng.normal(0.0, sem)) if rng is not None and sem > 0 else 0.0)
    observed = int(min(max(round(noisy), 0), FM_UE_MAX))
    return FuglMeyerUE(tuple(items.items()), measured, ability, imputed, true, observed)
