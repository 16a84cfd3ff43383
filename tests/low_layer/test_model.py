from __future__ import annotations

import mujoco
import numpy as np
import pytest

from low_layer.anthropometry import ModelParameterError, anthropometry
from low_layer.arm import ArmExo
from low_layer.model import BODY_NAMES, CUFF_TENDONS, EXO_JOINTS, HUMAN_JOINTS, build_model, load_model
from low_layer.physics import block_physics
from low_layer.rigid import RigidModel, rigid_dynamics


def test_named_elements_and_home_keyframe() -> None:
    m = load_model()
    for name in HUMAN_JOINTS + EXO_JOINTS:
        assert m.joint(name).type[0] == mujoco.mjtJoint.mjJNT_HINGE
    for name in CUFF_TENDONS:
        assert m.tendon_stiffness[m.tendon(name).id] > 0
    for name in BODY_NAMES:
        m.body(name)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    assert d.joint("elbow").qpos[0] == pytest.approx(np.pi / 2, abs=1e-4)
    assert d.joint("exo_elbow").qpos[0] == pytest.approx(d.joint("elbow").qpos[0])
    mujoco.mj_forward(m, d)
    # aligned at home: cuffs unloaded
    assert np.allclose(ArmExo(m).cuff_forces(), 0.0, atol=1e-9)


def test_scene_steps_60s_of_random_torques_without_warnings() -> None:
    arm = ArmExo()
    rng = np.random.default_rng(0)
    limit = arm.exo_torque_limit
    for _ in range(6000):  # 60 s, new random torques every 10 ms
        arm.set_torques(rng.uniform(-40, 40, 2), rng.uniform(-limit, limit))
        arm.step(10)
    assert arm.time == pytest.approx(60.0)
    assert np.isfinite(arm.qpos()).all() and np.isfinite(arm.qvel()).all()
    assert arm.new_warnings() == ()
    assert arm.divergence() is None
    lo, hi = arm.human_range.T
    assert (arm.q() > lo - 0.1).all() and (arm.q() < hi + 0.1).all()


def test_default_build_matches_the_xml() -> None:
    m0, m1 = load_model(), build_model()
    np.testing.assert_allclose(m1.body_mass, m0.body_mass, rtol=1e-4)
    np.testing.assert_allclose(m1.body_inertia, m0.body_inertia, rtol=1e-4)
    np.testing.assert_allclose(m1.body_pos, m0.body_pos, atol=1e-4)
    np.testing.assert_allclose(m1.site_pos, m0.site_pos, atol=1e-4)


def test_scaling_by_height_and_mass() -> None:
    base = build_model()
    tall = build_model(height=1.95, mass=100.0)
    r_h, r_m = 1.95 / 1.75, 100.0 / 75.0
    for body in ("upper_arm", "forearm"):
        assert tall.body(body).mass[0] == pytest.approx(base.body(body).mass[0] * r_m, rel=1e-4)
        assert tall.body(body).inertia[1] == pytest.approx(base.body(body).inertia[1] * r_m * r_h**2, rel=1e-4)
    assert tall.body("forearm").pos[2] == pytest.approx(base.body("forearm").pos[2] * r_h, rel=1e-6)
    # exo links follow the arm, cuffs unloaded at qpos0
    assert tall.body("exo_forearm").pos[2] == pytest.approx(tall.body("forearm").pos[2])
    d = mujoco.MjData(tall)
    mujoco.mj_forward(tall, d)
    assert np.allclose(d.ten_length, tall.tendon_lengthspring[:, 0])


@pytest.mark.parametrize(
    ("kw", "name"), [({"mass": -75.0}, "mass"), ({"height": float("nan")}, "height"), ({"height": "1.75"}, "height")]
)
def test_bad_body_parameters_are_rejected(kw: dict[str, float], name: str) -> None:
    with pytest.raises(ModelParameterError, match=name):
        build_model(**kw)


@pytest.mark.parametrize(
    ("args", "kw", "message"),
    [
        (("1.75", 75.0), {"arm": "arm4"}, "height: must be a number, got '1.75'"),
        ((1.75, True), {}, "mass: must be a number, got True"),
        ((1.75, 75.0), {"arm": ["arm4"]}, "arm: unknown arm \\['arm4'\\]"),
        ((1.75, 75.0), {"timestep": 1e-7}, "timestep: must be a number in \\[1e-05, 0.005\\] s, got 1e-07"),
        ((1.75, 75.0), {"integrator": 3}, "integrator: unknown integrator 3"),
    ],
)
def test_block_physics_refuses_bad_arguments_before_building(args, kw, message) -> None:
    # one line of the project's error, never a TypeError from the cache's hashing or from MjSpec
    with pytest.raises(ModelParameterError, match=message):
        block_physics(*args, **kw)


def test_rigid_model_matches_mujoco_when_cuffs_are_at_rest() -> None:
    arm = ArmExo()
    total = RigidModel.from_anthropometry(anthropometry()) + RigidModel.exo_from_model(arm.model)
    q, dq = np.array([0.7, 1.1]), np.array([0.5, -0.8])
    arm.data.qpos[:] = np.r_[q, q]
    arm.data.qvel[:] = np.r_[dq, dq]
    mujoco.mj_forward(arm.model, arm.data)
    full = np.zeros((4, 4))
    mujoco.mj_fullM(arm.model, arm.data, full)
    sel = np.array([[1, 0], [0, 1], [1, 0], [0, 1]], dtype=float)
    M, h = rigid_dynamics(total, q, dq)
    M = M - np.diag(total.armature)
    np.testing.assert_allclose(M, sel.T @ (full - np.diag(arm.model.dof_armature)) @ sel, rtol=1e-4)
    np.testing.assert_allclose(h, sel.T @ arm.data.qfrc_bias, rtol=1e-4)


def test_interaction_torque_balances_a_static_load() -> None:
    arm = ArmExo()
    arm.model.opt.gravity[:] = 0.0
    arm.reset()
    hold = arm.q_exo()
    for _ in range(3000):  # exo held by a stiff PD, 5 N m applied to the human elbow
        arm.data.qfrc_applied[:] = 0.0
        e = arm.q_exo() - hold
        arm.set_torques([0.0, 5.0], -3000.0 * e - 60.0 * arm.dq_exo())
        arm.step(1)
    np.testing.assert_allclose(arm.interaction_torque(), [0.0, -5.0], atol=1e-3)
    deflection = arm.q()[1] - arm.q_exo()[1]
    assert 0.02 < deflection < 0.15  # compliant cuffs: a few degrees, not rigid, not loose
