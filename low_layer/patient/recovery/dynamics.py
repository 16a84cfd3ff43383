"""Use-dependent recovery across blocks and sessions: the slow impairment state of the patient.

The model (equations, parameters and their sources in ``low_layer/patient/README.md``, section
"Recovery") is the **learning-retention-slacking model of Casadio & Sanguineti (2012)**, IEEE TNSRE
20:286, written per joint, with two additions its own authors' field uses: the recovery ceiling of
**Reinkensmeyer, Guigon & Maier (2012)**, Neural Networks 29-30:60 (use-dependent strength recovery
saturates at the residual capacity of the spared corticospinal system), and the fast/slow split of
**Smith, Ghazizadeh & Shadmehr (2006)** for what is kept between sessions.

State, per joint ``j`` (shoulder, elbow), in units of the joint's *initial deficit* ``1 - s0_j``:
a labile (fast) part ``x_f`` and a consolidated (slow) part ``x_s``, ``x = x_f + x_s``. The strength
factor the next block uses is ``s_j = s0_j + (1 - s0_j) x_j``.

One block of practice (:func:`recovery_step`) with ``n_j`` effective repetitions (the dose,
:class:`~low_layer.patient.recovery.dose.PracticeDose`) and learning signal ``g_j`` grows both parts
toward the patient's residual capacity ``c``::

    g_j     = share_j * progress_j * phi(e_j) * (1 - MF_j)^k             (what the block made the patient do)
    phi(e)  = (e / e*) exp(1 - e / e*)                                  (learning from error, challenge point)
    dx/dn   = (eta_f + eta_s) g_j (c - x_j)                             (diminishing returns toward c)
    =>  x_j' = c - (c - x_j) exp(-(eta_f + eta_s) g_j n_j),  split eta_f : eta_s between x_f and x_s

so practice counts only as the patient's own active movement (``share``: the patient's part of the
positive work on the joint, 0 for a limp arm moved by the robot; ``progress``: movement made along
the reference), assistance that removes the error learns less (``phi`` is linear in the error at
small errors, as in Casadio & Sanguineti's model, and falls beyond the optimal challenge ``e*``,
Guadagnoli & Lee 2004), exhausted practice is worth less (``(1 - MF)^k``), and the gain per
repetition shrinks as ``x`` approaches ``c``. Between sessions (:func:`between_sessions`) the labile
part decays with time constant ``tau_f`` (hours) and the consolidated part with ``tau_s`` (days):
part of a session's gain is lost by the next day. Nothing is clamped: ``x <= c`` holds because the
update is a contraction toward ``c``.

Everything is pure and cheap (tens of microseconds per call, ``benchmarks/bench_recovery.py``),
deterministic, and seeded only where a cohort is sampled
(:func:`low_layer.patient.recovery.params.sample_recovery_params`, with :class:`RecoveryParams`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..params import PatientParams
from .dose import PracticeDose
from .params import RecoveryError, RecoveryParams, checked_number

__all__ = [
    "HEALTHY_NOISE_CV",
    "RecoveryState",
    "apply_recovery",
    "between_sessions",
    "initial_recovery_state",
    "learning_signal",
    "recovery_step",
]

#: Noise coefficient of variation of a healthy arm (the ``PatientParams`` default, Harris & Wolpert
#: 1998; Chow & Stokic 2016): the motor noise of a recovering joint moves toward it.
HEALTHY_NOISE_CV: Final = 0.03


def _pair(name: str, value: ArrayLike, lo: float, hi: float) -> NDArray[np.float64]:
    try:
        a = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise RecoveryError(f"{name}: expected two numbers (shoulder, elbow), got {value!r}") from None
    if a.shape == (1,):
        a = np.repeat(a, 2)
    if a.shape != (2,):
        raise RecoveryError(f"{name}: expected two numbers (shoulder, elbow), got shape {a.shape}")
    if not (np.isfinite(a).all() and (a >= lo).all() and (a <= hi).all()):
        raise RecoveryError(f"{name}: must be finite and in [{lo}, {hi}], got {a.tolist()}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class RecoveryState:
    """The slow impairment state of one patient, per joint ``(shoulder, elbow)``.

    Attributes
    ----------
    patient : str
        Name of the patient it belongs to (:func:`apply_recovery` checks it).
    baseline_strength : ndarray, shape (2,)
        Strength factors ``s0`` before any practice, in [0, 1].
    baseline_noise_cv : float
        Motor-noise coefficient of variation before any practice, >= 0.
    fast, slow : ndarray, shape (2,)
        Labile and consolidated recovered fractions of the initial deficit, >= 0.
    repetitions : ndarray, shape (2,)
        Effective repetitions accumulated so far (``sum g n``), for reports.
    """

    patient: str
    baseline_strength: NDArray[np.float64]
    baseline_noise_cv: float
    fast: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    slow: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    repetitions: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        if not isinstance(self.patient, str):
            raise RecoveryError(f"patient: expected the patient's name (str), got {self.patient!r}")
        object.__setattr__(self, "baseline_strength", _pair("baseline_strength", self.baseline_strength, 0.0, 1.0))
        object.__setattr__(
            self, "baseline_noise_cv", checked_number("baseline_noise_cv", self.baseline_noise_cv, 0.0, math.inf)
        )
        for name in ("fast", "slow", "repetitions"):
            object.__setattr__(self, name, _pair(name, getattr(self, name), 0.0, math.inf))
        total = self.fast + self.slow
        if (total > 1.0 + 1e-12).any():
            raise RecoveryError(f"fast + slow: recovered fraction of the deficit must be <= 1, got {total.tolist()}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RecoveryState):
            return NotImplemented
        return (
            self.patient == other.patient
            and self.baseline_noise_cv == other.baseline_noise_cv
            and all(
                np.array_equal(getattr(self, n), getattr(other, n))
                for n in ("baseline_strength", "fast", "slow", "repetitions")
            )
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def recovered(self) -> NDArray[np.float64]:
        """Recovered fraction of the initial deficit per joint, ``fast + slow``, shape (2,)."""
        return self.fast + self.slow

    @property
    def strength(self) -> NDArray[np.float64]:
        """Strength factors the state implies, ``s0 + (1 - s0)(fast + slow)``, shape (2,)."""
        return self.baseline_strength + (1.0 - self.baseline_strength) * self.recovered

    @property
    def noise_cv(self) -> float:
        """Motor-noise CV the state implies: from the baseline toward :data:`HEALTHY_NOISE_CV` by the
        mean recovered fraction (never above the baseline).
        """  # noqa: D205
        target = min(HEALTHY_NOISE_CV, self.baseline_noise_cv)
        return float(self.baseline_noise_cv + (target - self.baseline_noise_cv) * float(np.mean(self.recovered)))


def initial_recovery_state(patient: PatientParams) -> RecoveryState:
    """The recovery state of ``patient`` before any practice (baseline = its strength and noise).

    Parameters
    ----------
    patient : PatientParams

    Returns
    -------
    RecoveryState
    """
    if not isinstance(patient, PatientParams):
        raise RecoveryError(f"patient: expected PatientParams, got {type(patient).__name__}")
    return RecoveryState(patient.name, np.array(patient.strength), patient.noise_cv)


def learning_signal(dose: PracticeDose, params: RecoveryParams) -> NDArray[np.float64]:
    """Learning signal ``g = share * progress * phi(error) * (1 - MF)^k`` per joint, in [0, 1].

    Parameters
    ----------
    dose : PracticeDose
    params : RecoveryParams

    Returns
    -------
    ndarray, shape (2,)
    """
    ratio = dose.tracking_error / params.challenge_error
    phi = ratio * np.exp(1.0 - ratio)
    fresh = np.clip(1.0 - dose.mean_fatigue, 0.0, 1.0) ** params.fatigue_exponent
    return np.clip(dose.share * dose.progress * phi * fresh, 0.0, 1.0)


def recovery_step(state: RecoveryState, dose: PracticeDose, params: RecoveryParams) -> RecoveryState:
    """The recovery state after one block of practice (exact for any number of repetitions).

    Parameters
    ----------
    state : RecoveryState
    dose : PracticeDose
        What the block made the patient do (:func:`~low_layer.patient.recovery.dose.practice_from_block`).
    params : RecoveryParams

    Returns
    -------
    RecoveryState
        ``x' = c - (c - x) exp(-(eta_f + eta_s) g n)`` per joint, the gain split ``eta_f : eta_s``
        between the labile and the consolidated part. A state already at or above ``c`` (after a
        change of parameters) does not move.
    """
    if not isinstance(state, RecoveryState):
        raise RecoveryError(f"state: expected RecoveryState, got {type(state).__name__}")
    if not isinstance(dose, PracticeDose):
        raise RecoveryError(f"dose: expected PracticeDose, got {type(dose).__name__}")
    if not isinstance(params, RecoveryParams):
        raise RecoveryError(f"params: expected RecoveryParams, got {type(params).__name__}")
    g = learning_signal(dose, params)
    n_eff = g * dose.repetitions
    eta = params.learning_rate_fast + params.learning_rate_slow
    x = state.fast + state.slow
    gap = np.maximum(params.residual_capacity - x, 0.0)
    gain = gap * -np.expm1(-eta * n_eff)
    w_fast = params.learning_rate_fast / eta if eta > 0 else 0.0
    return dataclasses.replace(
        state,
        fast=state.fast + w_fast * gain,
        slow=state.slow + (1.0 - w_fast) * gain,
        repetitions=state.repetitions + n_eff,
    )


def between_sessions(state: RecoveryState, hours: float, params: RecoveryParams) -> RecoveryState:
    """The recovery state after ``hours`` without practice: labile gains decay fast, consolidated slowly.

    Parameters
    ----------
    state : RecoveryState
    hours : float
        Time without practice, h, >= 0 (e.g. 24 between daily sessions; any rest in between blocks).
    params : RecoveryParams

    Returns
    -------
    RecoveryState
        ``x_f exp(-hours / tau_f)``, ``x_s exp(-hours / (24 tau_s))``.
    """
    if not isinstance(state, RecoveryState):
        raise RecoveryError(f"state: expected RecoveryState, got {type(state).__name__}")
    if not isinstance(params, RecoveryParams):
        raise RecoveryError(f"params: expected RecoveryParams, got {type(params).__name__}")
    h = checked_number("hours", hours, 0.0, math.inf)
    return dataclasses.replace(
        state,
        fast=state.fast * math.exp(-h / params.fast_time_constant),
        slow=state.slow * math.exp(-h / (24.0 * params.slow_time_constant)),
    )


def apply_recovery(patient: PatientParams, state: RecoveryState) -> PatientParams:
    """The patient's parameters for the next block: strength and motor noise from the recovery state.

    Parameters
    ----------
    patient : PatientParams
        The patient (at baseline or already updated: only ``strength`` and ``noise_cv`` change, and
        they are computed from the state's baseline, so applying twice gives the same result).
    state : RecoveryState
        This patient's state (same ``name``).

    Returns
    -------
    PatientParams
        ``strength = s0 + (1 - s0) x``; ``noise_cv`` from the baseline toward
        :data:`HEALTHY_NOISE_CV` by the mean ``x``. Spasticity is unchanged (see the README).
    """
    if not isinstance(patient, PatientParams):
        raise RecoveryError(f"patient: expected PatientParams, got {type(patient).__name__}")
    if not isinstance(state, RecoveryState):
        raise RecoveryError(f"state: expected RecoveryState, got {type(state).__name__}")
    if state.patient != patient.name:
        raise RecoveryError(f"state: belongs to patient {state.patient!r}, not {patient.name!r}")
    s = np.minimum(state.strength, 1.0)
    return patient.replace(strength=(float(s[0]), float(s[1])), noise_cv=state.noise_cv)
