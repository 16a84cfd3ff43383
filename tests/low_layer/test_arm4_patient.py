"""The patient on arm4: drive compensation of weakness; a damping its 100 Hz loop holds on light shoulder motions."""

from __future__ import annotations

import numpy as np
import pytest

from low_layer.patient import PATIENTS, Patient, PatientParams
from low_layer.patient.joints import PLANAR_ARM
from low_layer.patient.kernel import chain_intention
from low_layer.patient.paresis import compensated, paretic
from low_layer.physics import block_physics
from low_layer.probe3d import run_probe3d
from low_layer.serial_chain import chain_inverse_dynamics
from low_layer.work_area_test import run_work_area_test

HEALTHY = PatientParams(name="healthy", strength=(1.0, 1.0), noise_cv=0.02)


def test_compensation_raises_the_drive_up_to_the_paretic_maximum():
    s, tau_max = 0.25, 40.0
    for u in (-30.0, -2.0, 0.0, 3.0, 9.0, 50.0):
        assert compensated(u, s, 0.0) == u  # none: the command as it is
        # whole compensation: weakness is a lower maximum, a torque under it is produced whole
        assert paretic(compensated(u, s, 1.0), s, tau_max, 1.0) == pytest.approx(np.clip(u, -s * tau_max, s * tau_max))
        # half: the strength-scaled command raised by s^-1/2
        assert paretic(compensated(u, s, 0.5), s, tau_max, 1.0) == pytest.approx(
            s**0.5 * np.clip(u, -(s**0.5) * tau_max, s**0.5 * tau_max)
        )
    assert compensated(5.0, 0.0, 1.0) == 5.0 and compensated(5.0, 1.0, 1.0) == 5.0


def test_each_arm_has_its_compensation_and_a_patient_may_set_its_own():
    assert PLANAR_ARM.drive_compensation == 0.0
    assert block_physics(1.75, 75.0).patient_arm.drive_compensation == 0.0
    arm4 = block_physics(1.75, 75.0, arm="arm4").patient_arm
    assert arm4.drive_compensation == 1.0
    from low_layer.patient.kernel import CONSTANTS

    def constant(params: PatientParams, arm) -> float:
        p = Patient(params, "active", dt=0.01, rng=np.random.default_rng(0), arm=arm)
        return CONSTANTS.unpack(*p.arrays()[:2])["drive_compensation"]

    assert constant(PATIENTS["mild"], arm4) == 1.0 and constant(PATIENTS["mild"], PLANAR_ARM) == 0.0
    assert constant(PATIENTS["mild"].replace(drive_compensation=0.25), arm4) == 0.25
    assert constant(PATIENTS["mild"].replace(drive_compensation=0.25), PLANAR_ARM) == 0.25
    for bad in (-0.1, 1.5, float("nan"), "1"):
        with pytest.raises(ValueError, match="drive_compensation"):
            PATIENTS["mild"].replace(drive_compensation=bad)


def test_without_compensation_a_mild_arm_loses_work_area_under_its_own_weight():
    """What ``k = 0`` gives on arm4 (the strength-scaled command), against the arm's default ``k = 1``."""
    scaled = run_work_area_test(PATIENTS["mild"].replace(drive_compensation=0.0), loads=(0.0, 1.0))
    whole = run_work_area_test(PATIENTS["mild"], loads=(0.0, 1.0))
    assert scaled.ratios[1] < 0.9 < 0.95 < whole.ratios[1]


def test_the_damping_is_the_cited_one_in_series_with_what_the_sampled_loop_holds():
    arm = block_physics(1.75, 75.0, arm="arm4").patient_arm
    p = Patient(HEALTHY.replace(noise_cv=0.0), "active", dt=0.01, rng=np.random.default_rng(0), arm=arm)
    c, cj = p.arrays()[:2]
    from low_layer.patient.kernel import CONSTANTS

    values = CONSTANTS.unpack(c, cj)
    kp, kd, dt = np.array(values["kp"]), np.array(values["kd"]), values["dt"]
    zero = np.zeros(4)
    for q_ref in (np.array([0.785, 0.3, 0.0, 1.571]), np.array([0.0, 1.3, 0.0, 0.17]), np.array([0.3, 0.2, 0.0, 0.05])):
        q, dq = q_ref + np.array([0.02, -0.01, 0.03, 0.01]), np.array([0.4, -0.2, 0.6, 0.1])
        sensed = np.stack([q, dq, q_ref, zero, zero])
        out = np.empty(4)
        chain_intention(c, cj, sensed, out)
        m = np.array(
            [chain_inverse_dynamics(arm.chain, q_ref, zero, np.eye(4)[k], (0.0, 0.0, 0.0)) for k in range(4)]
        ).T
        damping = np.diag(kd) @ np.linalg.solve(m + dt * np.diag(kd), m)
        gravity = chain_inverse_dynamics(arm.chain, q_ref, zero, zero, arm.gravity)
        np.testing.assert_allclose(out, kp * (q_ref - q) + damping @ (zero - dq) + gravity, rtol=1e-9, atol=1e-12)
        # every motion's damping is below what a held-torque loop at dt can take (2 m / dt), and near the
        # cited Kd where the motion is heavy
        w, v = np.linalg.eigh(m)
        assert np.all(np.einsum("ji,jk,ki->i", v, damping, v) * dt < w)
    # the heavy elbow at the design pose keeps most of its cited damping
    q_ref = np.array([0.785, 0.3, 0.0, 1.571])
    m = np.array([chain_inverse_dynamics(arm.chain, q_ref, zero, np.eye(4)[k], (0.0, 0.0, 0.0)) for k in range(4)]).T
    damping = np.diag(kd) @ np.linalg.solve(m + dt * np.diag(kd), m)
    assert damping[0, 0] > 0.8 * kd[0]


def test_a_healthy_arm_moves_through_every_probe_item_on_arm4():
    """A full-strength arm's 100 Hz damping on the shoulder's light motions diverged before (2 of 7 items)."""
    probe = run_probe3d(HEALTHY)
    assert [name for name, status in probe.statuses if status != "ok"] == []
    # every item full but flexion 90-180 deg (0.88 of the range at the default seed, under the 0.9 of "full")
    assert probe.fm_proxy >= 60.0 and probe.scored_points >= 19
