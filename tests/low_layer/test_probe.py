"""The standard unassisted probe, its scoring, and the supported rest."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from low_layer import LowLevelState, rest, run_block
from low_layer.anthropometry import anthropometry
from low_layer.outcomes.probe_score import (
    FM_WEIGHTS,
    ProbeScoreError,
    fugl_meyer_proxy,
    hand_speed,
    nihss_motor_arm,
    reach_windows,
    score_probe,
)
from low_layer.patient import PATIENTS
from low_layer.probe import HOLD_POSE, PROBE_REACHES, SETTLE_TIME, ProbeError, run_probe, supported_rest

HEALTHY = PATIENTS["mild"].replace(
    name="healthy", nihss_motor_arm=0, strength=1.0, modified_ashworth=0.0, noise_cv=0.03
)

#: FMA-UE impairment classes of chronic stroke (Woytowicz et al. 2017, cluster analysis):
#: severe 0-28, moderate 29-42, mild 43-66.
FM_CLASS = {"mild": (43.0, 66.0), "moderate": (29.0, 42.0), "severe": (0.0, 28.0)}


@pytest.fixture(scope="module")
def preset_scores() -> dict[str, object]:
    return {name: run_probe(p, seed=0) for name, p in (*PATIENTS.items(), ("healthy", HEALTHY))}


def test_presets_score_in_order_and_in_their_clinical_class(preset_scores: dict) -> None:
    fm = {k: v.fm_proxy for k, v in preset_scores.items()}
    assert fm["healthy"] > fm["mild"] > fm["moderate"] > fm["severe"]
    assert fm["healthy"] > 60.0
    for name, (lo, hi) in FM_CLASS.items():
        # 1 point of slack at the class edges: moderate sits at the mild border (README, probe section)
        assert lo - 1.0 <= fm[name] <= hi + 1.0, (name, fm[name])


def test_nihss_estimate_matches_the_presets(preset_scores: dict) -> None:
    for name, params in PATIENTS.items():
        assert preset_scores[name].nihss_motor_arm == params.nihss_motor_arm
    assert preset_scores["healthy"].nihss_motor_arm == 0


def test_component_measures_order_with_severity(preset_scores: dict) -> None:
    s = [preset_scores[k] for k in ("healthy", "mild", "moderate", "severe")]
    assert all(a.hold_angle > b.hold_angle for a, b in zip(s, s[1:], strict=False))
    # SPARC separates the near-normal arms from the impaired ones; moderate and severe differ by less than
    # the seed-to-seed spread (means -1.66 / -1.71, SD 0.06 / 0.15 over seeds 0-4), so only the groups are ordered
    assert min(s[0].sparc, s[1].sparc) > max(s[2].sparc, s[3].sparc)
    assert all(a.ldj > b.ldj for a, b in zip(s, s[1:], strict=False))
    assert all(np.mean(a.rom_fraction) > np.mean(b.rom_fraction) for a, b in zip(s, s[1:], strict=False))
    assert s[0].peak_speed > s[-1].peak_speed
    for score in s:
        assert score.reach_sparc.shape == (4,) and score.fm_proxy == pytest.approx(fugl_meyer_proxy(score.subscores))


def test_probe_is_seeded_and_independent_of_the_therapy() -> None:
    therapy = run_block("passive_tracking", "active", "moderate", duration=6.0, seed=3)
    assert therapy.final_state.patient.effort < 1.0  # the therapy made the patient slack
    after = run_probe("moderate", therapy.final_state, seed=5)
    # same fatigue, no slacking, no pose, no controller memory: the probe only sees the patient
    clean = LowLevelState(patient=dataclasses.replace(therapy.final_state.patient, effort=1.0))
    assert run_probe("moderate", clean, seed=5) == after
    assert run_probe("moderate", therapy.final_state, seed=5) == after


def test_fatigue_carries_into_the_probe() -> None:
    # fatigue lowers the torque cap s (1 - MF) tau_max: it shows where the cap binds (moderate arm)
    fresh = run_probe("moderate", seed=0)
    tired_state = LowLevelState(
        patient=dataclasses.replace(LowLevelState().patient, fatigue=np.array([[0.0, 0.4, 0.6], [0.0, 0.4, 0.6]]))
    )
    tired = run_probe("moderate", tired_state, seed=0)
    assert tired.fm_proxy < fresh.fm_proxy
    assert tired.hold_angle < fresh.hold_angle


def test_stronger_arm_scores_higher() -> None:
    base = PATIENTS["moderate"]
    scores = [run_probe(base.replace(strength=s), seed=0).fm_proxy for s in (0.3, 0.45)]
    assert scores[1] > scores[0]


def test_bad_probe_arguments_are_named() -> None:
    with pytest.raises(ProbeError, match="patient: unknown preset 'nope'"):
        run_probe("nope")
    with pytest.raises(ProbeError, match="state: expected LowLevelState"):
        run_probe("mild", state="x")  # type: ignore[arg-type]
    with pytest.raises(ProbeError, match="seed: must be a non-negative int"):
        run_probe("mild", seed=-1)


# -- scoring, from arrays ------------------------------------------------------------------------


def test_hand_speed_matches_differentiated_forward_kinematics() -> None:
    body = anthropometry()
    l1, l2 = body.upper_arm.length, body.forearm.length
    t = np.linspace(0.0, 2.0, 4001)
    q = np.stack([0.3 + 1.2 * np.sin(1.3 * t) ** 2, 1.4 - 1.0 * np.sin(0.9 * t) ** 2], axis=1)
    dq = np.gradient(q, t, axis=0)
    x = l1 * np.sin(q[:, 0]) + l2 * np.sin(q.sum(axis=1))
    z = -l1 * np.cos(q[:, 0]) - l2 * np.cos(q.sum(axis=1))
    fd = np.hypot(np.gradient(x, t), np.gradient(z, t))
    np.testing.assert_allclose(hand_speed(q, dq, l1, l2)[5:-5], fd[5:-5], rtol=1e-4, atol=1e-6)


def test_reference_movement_scores_full_marks() -> None:
    fs = 200.0
    t = np.arange(round(PROBE_REACHES.period * fs)) / fs
    q, dq, _ = PROBE_REACHES.reference(t)
    assert len(reach_windows(q, fs)) == 4
    hold = np.tile(HOLD_POSE, (round(10 * fs), 1))
    score = score_probe(q, dq, q, hold, HOLD_POSE[0], fs, 0.33, 0.26)
    np.testing.assert_allclose(score.rom_fraction, 1.0)
    assert score.speed_fraction == pytest.approx(1.0)
    assert score.hold_drift == pytest.approx(0.0, abs=1e-12) and score.nihss_motor_arm == 0
    assert score.sparc > -1.6  # joint-space minimum-jerk reaches are near minimum-jerk at the hand
    assert score.fm_proxy > 0.95 * sum(FM_WEIGHTS)


def test_nihss_thresholds() -> None:
    deg = math.radians
    assert nihss_motor_arm(deg(2), deg(88), 0.9) == 0
    assert nihss_motor_arm(deg(15), deg(75), 0.9) == 1
    assert nihss_motor_arm(deg(45), deg(45), 0.6) == 2
    assert nihss_motor_arm(deg(70), deg(20), 0.3) == 3
    assert nihss_motor_arm(deg(85), deg(5), 0.01) == 4


def test_bad_scoring_input_is_named() -> None:
    with pytest.raises(ProbeScoreError, match="subscores: expected four values in \\[0, 1\\]"):
        fugl_meyer_proxy([0.5, 0.5, 1.2, 0.0])
    with pytest.raises(ProbeScoreError, match="q: expected shape \\(T, 2\\)"):
        hand_speed(np.zeros(5), np.zeros(5), 0.3, 0.3)
    with pytest.raises(ProbeScoreError, match="hold_q: 10 samples, need at least one second"):
        score_probe(np.zeros((50, 2)), np.zeros((50, 2)), np.zeros((50, 2)), np.zeros((10, 2)), 1.57, 200.0, 0.3, 0.3)
    with pytest.raises(ProbeScoreError, match="no reach found"):
        score_probe(np.zeros((50, 2)), np.zeros((50, 2)), np.zeros((50, 2)), np.zeros((400, 2)), 1.57, 200.0, 0.3, 0.3)


# -- supported rest ------------------------------------------------------------------------------


def test_supported_rest_holds_the_arm_and_recovers_fatigue_like_rest() -> None:
    block = run_block("assist_as_needed", "active", "moderate", duration=7.0, seed=0)
    held = supported_rest(block.final_state, 120.0, "moderate")
    assert held.status == "ok"
    np.testing.assert_allclose(held.final_state.qpos[:2], block.final_state.qpos[:2], atol=0.05)
    assert held.final_state.qvel is None
    np.testing.assert_array_equal(held.final_state.tau_exo, held.hold_torque)
    assert held.hold_torque[0] > 1.0  # the exo carries the arm against gravity
    closed = rest(block.final_state, 120.0, "moderate")
    np.testing.assert_allclose(held.final_state.patient.fatigue, closed.patient.fatigue, atol=2e-4)
    assert held.final_state.patient.time == pytest.approx(closed.patient.time)
    assert supported_rest(block.final_state, 0.0, "moderate").final_state is block.final_state
    short = supported_rest(block.final_state, 0.5 * SETTLE_TIME, "moderate")
    assert short.final_state.patient.time == pytest.approx(block.final_state.patient.time + 0.5 * SETTLE_TIME)
    with pytest.raises(ProbeError, match="duration: must be a finite number >= 0"):
        supported_rest(block.final_state, -1.0, "moderate")


@pytest.mark.parametrize("arm", ["arm_exo", "arm4"])
def test_a_fresh_probe_is_run_once_and_equals_the_probe_on_a_fresh_state(arm: str) -> None:
    from low_layer.probe import fresh_probe, fresh_state

    p = dataclasses.replace(PATIENTS["moderate"], strength=(0.41, 0.52))  # a patient no other test probes
    first = fresh_probe(p, 17, arm=arm)
    assert fresh_probe(p, 17, arm=arm) is first  # remembered
    alone = run_probe(p, fresh_state(arm), 17, arm=arm)
    assert first.fm_proxy == alone.fm_proxy and first.nihss_motor_arm == alone.nihss_motor_arm
    kept, fresh = _arrays(first), _arrays(alone)
    assert kept and all(not a.flags.writeable for a in kept)  # shared: read-only, at any depth
    assert len(kept) == len(fresh)
    for a, b in zip(kept, fresh, strict=True):
        np.testing.assert_array_equal(a, b)
    assert fresh_probe(p, 18, arm=arm) is not first  # another seed: another probe
    with pytest.raises(ValueError, match="seed"):
        fresh_probe(p, -1, arm=arm)


def _arrays(x: object) -> list[np.ndarray]:
    """Every array inside a probe's score (its fields, mappings and sequences, at any depth), in order."""
    if isinstance(x, np.ndarray):
        return [x]
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return [a for f in dataclasses.fields(x) for a in _arrays(getattr(x, f.name))]
    if isinstance(x, dict):
        return [a for v in x.values() for a in _arrays(v)]
    if isinstance(x, tuple | list):
        return [a for v in x for a in _arrays(v)]
    return []
