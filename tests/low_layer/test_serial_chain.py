"""The compiled serial-chain inverse dynamics against MuJoCo's own (mj_rne, mj_crb) and the planar closed form."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from low_layer.model import arm_spec, build_model
from low_layer.rigid import RigidModel, rigid_dynamics
from low_layer.rigid_chain import ChainDynamics
from low_layer.serial_chain import CHAIN_FIELDS, ChainError, chain_inverse_dynamics, chain_rows


def _mujoco_torques(model, joints, q, dq, ddq):
    M, h = ChainDynamics(model, joints).terms(q, dq)
    return np.einsum("...ij,...j->...i", M, ddq) + h


def _states(n, k=40, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.2, 1.2, (k, n)), rng.uniform(-4, 4, (k, n)), rng.uniform(-20, 20, (k, n))


@pytest.mark.parametrize("arm", ["arm_exo", "arm4"])
@pytest.mark.parametrize("side", ["human_joints", "exo_joints"])
def test_chain_matches_mujoco_newton_euler(arm, side):
    model = build_model(height=1.62, mass=58.0, arm=arm)
    joints = getattr(arm_spec(arm), side)
    rows = chain_rows(model, joints)
    assert rows.shape == (len(joints), len(CHAIN_FIELDS))
    q, dq, ddq = _states(len(joints))
    want = _mujoco_torques(model, joints, q, dq, ddq)
    got = chain_inverse_dynamics(rows, q, dq, ddq, model.opt.gravity)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
    # gravity alone, and inertia alone, are the same split MuJoCo makes
    zero = np.zeros_like(q)
    np.testing.assert_allclose(
        chain_inverse_dynamics(rows, q, zero, zero, model.opt.gravity),
        ChainDynamics(model, joints).gravity_torques(q),
        atol=1e-10,
    )


def test_planar_chain_matches_the_closed_form():
    model = build_model()
    exo = RigidModel.exo_from_model(model)
    rows = chain_rows(model, arm_spec("arm_exo").exo_joints)
    q, dq, ddq = _states(2, seed=3)
    for k in range(q.shape[0]):
        M, h = rigid_dynamics(exo, q[k], dq[k])
        got = chain_inverse_dynamics(rows, q[k], dq[k], ddq[k])
        np.testing.assert_allclose(got, M @ ddq[k] + h, rtol=1e-9, atol=1e-9)


_WELDED = """
<mujoco>
  <option gravity="0.3 -1 -9.5"/>
  <worldbody>
    <body name="base" pos="0.1 0.2 1.0" euler="0.3 0 0.2">
      <body name="a">
        <joint name="j0" type="hinge" axis="0 1 0" pos="0 0 0.02" armature="0.01"/>
        <joint name="j1" type="hinge" axis="1 0 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03" mass="1.3"/>
        <body name="tool" pos="0.05 0 -0.3" euler="0.4 0.2 0">
          <geom type="box" size="0.05 0.02 0.01" mass="0.4" pos="0.02 0 0"/>
        </body>
        <body name="b" pos="0 0 -0.3" quat="0.9 0.1 0.3 0">
          <joint name="j2" type="hinge" axis="0.6 0.8 0" ref="0.2"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 -0.25" size="0.025" mass="0.9"/>
        </body>
      </body>
    </body>
    <body name="other">
      <joint name="free_slide" type="slide" axis="1 0 0"/>
      <geom type="sphere" size="0.05" mass="1"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_welded_bodies_tilted_axes_and_a_joint_reference():
    model = mujoco.MjModel.from_xml_string(_WELDED)
    joints = ("j0", "j1", "j2")
    rows = chain_rows(model, joints)
    assert rows[0, CHAIN_FIELDS.index("mass")] == 0.0  # j0 acts before j1 in one body: massless
    assert rows[1, CHAIN_FIELDS.index("mass")] == pytest.approx(1.7)  # the segment with the welded tool
    q, dq, ddq = _states(3, seed=5)
    q[:, 2] += 0.2
    want = _mujoco_torques(model, joints, q, dq, ddq)
    np.testing.assert_allclose(chain_inverse_dynamics(rows, q, dq, ddq, model.opt.gravity), want, atol=1e-10)


@pytest.mark.parametrize(
    ("joints", "message"),
    [
        ((), "at least one joint"),
        (("j0", "nope"), "no joint 'nope'"),
        (("free_slide",), "'free_slide' is not a hinge"),
        (("j1", "j0", "j2"), "'j0' acts before 'j1'"),
        (("j0", "j2"), "body 'a' has a joint outside the chain"),
        (("j2", "j0"), "'j0' is not in the body of 'j2' or below it"),
        (("j2",), "hangs from a body that a joint moves"),
    ],
)
def test_what_is_not_a_serial_chain_is_refused(joints, message):
    model = mujoco.MjModel.from_xml_string(_WELDED)
    with pytest.raises(ChainError, match=message):
        chain_rows(model, joints)


def test_bad_shapes_are_refused():
    rows = chain_rows(build_model(arm="arm4"), arm_spec("arm4").human_joints)
    with pytest.raises(ChainError, match=r"q, dq, ddq: expected shape \(\.\.\., 4\)"):
        chain_inverse_dynamics(rows, np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ChainError, match="rows, gravity"):
        chain_inverse_dynamics(rows[:, :5], np.zeros(4), np.zeros(4), np.zeros(4))


def test_the_inertia_is_the_torques_of_unit_accelerations():
    """``chain_inertia`` (composite bodies, one pass) against ``chain_torques`` column by column and MuJoCo's own."""
    from low_layer.serial_chain import chain_inertia

    rng = np.random.default_rng(3)
    cases = [(build_model(arm=arm), joints) for arm in ("arm_exo", "arm4") for joints in (arm_spec(arm).human_joints,)]
    cases.append((mujoco.MjModel.from_xml_string(_WELDED), ("j0", "j1", "j2")))
    for model, joints in cases:
        rows = chain_rows(model, joints)
        n = len(joints)
        for _ in range(5):
            q = rng.uniform(-1.0, 1.5, n)
            got = np.empty((n, n))
            chain_inertia(rows, 0, q, got)
            unit = np.stack(
                [chain_inverse_dynamics(rows, q, np.zeros(n), e, (0.0, 0.0, 0.0)) for e in np.eye(n)], axis=1
            )
            np.testing.assert_allclose(got, unit, rtol=1e-12, atol=1e-14)
            assert np.all(np.linalg.eigvalsh(got) > 0)
    # the welded chain is the whole of its model: MuJoCo's own inertia, mj_fullM, at its joints
    model = mujoco.MjModel.from_xml_string(_WELDED)
    data = mujoco.MjData(model)
    q = np.array([0.3, -0.4, 0.9])
    dofs = [int(model.joint(j).dofadr[0]) for j in ("j0", "j1", "j2")]
    data.qpos[[int(model.joint(j).qposadr[0]) for j in ("j0", "j1", "j2")]] = q
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    got = np.empty((3, 3))
    chain_inertia(chain_rows(model, ("j0", "j1", "j2")), 0, q, got)
    np.testing.assert_allclose(got, full[np.ix_(dofs, dofs)], atol=1e-12)


@pytest.mark.parametrize("arm", ["arm_exo", "arm4"])
def test_torques_and_inertia_in_one_pass_are_the_two_calls_bit_for_bit(arm):
    """What the patient's intention calls each step: the same numbers as ``chain_torques`` and ``chain_inertia``."""
    from low_layer.serial_chain import chain_inertia, chain_torques, chain_torques_and_inertia

    model = build_model(arm=arm)
    rows = chain_rows(model, arm_spec(arm).human_joints)
    gravity = np.ascontiguousarray(model.opt.gravity)
    n = rows.shape[0]
    for q, dq, ddq in zip(*_states(n, k=8, seed=5), strict=True):
        tau, inertia = np.empty(n), np.empty((n, n))
        chain_torques_and_inertia(rows, 0, gravity, q, dq, ddq, tau, inertia)
        want_tau, want_inertia = np.empty(n), np.empty((n, n))
        chain_torques(rows, 0, gravity, q, dq, ddq, want_tau)
        chain_inertia(rows, 0, q, want_inertia)
        assert np.array_equal(tau, want_tau) and np.array_equal(inertia, want_inertia)


@pytest.mark.parametrize("arm", ["arm_exo", "arm4", "welded"])
def test_gravity_alone_is_the_torques_at_rest_bit_for_bit(arm):
    """What the assist-as-needed weight support calls each period: ``chain_torques`` at rest."""
    from low_layer.serial_chain import chain_gravity_torques, chain_torques

    if arm == "welded":
        model, joints = mujoco.MjModel.from_xml_string(_WELDED), ("j0", "j1", "j2")
    else:
        model, joints = build_model(arm=arm), arm_spec(arm).human_joints
    rows = chain_rows(model, joints)
    n = rows.shape[0]
    q = np.vstack([_states(n, k=30, seed=9)[0], np.zeros(n), rows[:, CHAIN_FIELDS.index("zero_angle")]])
    for gravity in (np.ascontiguousarray(model.opt.gravity), np.array([1.5, -2.0, -9.0]), np.zeros(3)):
        for qk in q:
            got, want, zero = np.empty(n), np.empty(n), np.zeros(n)
            chain_gravity_torques(rows, 0, gravity, qk, got)
            chain_torques(rows, 0, gravity, qk, zero, zero, want)
            assert np.array_equal(got, want), (qk, got, want)  # equal values (a zero may differ in sign)
