"""The recovery model's parameters (:class:`RecoveryParams`) and a cohort's spread of them.

Values and sources in ``low_layer/patient/README.md``, section "Recovery"; the dynamics they drive
are in :mod:`low_layer.patient.recovery.dynamics`. Seeded only through the ``rng`` argument of
:func:`sample_recovery_params`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from low_layer.errors import LowLayerError

__all__ = ["RecoveryError", "RecoveryParams", "sample_recovery_params"]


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


@dataclass(frozen=True)
class RecoveryParams:
    """One patient's recovery parameters (literature values as defaults; see the package README).

    Attributes
    ----------
    residual_capacity : float
        ``c``, in [0, 1]: the fraction of the initial deficit that practice can recover at most
        (Reinkensmeyer et al. 2012's residual capacity; cohort mean 0.7 as the proportional recovery
        rule, Prabhakaran et al. 2008, Kundert et al. 2019).
    learning_rate_slow, learning_rate_fast : float
        ``eta_s``, ``eta_f``: fraction of the remaining recoverable deficit gained per effective
        repetition (``g = 1``) by the consolidated and the labile part, >= 0 (calibrated on the dose
        response of chronic robot therapy, Lo et al. 2010: 36 sessions of ~1000 movements).
    fast_time_constant : float
        ``tau_f``, hours, > 0: decay of the labile part between sessions (consolidation within
        ~6 h, Brashers-Krug, Shadmehr & Bizzi 1996).
    slow_time_constant : float
        ``tau_s``, days, > 0: forgetting of the consolidated part without practice (gains kept at
        24-week follow-up, Lo et al. 2010).
    challenge_error : float
        ``e*``, rad, > 0: RMS tracking error at which an error teaches most (challenge point).
    fatigue_exponent : float
        ``k``, >= 0: exhausted practice is worth ``(1 - MF)^k``.
    """

    residual_capacity: float = 0.7
    learning_rate_slow: float = 7.5e-6
    learning_rate_fast: float = 7.5e-6
    fast_time_constant: float = 6.0
    slow_time_constant: float = 730.0
    challenge_error: float = 0.2
    fatigue_exponent: float = 3.0

    def __post_init__(self) -> None:
        for name, lo, hi, lo_open in (
            ("residual_capacity", 0.0, 1.0, False),
            ("learning_rate_slow", 0.0, 1.0, False),
            ("learning_rate_fast", 0.0, 1.0, False),
            ("fast_time_constant", 0.0, math.inf, True),
            ("slow_time_constant", 0.0, math.inf, True),
            ("challenge_error", 0.0, math.pi, True),
            ("fatigue_exponent", 0.0, 100.0, False),
        ):
            object.__setattr__(self, name, checked_number(name, getattr(self, name), lo, hi, lo_open=lo_open))

    def replace(self, **changes: Any) -> RecoveryParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def _beta(rng: np.random.Generator, mean: float, sd: float, n: int) -> NDArray[np.float64]:
    """Beta draws with the given mean and SD (method of moments)."""
    nu = mean * (1.0 - mean) / (sd * sd) - 1.0
    if nu <= 0:
        raise RecoveryError(f"spread: SD {sd} too large for a mean of {mean} in (0, 1)")
    return rng.beta(mean * nu, (1.0 - mean) * nu, size=n)


def sample_recovery_params(
    rng: np.random.Generator,
    n: int,
    base: RecoveryParams | None = None,
    *,
    capacity_sd: float = 0.1,
    rate_spread: float = 0.5,
    nonfitter_fraction: float = 0.0,
    nonfitter_capacity: float = 0.1,
) -> tuple[RecoveryParams, ...]:
    """Recovery parameters of ``n`` patients around ``base`` (the documented cohort spread).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness (the only one).
    n : int
        Cohort size, >= 0.
    base : RecoveryParams, optional
        Means (default :class:`RecoveryParams`).
    capacity_sd : float
        SD of the residual capacity ``c``, a Beta draw with mean ``base.residual_capacity``
        (proportional recovery: 0.70 with a narrow spread among "fitters", Prabhakaran et al. 2008).
    rate_spread : float
        SD of the log of a common multiplier of both learning rates (individual learning rates
        differ several-fold between chronic patients, Casadio & Sanguineti 2012).
    nonfitter_fraction : float
        Probability, in [0, 1], that a patient does not follow proportional recovery (about 0.2-0.35
        of patients, mostly the most severe: Prabhakaran et al. 2008, Winters et al. 2015); default
        0, so a cohort is fitters unless asked.
    nonfitter_capacity : float
        Mean residual capacity of a non-fitter, in (0, 1) (Beta, same SD).

    Returns
    -------
    tuple of RecoveryParams
    """
    base = RecoveryParams() if base is None else base
    if not isinstance(base, RecoveryParams):
        raise RecoveryError(f"base: expected RecoveryParams, got {type(base).__name__}")
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise RecoveryError(f"n: cohort size must be an int >= 0, got {n!r}")
    capacity_sd = checked_number("capacity_sd", capacity_sd, 0.0, 0.5)
    rate_spread = checked_number("rate_spread", rate_spread, 0.0, 3.0)
    nonfitter_fraction = checked_number("nonfitter_fraction", nonfitter_fraction, 0.0, 1.0)
    nonfitter_capacity = checked_number("nonfitter_capacity", nonfitter_capacity, 0.0, 1.0, lo_open=True)
    n = int(n)
    mean_c = min(max(base.residual_capacity, 1e-6), 1.0 - 1e-6)
    if capacity_sd > 0:
        fit = _beta(rng, mean_c, capacity_sd, n)
        non = _beta(rng, min(nonfitter_capacity, 1.0 - 1e-6), capacity_sd, n)
    else:
        fit = np.full(n, base.residual_capacity)
        non = np.full(n, nonfitter_capacity)
    is_non = rng.random(n) < nonfitter_fraction
    cap = np.where(is_non, non, fit)
    rate = np.exp(rate_spread * rng.standard_normal(n))
    return tuple(
        base.replace(
            residual_capacity=float(c),
            learning_rate_slow=min(base.learning_rate_slow * float(m), 1.0),
            learning_rate_fast=min(base.learning_rate_fast * float(m), 1.0),
        )
        for c, m in zip(cap.tolist(), rate.tolist(), strict=True)
    )
