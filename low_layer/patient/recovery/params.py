"""One patient's recovery parameters (:class:`~.RecoveryParams`), drawn per patient from the parameter card.

Every field is an entry of the card's ``[recovery]`` section (``card.toml``, read by
:mod:`.card`): its value or distribution, unit, source and origin are there, and
``RecoveryParams()`` holds the centre of each distribution (the value, the median of a lognormal, the
midpoint of a uniform, the mean of a beta). :func:`sample_recovery_params` draws a cohort from the
card's distributions with the given :class:`numpy.random.Generator` (the only randomness); given a
``population`` (a physiology draw, :mod:`low_layer.patient.recovery.population`) it draws from that
population's distributions instead, and :func:`population_patient` is patient ``k`` of physiology
draw ``d``. The dynamics they drive are in :mod:`low_layer.patient.recovery.dynamics`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, Final

import numpy as np

from low_layer.errors import LowLayerError

from .card import Card, load_card
from .population import Population, population_rng, quantile_draw

__all__ = [
    "BOUNDS",
    "RecoveryError",
    "RecoveryParams",
    "checked_number",
    "population_patient",
    "sample_recovery_params",
]


class RecoveryError(LowLayerError):
    """Bad argument to the recovery model; the message names it."""


def checked_number(name: str, value: Any, lo: float, hi: float, *, lo_open: bool = False) -> float:
    """``value`` as a float, finite in ``[lo, hi]`` (``(lo, hi]`` if ``lo_open``); else :class:`RecoveryError`."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise RecoveryError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        bound = "(" if lo_open else "["
        raise RecoveryError(f"{name}: must be a finite number in {bound}{lo}, {hi}], got {value!r}")
    return v


#: Allowed range of each field: ``(lo, hi, lo_open)``.
BOUNDS: Final[Mapping[str, tuple[float, float, bool]]] = MappingProxyType(
    {
        "days_since_stroke": (0.0, 36500.0, False),
        "spontaneous_fraction": (0.0, 1.0, False),
        "spontaneous_time_constant": (0.0, 3650.0, True),
        "nonfitter_fraction": (0.0, 1.0, False),
        "nonfitter_spontaneous_fraction": (0.0, 1.0, False),
        "severe_strength": (0.0, 1.0, False),
        "fitter_draw": (0.0, 1.0, False),
        "residual_capacity": (0.0, 1.0, False),
        "nonfitter_residual_capacity": (0.0, 1.0, False),
        "session_gain": (0.0, 1.0, False),
        "saturation_dose": (0.0, math.inf, True),
        "labile_fraction": (0.0, 1.0, False),
        "fast_time_constant": (0.0, math.inf, True),
        "slow_time_constant": (0.0, math.inf, True),
        "plasticity_time_constant": (0.0, math.inf, True),
        "sensitive_gain": (0.0, 1000.0, False),
        "sensitive_time_constant": (0.0, 3650.0, True),
        "error_scale": (0.0, math.pi, True),
        "fatigue_exponent": (0.0, 100.0, False),
        "slacking_rate": (0.0, 1.0, False),
        "use_threshold": (0.0, 1.0, False),
        "nonuse_time_constant": (0.0, math.inf, True),
    }
)


def _default(name: str) -> Any:
    return field(default_factory=lambda: load_card().center(f"recovery.{name}"))


@dataclass(frozen=True)
class RecoveryParams:
    """One patient's recovery parameters; defaults are the centres of the card's entries.

    Units and sources: ``low_layer/patient/recovery/card.toml``; the equations:
    :mod:`low_layer.patient.recovery.dynamics` and ``low_layer/patient/README.md`` (Recovery).

    Attributes
    ----------
    days_since_stroke : float
        Days from the stroke to the start of the course (``t0``).
    spontaneous_fraction : float
        ``r``: share of the deficit at onset that a fitter recovers spontaneously (proportional recovery).
    spontaneous_time_constant : float
        ``tau_b``, days: time constant of spontaneous recovery.
    nonfitter_fraction : float
        Probability that a patient severe at onset does not recover proportionally.
    nonfitter_spontaneous_fraction : float
        ``r`` of a non-fitter.
    severe_strength : float
        Mean strength factor at onset below which a patient counts as severe.
    fitter_draw : float
        The patient's uniform draw: a severe patient is a non-fitter if it is below ``nonfitter_fraction``.
    residual_capacity, nonfitter_residual_capacity : float
        ``q``: share of the deficit left after spontaneous recovery that practice can recover at most.
    session_gain : float
        ``kappa``: share of the remaining practice gap one saturated session closes (chronic, ``m = 1``).
    saturation_dose : float
        ``N``: effective repetitions (learning signal x repetitions) that use up ``1 - 1/e`` of a
        session's plasticity.
    labile_fraction : float
        ``w_f``: part of a gain that is labile.
    fast_time_constant : float
        ``tau_f``, hours: decay of the labile part.
    slow_time_constant : float
        ``tau_s``, days: forgetting of the consolidated part while the arm is used.
    plasticity_time_constant : float
        ``tau_P``, hours: recovery of the session's plasticity between sessions.
    sensitive_gain, sensitive_time_constant : float
        ``A``, ``tau_m`` (days): practice is worth ``m(t) = 1 + A exp(-t / tau_m)``.
    error_scale : float
        ``e_s``, rad: the learning signal grows as ``1 - exp(-e / e_s)`` with the tracking error.
    fatigue_exponent : float
        ``k``: exhausted practice is worth ``(1 - MF)^k``.
    slacking_rate : float
        ``rho``: practice gains lost per repetition in which the robot does all the work.
    use_threshold : float
        Mean strength factor below which the arm is not used in daily life (learned non-use).
    nonuse_time_constant : float
        Days: forgetting of consolidated gains below the use threshold.
    """

    days_since_stroke: float = _default("days_since_stroke")
    spontaneous_fraction: float = _default("spontaneous_fraction")
    spontaneous_time_constant: float = _default("spontaneous_time_constant")
    nonfitter_fraction: float = _default("nonfitter_fraction")
    nonfitter_spontaneous_fraction: float = _default("nonfitter_spontaneous_fraction")
    severe_strength: float = _default("severe_strength")
    fitter_draw: float = _default("fitter_draw")
    residual_capacity: float = _default("residual_capacity")
    nonfitter_residual_capacity: float = _default("nonfitter_residual_capacity")
    session_gain: float = _default("session_gain")
    saturation_dose: float = _default("saturation_dose")
    labile_fraction: float = _default("labile_fraction")
    fast_time_constant: float = _default("fast_time_constant")
    slow_time_constant: float = _default("slow_time_constant")
    plasticity_time_constant: float = _default("plasticity_time_constant")
    sensitive_gain: float = _default("sensitive_gain")
    sensitive_time_constant: float = _default("sensitive_time_constant")
    error_scale: float = _default("error_scale")
    fatigue_exponent: float = _default("fatigue_exponent")
    slacking_rate: float = _default("slacking_rate")
    use_threshold: float = _default("use_threshold")
    nonuse_time_constant: float = _default("nonuse_time_constant")

    def __post_init__(self) -> None:
        for f in fields(self):
            lo, hi, lo_open = BOUNDS[f.name]
            object.__setattr__(self, f.name, checked_number(f.name, getattr(self, f.name), lo, hi, lo_open=lo_open))

    def replace(self, **changes: Any) -> RecoveryParams:
        """A copy with some fields changed (validated again)."""
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            raise RecoveryError(f"{', '.join(unknown)}: not a recovery parameter")
        return dataclasses.replace(self, **changes)

    def sensitivity(self, days: float) -> float:
        """``m(t) = 1 + A exp(-t / tau_m)``: how much a repetition is worth ``days`` after the stroke."""
        return 1.0 + self.sensitive_gain * math.exp(-max(days, 0.0) / self.sensitive_time_constant)


def sample_recovery_params(
    rng: np.random.Generator,
    n: int,
    *,
    overrides: Mapping[str, float | tuple[float, float]] | None = None,
    card: Card | None = None,
    population: Population | None = None,
) -> tuple[RecoveryParams, ...]:
    """Recovery parameters of ``n`` patients, each drawn from the card's distributions.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness (the only one). Each distributed entry takes ``n`` draws, in field order.
    n : int
        Cohort size, >= 0.
    overrides : mapping, optional
        ``name -> number`` fixes a parameter for every patient; ``name -> (low, high)`` draws it
        uniformly in that range instead of the card's distribution (e.g. ``{"days_since_stroke":
        (14, 30)}`` for a subacute cohort). The draws of the other parameters do not change.
    card : Card, optional
        Default: the shipped card.
    population : Population, optional
        A physiology draw (:mod:`low_layer.patient.recovery.population`): each entry it names is drawn from its shifted
        distribution, and every distributed entry by quantiles (:func:`.population.quantile_draw`:
        exactly ``n`` numbers of ``rng`` each, so that the same ``rng`` gives the same patient
        quantiles in every population). ``None`` (the default): the card's distributions, drawn as
        :meth:`.card.CardParameter.draw` does (unchanged by this argument's existence).

    Returns
    -------
    tuple of RecoveryParams
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise RecoveryError(f"n: cohort size must be an int >= 0, got {n!r}")
    card = load_card() if card is None else card
    overrides = dict(overrides or {})
    names = [f.name for f in fields(RecoveryParams)]
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        raise RecoveryError(f"overrides: {', '.join(unknown)} not a recovery parameter")
    section = card.section("recovery")
    missing = [name for name in names if name not in section]
    if missing:
        raise RecoveryError(f"card {card.path}: no entry for recovery.{missing[0]}")
    n = int(n)
    if population is None:
        columns = {name: section[name].draw(rng, n) for name in names}  # card order, whatever is overridden
    else:
        population.check(card)
        columns = {name: quantile_draw(population.parameter(name, section[name]), rng, n) for name in names}
    for name, over in overrides.items():  # after all card draws: the other columns do not move
        if isinstance(over, tuple | list):
            if len(over) != 2:
                raise RecoveryError(f"overrides.{name}: expected a number or (low, high), got {over!r}")
            lo = checked_number(f"overrides.{name}[0]", over[0], -math.inf, math.inf)
            hi = checked_number(f"overrides.{name}[1]", over[1], lo, math.inf)
            columns[name] = lo + (hi - lo) * rng.random(n)
        else:
            columns[name] = np.full(n, checked_number(f"overrides.{name}", over, -math.inf, math.inf))
    return tuple(RecoveryParams(**{name: float(columns[name][k]) for name in names}) for k in range(n))


def population_patient(
    seed: int,
    draw: int,
    k: int,
    population: Population,
    *,
    overrides: Mapping[str, float | tuple[float, float]] | None = None,
    card: Card | None = None,
) -> RecoveryParams:
    """Patient ``k`` of physiology draw ``draw`` of ``seed``, in ``population``.

    :func:`sample_recovery_params` with ``population`` on the generator
    :func:`~.population.population_rng` ``(seed, draw, k)``: the patient depends on ``(seed, draw, k)``
    and the population only (not on the cohort's size or the order of drawing), and has the same
    quantiles in every population. The physiology draw itself is
    :func:`~.population.physiology_draw` ``(seed, draw)``.

    Parameters
    ----------
    seed, draw, k : int
    population : Population
    overrides : mapping, optional
        As :func:`sample_recovery_params` takes them.
    card : Card, optional

    Returns
    -------
    RecoveryParams
    """
    rng = population_rng(seed, draw, k)
    return sample_recovery_params(rng, 1, overrides=overrides, card=card, population=population)[0]
