"""A protocol's patients: drawn over the whole range of severity, kept when they meet its inclusion.

A trial's population is not three presets: its FM-UE at baseline spans a range (Lo et al. 2010
included 7-38 points). A candidate's strength factor is drawn log-uniformly in
:data:`STRENGTH_RANGE`; its motor noise and NIHSS item 5 follow the presets
(:data:`low_layer.patient.params.PATIENTS`) by linear interpolation in the strength (clipped at the
mildest and most severe preset), its spasticity (the Modified Ashworth level, an ordinal scale) is
the nearest preset's, and the cohort's log-normal scatter of
:func:`low_layer.patient.params.sample_cohort` is applied on top. Its recovery parameters are drawn from
the parameter card with the arm's ``days_since_stroke`` range. The candidate's baseline probe is
rated as a trial rates it (with the FM-UE's rater error), and the candidate is kept when that score
lies in the protocol's ``fm_ue_baseline`` range, as a trial screens: inclusion on a noisy score, so
regression to the mean is part of the simulated trial as of the real one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Final

import numpy as np

from low_layer.patient.params import PATIENTS, sample_cohort
from low_layer.patient.recovery.params import sample_recovery_params
from low_layer.patient.recovery.population import Population

__all__ = ["MAX_CANDIDATES", "SPREAD", "STRENGTH_RANGE", "candidate", "preset_between"]

#: Strength factors of the candidates (mean over the joints): from almost no voluntary torque to
#: beyond the mildest preset (0.6).
STRENGTH_RANGE: Final = (0.02, 0.9)
#: SD of the log-normal scatter of each patient's parameters (the trial's default spread).
SPREAD: Final = 0.15
#: Candidates screened per enrolled patient before the population is declared out of reach.
MAX_CANDIDATES: Final = 200

_ANCHORS: Final = sorted(PATIENTS.values(), key=lambda p: float(np.mean(p.strength)))


def preset_between(strength: float, name: str) -> Any:
    """A patient of strength factor ``strength``: noise and NIHSS interpolated, the rest the nearest preset's.

    Parameters
    ----------
    strength : float
        In (0, 1].
    name : str

    Returns
    -------
    low_layer.patient.params.PatientParams
    """
    xs = [float(np.mean(p.strength)) for p in _ANCHORS]
    noise = float(np.interp(strength, xs, [p.noise_cv for p in _ANCHORS]))
    nihss = int(round(float(np.interp(strength, xs, [p.nihss_motor_arm for p in _ANCHORS]))))
    near = min(_ANCHORS, key=lambda p: abs(float(np.mean(p.strength)) - strength))
    return near.replace(name=name, strength=(strength, strength), noise_cv=noise, nihss_motor_arm=nihss)


def candidate(
    seed_words: list[int],
    name: str,
    days: tuple[float, float],
    scale: Mapping[str, float] | None = None,
    population: Population | None = None,
) -> tuple[Any, Any]:
    """One candidate: ``(PatientParams, RecoveryParams)`` from ``default_rng(seed_words)``.

    Parameters
    ----------
    seed_words : list of int
        The candidate's own seed (its patient slot and screening number).
    name : str
    days : (float, float)
        Range of the time since stroke at baseline, days.
    scale : mapping of str to float, optional
        Recovery parameter -> factor applied to every patient's draw (a calibration's candidate
        value: a factor on a log-normal parameter moves its median and keeps its spread).
    population : low_layer.patient.recovery.population.Population, optional
        A physiology draw: the recovery parameters are drawn from its shifted distributions by
        quantiles, so a candidate has the same quantiles in every population (a sensitivity study's
        common random numbers, :mod:`sims.sensitivity.tasks`). None: the card's distributions.
    """
    rng = np.random.default_rng(seed_words)
    lo, hi = (math.log(x) for x in STRENGTH_RANGE)
    strength = math.exp(lo + (hi - lo) * rng.random())
    base = preset_between(strength, name)
    (patient,) = sample_cohort(base, 1, rng, spread=SPREAD)
    days_range = {"days_since_stroke": (float(days[0]), float(days[1]))}
    (recovery,) = sample_recovery_params(rng, 1, overrides=days_range, population=population)
    if scale:
        recovery = recovery.replace(**{k: getattr(recovery, k) * float(f) for k, f in scale.items()})
    return patient.replace(name=name), recovery
