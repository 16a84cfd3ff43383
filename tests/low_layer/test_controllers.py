from __future__ import annotations

import math

import numpy as np
import pytest

from low_layer.arm import ArmExo
from low_layer.block import run_block
from low_layer.controllers import (
    CONTROLLERS,
    ControllerError,
    Observation,
    PassiveTrackingParams,
    Plant,
    SafetyLimits,
    Supervisor,
    TransparentParams,
    UnstableDesignError,
    design_pd,
    make_controller,
)
from low_layer.controllers.design import CoupledJoint, check_coupled_loop, design_pid
from low_layer.rates import CONTROL_DT


@pytest.fixture(scope="module")
def plant() -> Plant:
    return Plant.from_arm(ArmExo(), height=1.75, mass=75.0, dt=CONTROL_DT)


def _obs(q=(0.3, 1.4), dq=(0.0, 0.0), tau_int=(0.0, 0.0), q_ref=(0.3, 1.4)) -> Observation:
    return Observation(0.0, q, dq, tau_int, q_ref, (0.0, 0.0), (0.0, 0.0))


def test_observation_holds_only_what_an_exo_measures() -> None:
    assert Observation._fields == ("t", "q", "dq", "tau_int", "q_ref", "dq_ref", "ddq_ref")


def test_design_pd_places_the_stated_poles() -> None:
    g = design_pd(0.7, 2 * math.pi, 0.005)
    roots = np.roots([1.0, g.kd, g.kp])
    wn = math.sqrt(g.kp)
    assert wn == pytest.approx(2 * math.pi)
    assert g.kd / (2 * wn) == pytest.approx(0.7)
    assert sorted(roots.imag) == pytest.approx(sorted(np.imag(g.poles)))
    assert 3.0 < g.overshoot < 6.0  # 4.6 % for zeta = 0.7
    pid = design_pid(1.0, 15.0, 0.005)
    assert np.allclose(np.roots([1.0, pid.kd, pid.kp, pid.ki]), -15.0, atol=1e-3)


@pytest.mark.parametrize(
    ("name", "params"),
    [
        ("passive_tracking", PassiveTrackingParams(omega_n=2 * math.pi * 60.0)),  # unstable when sampled at 5 ms
        ("transparent", TransparentParams(force_gain=12.0)),  # force feedback destabilizes the cuff mode
        ("passive_tracking", PassiveTrackingParams(zeta=0.0)),  # undamped
    ],
)
def test_stability_check_rejects_a_bad_design(plant: Plant, name: str, params: object) -> None:
    with pytest.raises(UnstableDesignError):
        make_controller(name, plant, params)  # type: ignore[arg-type]


def test_coupled_check_accepts_defaults_and_rejects_negative_damping(plant: Plant) -> None:
    for name in CONTROLLERS:
        make_controller(name, plant)
    joint = plant.coupled_joints()[1]
    with pytest.raises(UnstableDesignError, match="elbow"):
        check_coupled_loop(
            CoupledJoint("elbow", joint.j_exo, joint.j_arm, joint.k_cuff, 0.0, -1.0), kp=10.0, kd=0.0, kf=0.0, dt=0.005
        )


def test_bad_controller_names_and_params(plant: Plant) -> None:
    with pytest.raises(ControllerError, match="controller"):
        make_controller("turbo", plant)
    with pytest.raises(ControllerError, match="force_gain"):
        TransparentParams(force_gain=-1.0)
    with pytest.raises(ControllerError, match="params"):
        make_controller("transparent", plant, PassiveTrackingParams())


def test_saturation_at_motor_limits(plant: Plant) -> None:
    sup = Supervisor(plant.torque_limit, plant.joint_range, CONTROL_DT, SafetyLimits(rate_limit=1e5))
    for _ in range(10):
        tau = sup.filter((1e4, -1e4), _obs(), None)
    assert tau == pytest.approx((plant.torque_limit[0], -plant.torque_limit[1]))


def test_rate_limit_on_switching_between_controllers(plant: Plant) -> None:
    limits = SafetyLimits()
    sup = Supervisor(plant.torque_limit, plant.joint_range, CONTROL_DT, limits)
    tracking = make_controller("passive_tracking", plant)
    resistive = make_controller("resistive", plant)
    far = _obs(q_ref=(1.2, 0.3))  # a large error: the tracking controller wants a big torque
    applied = [sup.filter(tracking.torque(far), far, None) for _ in range(100)]
    applied += [sup.filter(resistive.torque(far), far, None) for _ in range(100)]  # switch
    steps = np.abs(np.diff(np.array(applied), axis=0))
    assert steps.max() <= limits.rate_limit * CONTROL_DT + 1e-9
    assert abs(applied[99][0]) > 10.0  # it did reach a large torque before the switch


def test_no_torque_jump_across_blocks_with_different_controllers() -> None:
    a = run_block("passive_tracking", "passive", "severe", duration=2.0)
    b = run_block("resistive", "active", "severe", duration=2.0, state=a.final_state)
    tau = np.concatenate([a.trace.tau_exo, b.trace.tau_exo])
    assert np.abs(np.diff(tau, axis=0)).max() <= SafetyLimits().rate_limit * CONTROL_DT + 1e-9


def test_safety_limits_latch_and_fall_back(plant: Plant) -> None:
    sup = Supervisor(plant.torque_limit, plant.joint_range, CONTROL_DT, SafetyLimits(max_interaction=(5.0, 5.0)))
    sup.filter((10.0, 0.0), _obs(tau_int=(6.0, 0.0)), lambda o: (0.0, 0.0))
    assert sup.stopped and sup.event is not None and sup.event.kind == "interaction"
    for _ in range(400):
        tau = sup.filter((10.0, 0.0), _obs(), lambda o: (0.0, 0.0))
    assert tau == (0.0, 0.0)  # ramped down to the fallback, stays there


def test_safety_stop_on_speed_and_on_bad_command(plant: Plant) -> None:
    sup = Supervisor(plant.torque_limit, plant.joint_range, CONTROL_DT)
    sup.filter((0.0, 0.0), _obs(dq=(0.0, 7.0)), None)
    assert sup.event is not None and sup.event.kind == "velocity" and "elbow" in sup.event.message
    sup = Supervisor(plant.torque_limit, plant.joint_range, CONTROL_DT)
    assert sup.filter((float("nan"), 0.0), _obs(), None) == (0.0, 0.0)
    assert sup.event is not None and sup.event.kind == "bad_command"
