from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable

import numpy as np
import pytest

from low_layer import CONTROLLERS, PATIENTS, STRATEGIES, BlockMetrics, BlockResult, LowLevelState, rest, run_block
from low_layer.controllers import ControllerState
from low_layer.controllers.assist_as_needed import AssistAsNeededParams
from low_layer.exercise import Exercise, JointExercise
from low_layer.patient import Patient, PatientParams, PatientState
from low_layer.physics import block_physics
from low_layer.rates import CONTROL_DT
from low_layer.results import BlockError


def _finite_metrics(r: BlockResult) -> None:
    assert isinstance(r.metrics, BlockMetrics)
    assert all(isinstance(v, float) and math.isfinite(v) for v in r.metrics.as_dict().values())


def test_registries_are_read_only() -> None:
    assert set(CONTROLLERS) == {"transparent", "assist_as_needed", "passive_tracking", "resistive"}
    assert {"active", "passive"} <= set(STRATEGIES)
    assert {"mild", "moderate", "severe"} <= set(PATIENTS)
    for reg in (CONTROLLERS, STRATEGIES, PATIENTS):
        with pytest.raises(TypeError):
            reg["x"] = None  # type: ignore[index]


def test_result_shapes_and_finite_metrics() -> None:
    r = run_block("assist_as_needed", "active", "moderate", duration=2.0, seed=1)
    assert r.status == "ok" and r.events == ()
    _finite_metrics(r)
    tr = r.trace
    n = round(2.0 / CONTROL_DT)
    assert tr.time.shape == (n,) and tr.q.shape == (n, 2) and tr.fatigue.shape == (n, 2, 3)
    assert tr.body_pos.shape[1:] == (len(tr.body_names), 3) and tr.body_quat.shape[1:] == (len(tr.body_names), 4)
    assert 40 <= tr.body_pos.shape[0] / 2.0 <= 60  # ~50 Hz frames
    assert not tr.q.flags.writeable
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.metrics.tracking_rmse = 0.0  # type: ignore[misc]


def test_severe_patient_tracks_far_worse_under_transparent_than_passive_tracking() -> None:
    free = run_block("transparent", "active", "severe", duration=8.0)
    moved = run_block("passive_tracking", "active", "severe", duration=8.0)
    assert free.metrics.tracking_rmse > 3.0 * moved.metrics.tracking_rmse
    # transparent: the exo stays out of the way; tracking: it carries the arm
    assert free.metrics.mean_interaction_torque < 0.5 < moved.metrics.mean_interaction_torque
    assert moved.metrics.exo_effort > 3.0 * free.metrics.exo_effort


def test_slacking_patient_effort_falls_under_passive_tracking() -> None:
    r = run_block("passive_tracking", "active", "moderate", duration=24.0)
    vol = np.abs(r.trace.tau_voluntary).sum(axis=1)
    first, last = vol[: 4 * 200].mean(), vol[-4 * 200 :].mean()  # first and last 4 s (two repetitions each)
    assert last < 0.8 * first
    assert r.final_state.patient.effort < 0.9


def test_fatigue_rises_over_a_long_active_block_and_recovers_at_rest() -> None:
    r = run_block("transparent", "active", "mild", duration=60.0)
    mf = r.trace.fatigue[:, :, 2].mean(axis=1)
    assert mf[-1] > mf[len(mf) // 2] > mf[0] and r.metrics.fatigue > 0.05
    rested = rest(r.final_state, 600.0, "mild")
    assert rested.patient.fatigued_fraction < 0.2 * r.final_state.patient.fatigued_fraction


def test_state_carries_over_between_blocks() -> None:
    a = run_block("assist_as_needed", "active", "moderate", duration=4.0)
    b = run_block("assist_as_needed", "active", "moderate", duration=4.0, state=a.final_state, seed=1)
    # the fatigued compartment MF is the slow state that carries over; MA/MR follow the new
    # block's first demand within one patient step (LD = 10/s)
    np.testing.assert_allclose(b.trace.fatigue[0, :, 2], a.final_state.patient.fatigue[:, 2], atol=1e-4)
    np.testing.assert_allclose(b.trace.fatigue[0], a.final_state.patient.fatigue, atol=1e-2)
    assert b.trace.assistance[0] == pytest.approx(a.final_state.controller.assistance)
    np.testing.assert_allclose(b.trace.q[0], a.final_state.qpos[:2])
    assert b.final_state.patient.time == pytest.approx(8.0)
    fresh = run_block("assist_as_needed", "active", "moderate", duration=4.0, seed=1)
    assert fresh.trace.fatigue[-1, :, 2].sum() < b.trace.fatigue[-1, :, 2].sum()


def test_assistance_forgets_when_errors_are_small() -> None:
    start = LowLevelState(controller=ControllerState("assist_as_needed", 1.0))
    r = run_block("assist_as_needed", "active", "mild", duration=6.0, state=start)
    assert r.trace.assistance[-1] < 0.5 * r.trace.assistance[0]


def test_divergence_is_detected_stopped_and_reported() -> None:
    wild = LowLevelState(qpos=np.array([0.3, 1.4, 0.3, 1.4]), qvel=np.array([500.0, -500.0, 0.0, 0.0]))
    r = run_block("passive_tracking", "active", "moderate", duration=2.0, state=wild)
    assert r.status == "diverged" and r.events[-1].kind == "diverged"
    _finite_metrics(r)
    assert r.metrics.valid_duration < 2.0
    assert np.isfinite(r.final_state.qpos).all()


@pytest.mark.parametrize("arm", ["arm_exo", "arm4"])
def test_a_block_diverged_at_its_first_period_is_reported(arm: str) -> None:
    # no valid sample at all: the metrics of an empty trace, on any number of joints
    physics = block_physics(1.75, 75.0, arm=arm)
    n = physics.spec.n_joints
    wild = LowLevelState(PatientState.fresh(n), tau_exo=np.zeros(n), qvel=np.full(physics.model.nv, 1e4))
    r = run_block(duration=1.0, state=wild, arm=arm)
    assert r.status == "diverged" and "joint speed" in r.events[-1].message
    assert r.trace.q.shape == (0, n) and r.metrics.valid_duration == 0.0
    _finite_metrics(r)
    assert not np.asarray(r.final_state.qvel).any()


def test_a_wild_state_is_reported_in_a_few_digits_without_numpy_warnings() -> None:
    wild = LowLevelState(qpos=np.array([1e300, 0.5, 1e300, 0.5]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # the metrics' overflow ends as 0, unwarned
        r = run_block(duration=1.0, state=wild)
    assert r.status == "diverged" and max(len(e.message) for e in r.events) < 120
    assert "at 1e+300 rad" in r.events[0].message
    _finite_metrics(r)


def test_a_target_outside_the_arm_s_joint_ranges_is_refused_before_the_block() -> None:
    # the arm placed at -5 rad used to "diverge" at t = 0, hiding the bad target
    wild = JointExercise(((-5.0,) * 4, (0.3, 0.3, 0.0, 1.4)), ((-10.0, 10.0),) * 4)
    with pytest.raises(BlockError, match="target 0 puts joint 'shoulder_flex' at -5 rad, outside the human's range"):
        run_block("transparent", duration=1.0, arm="arm4", exercise=wild)
    # the planar arm placed at a first target the exo cannot reach (its elbow stops at 2.09 rad)
    start_beyond = Exercise(targets=((0.3, 2.4), (0.3, 1.4)), reach_time=1.0, hold_time=0.5)
    with pytest.raises(BlockError, match="target 0 puts joint 'exo_elbow' at 2.4 rad, outside the exo's range"):
        run_block("passive_tracking", duration=1.0, exercise=start_beyond)


def test_safety_stop_when_the_exo_reaches_its_range() -> None:
    beyond = Exercise(targets=((0.3, 1.4), (0.3, 2.4)), reach_time=1.0, hold_time=0.5)  # exo elbow stops at 2.09
    r = run_block("passive_tracking", "passive", "moderate", duration=3.0, exercise=beyond)
    assert r.status == "safety_stop"
    assert r.events[0].kind == "safety_stop:joint_range"
    assert np.abs(np.diff(r.trace.tau_exo, axis=0)).max() <= 200.0 * CONTROL_DT + 1e-9
    _finite_metrics(r)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"controller": "turbo"}, "controller"),
        ({"strategy": "sleep"}, "strategy"),
        ({"patient": "zombie"}, "patient"),
        ({"duration": float("nan")}, "duration"),
        ({"duration": -1.0}, "duration"),
        ({"duration": 1e-9}, "duration: must be a finite number in \\[0.005, 3600"),
        ({"seed": -3}, "seed"),
        ({"state": "fresh"}, "state"),
    ],
)
def test_bad_arguments_are_rejected(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        run_block(**kwargs)  # type: ignore[arg-type]


def test_bad_patient_parameters_are_rejected() -> None:
    with pytest.raises(ValueError, match="strength"):
        PatientParams(strength=(1.5, 0.5))
    with pytest.raises(ValueError, match="mass"):
        run_block("transparent", "active", PatientParams(body_mass=-70.0), duration=1.0)
    with pytest.raises(ValueError, match="qvel"):
        LowLevelState(qvel=np.array([np.nan, 0.0, 0.0, 0.0]))


def test_same_seed_same_result() -> None:
    a = run_block("assist_as_needed", "active", "moderate", duration=2.0, seed=5)
    b = run_block("assist_as_needed", "active", "moderate", duration=2.0, seed=5)
    c = run_block("assist_as_needed", "active", "moderate", duration=2.0, seed=6)
    for field in ("q", "tau_human", "tau_exo", "body_pos"):
        assert np.array_equal(getattr(a.trace, field), getattr(b.trace, field))
    assert a.metrics == b.metrics
    assert not np.array_equal(a.trace.tau_human, c.trace.tau_human)


def test_results_and_states_pickle_for_process_pools() -> None:
    import pickle

    r = run_block("assist_as_needed", "active", "moderate", duration=0.5)
    back = pickle.loads(pickle.dumps(r))
    assert back.metrics == r.metrics and back.status == r.status
    assert np.array_equal(back.trace.tau_exo, r.trace.tau_exo)
    nxt_a = run_block("resistive", "active", "moderate", duration=0.5, state=r.final_state)
    nxt_b = run_block("resistive", "active", "moderate", duration=0.5, state=back.final_state)
    assert np.array_equal(nxt_a.trace.q, nxt_b.trace.q)


def test_adaptive_assistance_is_remembered_across_other_controllers() -> None:
    a = run_block("assist_as_needed", "active", "severe", duration=4.0)
    b = run_block("transparent", "active", "severe", duration=1.0, state=a.final_state)
    c = run_block("assist_as_needed", "active", "severe", duration=1.0, state=b.final_state)
    assert c.trace.assistance[0] == pytest.approx(a.final_state.controller.assistance)
    assert [m.name for m in c.final_state.memory] == ["assist_as_needed", "transparent"]


@pytest.mark.parametrize("first_duration", [1.0, 3.0])
def test_block_continuing_mid_exercise_leads_back_to_start_without_safety_stop(first_duration):
    """A block seeded mid-exercise starts its reference where the arm is, then leads it back."""
    first = run_block(controller="transparent", strategy="active", patient="moderate", duration=first_duration, seed=0)
    nxt = run_block(
        controller="passive_tracking",
        strategy="active",
        patient="moderate",
        duration=3.0,
        seed=1,
        state=first.final_state,
    )
    assert nxt.status == "ok", nxt.events
    np.testing.assert_allclose(nxt.trace.q_ref[0], first.final_state.qpos[:2], atol=1e-9)
    assert np.max(np.abs(np.diff(nxt.trace.q_ref, axis=0))) < 0.02  # no jump in the reference


def test_a_bool_is_not_a_number_anywhere() -> None:
    """``True`` for a duration, seed, rate or gain is refused in one line naming the argument."""
    fresh = LowLevelState()
    checks: list[tuple[str, Callable[[], object]]] = [
        ("duration", lambda: run_block(duration=True)),
        ("seed", lambda: run_block(duration=0.1, seed=True)),
        ("duration", lambda: rest(fresh, True)),  # type: ignore[arg-type]
        ("strength", lambda: PatientParams(strength=True)),  # type: ignore[arg-type]
        ("strength", lambda: PatientParams(strength=(0.5, "0.5"))),  # type: ignore[arg-type]
        ("noise_cv", lambda: PatientParams(noise_cv=True)),
        ("deadband", lambda: AssistAsNeededParams(deadband=True)),
        ("assistance", lambda: ControllerState("assist_as_needed", True)),
        ("levels", lambda: ControllerState("assist_as_needed", 0.5, (True, 0.5))),
        ("timestep", lambda: block_physics(1.75, 75.0, timestep=True)),  # type: ignore[arg-type]
        ("dt", lambda: Patient("mild", "active", dt=True, rng=np.random.default_rng(0))),
    ]
    for name, call in checks:
        with pytest.raises(ValueError, match=f"^{name}: ") as err:
            call()
        assert "\n" not in str(err.value), name
    patient = Patient("mild", "active", dt=0.01, rng=np.random.default_rng(0))
    for name, method in (("duration", patient.rest), ("error", patient.observe_assistance)):
        with pytest.raises(ValueError, match=f"^{name}: "):
            method(True)
