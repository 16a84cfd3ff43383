"""The block runner's parts: typed metrics, one interaction-torque and one divergence function, physics options."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from low_layer import CONTROLLERS, BlockMetrics, LowLevelState, run_block
from low_layer.anthropometry import ModelParameterError
from low_layer.arm import MAX_SPEED, ArmExo, cuff_torques, divergence
from low_layer.controllers import ControllerError, resolve_controller
from low_layer.model import build_model
from low_layer.patient import PATIENTS
from low_layer.physics import block_physics
from low_layer.rates import physics_steps
from low_layer.results import BlockError


def test_metrics_are_named_finite_floats_in_declaration_order() -> None:
    r = run_block("resistive", "active", "mild", duration=1.0)
    values = r.metrics.as_dict()
    assert tuple(values) == BlockMetrics.names()
    assert values["tracking_rmse"] == r.metrics.tracking_rmse
    with pytest.raises(BlockError, match=r"metrics\.fatigue"):
        BlockMetrics(**{**values, "fatigue": math.nan})


def test_metrics_have_no_string_lookup_with_a_silent_default() -> None:
    r = run_block("resistive", "active", "mild", duration=0.5)
    assert not hasattr(r.metrics, "get") and not hasattr(r.metrics, "__getitem__")
    with pytest.raises(AttributeError):
        _ = r.metrics.fatigue_level  # type: ignore[attr-defined]


def test_cuff_torques_equal_spring_plus_damper_forces_minus_joint_damping() -> None:
    arm = ArmExo()
    arm.set_pose((0.5, 1.2), (0.6, 1.0))  # exo offset from the arm: loaded cuffs
    arm.data.qvel[:] = (0.4, -0.3, 0.1, 0.2)
    mujoco.mj_forward(arm.model, arm.data)
    d, m = arm.data, arm.model
    independent = d.qfrc_spring + d.qfrc_damper + m.dof_damping * d.qvel
    np.testing.assert_allclose(cuff_torques(d.qfrc_passive, d.qvel, m.dof_damping), independent, rtol=0, atol=1e-12)
    hv = list(arm.index.human_dof)
    assert np.abs(arm.interaction_torque()).min() > 0.1
    np.testing.assert_allclose(arm.interaction_torque(), independent[hv], atol=1e-12)
    # scalar use (the hot loop) gives the same numbers as the array form
    j = arm.index.exo_dof[0]
    assert cuff_torques(float(d.qfrc_passive[j]), float(d.qvel[j]), float(m.dof_damping[j])) == independent[j]


def test_divergence_names_what_is_wrong() -> None:
    assert divergence([0.1, 0.2], [1.0, -2.0]) is None
    assert divergence([math.nan, 0.2], [1.0, -2.0]) == "non-finite qpos/qvel"
    assert divergence([0.1, 0.2], [math.inf, 0.0]) == "non-finite qpos/qvel"
    why = divergence([0.1, 0.2], [0.0, -2 * MAX_SPEED])
    assert why is not None and "joint speed 100 rad/s" in why


def test_diverged_block_reports_the_reason() -> None:
    wild = LowLevelState(qpos=np.array([0.3, 1.4, 0.3, 1.4]), qvel=np.array([500.0, -500.0, 0.0, 0.0]))
    r = run_block("passive_tracking", "active", "moderate", duration=1.0, state=wild)
    assert r.status == "diverged" and "joint speed" in r.events[-1].message
    assert r.trace.time.shape == (0,) and r.metrics.valid_duration == 0.0


def test_per_repetition_slacking_mode_runs_through_the_block() -> None:
    params = PATIENTS["moderate"].replace(slacking_mode="per_repetition")
    cont = run_block("passive_tracking", "active", "moderate", duration=8.0)
    rep = run_block("passive_tracking", "active", params, duration=8.0)
    assert rep.final_state.patient.effort < 1.0
    assert rep.final_state.patient.effort != cont.final_state.patient.effort


def test_physics_options_build_variants_with_mjspec() -> None:
    fine = block_physics(1.75, 75.0, 0.0005, "RK4")
    assert fine.model.opt.timestep == 0.0005
    assert fine.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert build_model().opt.timestep == block_physics(1.75, 75.0).model.opt.timestep
    with pytest.raises(ModelParameterError, match="timestep"):
        build_model(timestep=-1.0)
    with pytest.raises(ModelParameterError, match="integrator"):
        build_model(integrator="leapfrog")
    for ts in (0.002, 0.004):  # steps that do not divide the control period: the rates stay on time on average
        r = run_block("transparent", "active", "mild", duration=0.5, physics=block_physics(1.75, 75.0, ts))
        assert r.status == "ok" and r.trace.time.shape == (100,)
        assert r.final_state.patient.time == pytest.approx(0.5)


def test_physics_steps_follow_the_control_instants() -> None:
    assert physics_steps(4, 0.001).tolist() == [5, 5, 5, 5]
    two = physics_steps(10, 0.002)
    assert set(two.tolist()) == {2, 3} and two.sum() == 25  # 50 ms of 2 ms steps
    four = physics_steps(8, 0.004)
    assert four.min() >= 1 and four.sum() == 10  # 40 ms of 4 ms steps
    assert physics_steps(3, 0.004, start=5).tolist() == physics_steps(8, 0.004)[5:].tolist()
    with pytest.raises(BlockError, match="physics"):
        run_block("transparent", "active", "mild", duration=0.5, physics="fast")  # type: ignore[arg-type]


def test_one_controller_registry_and_one_unknown_name_check() -> None:
    assert list(CONTROLLERS) == sorted(CONTROLLERS)
    assert resolve_controller("resistive") is CONTROLLERS["resistive"]
    with pytest.raises(ControllerError, match="controller: unknown controller 'turbo'"):
        resolve_controller("turbo")
    with pytest.raises(ControllerError, match="controller: unknown controller 'turbo'"):
        run_block("turbo")
