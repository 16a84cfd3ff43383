"""The recovery model's dynamics on prescribed doses (no physics): each property from its equations."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from low_layer.patient import PATIENTS
from low_layer.patient.recovery.dose import PracticeDose
from low_layer.patient.recovery.dynamics import (
    HEALTHY_NOISE_CV,
    RecoveryState,
    apply_recovery,
    between_sessions,
    initial_recovery_state,
    learning_signal,
    recovery_step,
)
from low_layer.patient.recovery.params import RecoveryError, RecoveryParams, sample_recovery_params

P = RecoveryParams()


def dose(
    reps: float = 100.0, share: float = 1.0, progress: float = 1.0, error: float = 0.2, fatigue: float = 0.0
) -> PracticeDose:
    two = np.full(2, 1.0)
    return PracticeDose(
        repetitions=reps * two,
        share=share * two,
        progress=progress * two,
        tracking_error=error * two,
        mean_fatigue=fatigue * two,
        active_repetitions=reps * share * progress * two,
        active_time=reps * 2.0 * share * progress,
        patient_work=two,
        cuff_work=two,
        assistance=0.0,
        effort_level=1.0,
        duration=reps * 2.0,
    )


def start(name: str = "moderate") -> RecoveryState:
    return initial_recovery_state(PATIENTS[name])


def test_initial_state_reproduces_the_patient() -> None:
    pat = PATIENTS["moderate"]
    st = start()
    assert st.strength.tolist() == list(pat.strength)
    assert st.noise_cv == pat.noise_cv
    assert apply_recovery(pat, st) == pat


def test_no_or_passive_practice_changes_nothing() -> None:
    st = start()
    for d in (dose(reps=0.0), dose(share=0.0), dose(progress=0.0), dose(error=0.0)):
        after = recovery_step(st, d, P)
        assert np.array_equal(after.recovered, st.recovered)


def test_block_update_is_the_exact_solution_and_composes() -> None:
    st, d = start(), dose(reps=300.0)
    g = learning_signal(d, P)
    after = recovery_step(st, d, P)
    eta = P.learning_rate_fast + P.learning_rate_slow
    expected = P.residual_capacity * (1 - np.exp(-eta * g * 300.0))
    np.testing.assert_allclose(after.recovered, expected, rtol=1e-14)
    twice = recovery_step(recovery_step(st, dose(reps=150.0), P), dose(reps=150.0), P)
    np.testing.assert_allclose(twice.recovered, after.recovered, rtol=1e-12)
    # the gain splits eta_f : eta_s between the labile and the consolidated part
    np.testing.assert_allclose(after.fast / after.slow, P.learning_rate_fast / P.learning_rate_slow, rtol=1e-12)


def test_recovery_approaches_the_residual_capacity_without_a_clamp() -> None:
    st = start()
    gains = []
    for _ in range(60):
        new = recovery_step(st, dose(reps=20000.0), P)
        gains.append(float(new.recovered[0] - st.recovered[0]))
        st = new
    assert np.all(np.diff(gains) < 0)  # diminishing returns, block after block
    assert np.all(st.recovered < P.residual_capacity)  # below the ceiling by the dynamics
    assert st.recovered[0] == pytest.approx(P.residual_capacity, rel=1e-3)


def test_dose_response_is_concave() -> None:
    reps = np.array([0, 1000, 2000, 4000, 8000, 16000], dtype=float)
    gain = np.array([recovery_step(start(), dose(reps=r), P).recovered[0] for r in reps])
    assert np.all(np.diff(gain) > 0)
    assert np.all(np.diff(gain / np.maximum(reps, 1)[None, :][0])[1:] < 0)  # gain per repetition falls
    assert np.all(np.diff(np.diff(gain) / np.diff(reps)) < 0)


def test_error_teaches_most_at_the_challenge_point() -> None:
    errors = np.array([0.0, 0.05, 0.1, 0.2, 0.4, 0.8])
    g = np.array([learning_signal(dose(error=e), P)[0] for e in errors])
    assert g[0] == 0.0
    assert int(np.argmax(g)) == 3 and g[3] == pytest.approx(1.0)
    assert np.all(np.diff(g[:4]) > 0) and np.all(np.diff(g[3:]) < 0)
    # at small errors the signal is proportional to the error (Casadio & Sanguineti's linear learning)
    small = [learning_signal(dose(error=e), P)[0] for e in (1e-4, 2e-4)]
    assert small[1] / small[0] == pytest.approx(2.0, rel=1e-3)


def test_exhausted_practice_is_worth_less() -> None:
    gains = [recovery_step(start(), dose(reps=1000.0, fatigue=mf), P).recovered[0] for mf in (0.0, 0.1, 0.3, 0.6)]
    assert np.all(np.diff(gains) < 0)
    ratio = learning_signal(dose(fatigue=0.3), P)[0] / learning_signal(dose(), P)[0]
    assert ratio == pytest.approx((1 - 0.3) ** P.fatigue_exponent, rel=1e-12)


def test_labile_gain_is_lost_between_sessions() -> None:
    practiced = recovery_step(start(), dose(reps=2000.0), P)
    next_day = between_sessions(practiced, 24.0, P)
    np.testing.assert_allclose(next_day.fast, practiced.fast * math.exp(-24.0 / P.fast_time_constant))
    np.testing.assert_allclose(next_day.slow, practiced.slow * math.exp(-1.0 / P.slow_time_constant))
    kept = next_day.recovered / practiced.recovered
    assert np.all((kept > 0.45) & (kept < 0.6))  # about half of a session's gain is labile
    assert between_sessions(practiced, 0.0, P) == practiced
    with pytest.raises(RecoveryError, match="hours"):
        between_sessions(practiced, -1.0, P)


def test_apply_recovery_maps_strength_and_noise_and_is_idempotent() -> None:
    pat = PATIENTS["severe"]
    st = dataclasses.replace(initial_recovery_state(pat), slow=np.array([0.5, 0.25]))
    new = apply_recovery(pat, st)
    np.testing.assert_allclose(new.strength, [0.1 + 0.9 * 0.5, 0.1 + 0.9 * 0.25])
    assert new.noise_cv == pytest.approx(pat.noise_cv + (HEALTHY_NOISE_CV - pat.noise_cv) * 0.375)
    assert apply_recovery(new, st) == new
    assert (new.modified_ashworth, new.spasticity_scale) == (pat.modified_ashworth, pat.spasticity_scale)
    with pytest.raises(RecoveryError, match="belongs to patient 'severe', not 'mild'"):
        apply_recovery(PATIENTS["mild"], st)


def test_bit_for_bit_reproducible() -> None:
    runs = []
    for _ in range(2):
        params = sample_recovery_params(np.random.default_rng(7), 5)
        st = start()
        for p in params:
            st = between_sessions(recovery_step(st, dose(reps=500.0, error=0.13, fatigue=0.05), p), 24.0, p)
        runs.append((params, st))
    assert runs[0][0] == runs[1][0]
    assert runs[0][1] == runs[1][1]


def test_cohort_spread_is_the_documented_one() -> None:
    cohort = sample_recovery_params(np.random.default_rng(1), 4000)
    cap = np.array([p.residual_capacity for p in cohort])
    rate = np.array([p.learning_rate_slow for p in cohort]) / P.learning_rate_slow
    assert cap.mean() == pytest.approx(0.7, abs=0.01)
    assert cap.std() == pytest.approx(0.1, abs=0.01)
    assert np.all((cap > 0) & (cap < 1))
    assert np.log(rate).std() == pytest.approx(0.5, abs=0.03)
    mixed = sample_recovery_params(np.random.default_rng(1), 4000, nonfitter_fraction=0.3)
    low = np.array([p.residual_capacity for p in mixed]) < 0.35
    assert low.mean() == pytest.approx(0.3, abs=0.03)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"residual_capacity": 1.5}, "residual_capacity"),
        ({"learning_rate_slow": -1e-6}, "learning_rate_slow"),
        ({"fast_time_constant": 0.0}, "fast_time_constant"),
        ({"challenge_error": math.nan}, "challenge_error"),
        ({"fatigue_exponent": "3"}, "fatigue_exponent: expected a number"),
    ],
)
def test_bad_params_are_named(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(RecoveryError, match=match):
        RecoveryParams(**kwargs)  # type: ignore[arg-type]


def test_bad_arguments_are_named() -> None:
    st = start()
    with pytest.raises(RecoveryError, match="dose: expected PracticeDose"):
        recovery_step(st, "dose", P)  # type: ignore[arg-type]
    with pytest.raises(RecoveryError, match="state: expected RecoveryState"):
        recovery_step(None, dose(), P)  # type: ignore[arg-type]
    with pytest.raises(RecoveryError, match="fast \\+ slow"):
        dataclasses.replace(st, fast=np.array([0.7, 0.0]), slow=np.array([0.5, 0.0]))
    with pytest.raises(RecoveryError, match="dose.share: must be in \\[0, 1\\]"):
        dose(share=1.5)
    with pytest.raises(RecoveryError, match="n: cohort size"):
        sample_recovery_params(np.random.default_rng(0), -1)
    with pytest.raises(RecoveryError, match="patient: expected PatientParams"):
        initial_recovery_state("moderate")  # type: ignore[arg-type]
