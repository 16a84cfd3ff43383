"""The 3D arm's unassisted probe: real runs on arm4 separate the presets, are seeded, and refuse bad input."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from low_layer import run_block
from low_layer.arm import ArmExo
from low_layer.ik import TARGET_MARGIN
from low_layer.model import arm_spec
from low_layer.outcomes.fm_items import MOVEMENTS, SCORED_ITEMS
from low_layer.outcomes.fugl_meyer import fugl_meyer_ue
from low_layer.outcomes.probe3d_score import fm_proxy, fm_proxy_points
from low_layer.patient import PATIENTS, PatientState
from low_layer.physics import block_physics
from low_layer.probe3d import (
    Probe3DError,
    coordination_targets,
    elevation,
    item_postures,
    main,
    run_probe3d,
)
from low_layer.results import LowLevelState

PRESETS = ("mild", "moderate", "severe")


@pytest.fixture(scope="module")
def probes():
    return {name: run_probe3d(name, seed=0) for name in PRESETS}


@pytest.fixture(scope="module")
def exo_range():
    return ArmExo(block_physics(1.75, 75.0, arm="arm4").model, arm_spec("arm4")).exo_range


def test_fm_proxy_separates_mild_moderate_severe(probes):
    fm = [probes[p].fm_proxy for p in PRESETS]
    assert all(0.0 <= x <= 66.0 for x in fm)
    assert fm[0] > fm[1] > fm[2]
    points = [probes[p].scored_points for p in PRESETS]
    assert points[0] > points[1] >= points[2]
    nihss = [probes[p].nihss_motor_arm for p in PRESETS]
    assert all(0 <= x <= 4 for x in nihss) and nihss == sorted(nihss)
    for p in probes.values():
        assert [k for k, _ in p.items] == list(SCORED_ITEMS) and all(s in (0, 1, 2) for _, s in p.items)
        assert p.fm_proxy == p.scores.fm_proxy and p.nihss_motor_arm == p.scores.nihss_motor_arm
        assert p.item_total == p.scores.item_total == fm_proxy(dict(p.items))[0]
        assert p.fm_proxy == fm_proxy_points(dict(p.scores.points))[0]
        # the FM-UE stays item-scored: it reads the item total, not the continuous proxy
        fm = fugl_meyer_ue(p)
        assert fm.true_score == p.item_total and fm.measured == p.scored_points and fm.items == p.items
        assert 0.0 < p.work_area_ratio <= 1.5 and len(p.work_areas) == 2


def test_the_synergy_flexes_the_elbow_of_impaired_arms_during_abduction(probes):
    """Moderate and severe lose the out-of-synergy abduction item to elbow flexion; mild keeps it straight."""
    faults = {p: dict(probes[p].scores.faults)["A.IV.shoulder_abduction_0_90"] for p in PRESETS}
    assert faults["mild"] == ""
    assert faults["moderate"] == faults["severe"] == "elbow_flexion"
    assert probes["mild"].item("A.IV.shoulder_abduction_0_90") > probes["moderate"].item("A.IV.shoulder_abduction_0_90")


def test_the_proxy_sees_a_small_strength_gain_the_item_total_does_not(probes):
    """Severe at seed 0, strength 0.10 -> 0.11 (a course's gain): the same items, a higher continuous proxy."""
    base = probes["severe"]
    stronger = run_probe3d(dataclasses.replace(PATIENTS["severe"], strength=(0.11, 0.11)), seed=0)
    assert stronger.items == base.items and stronger.item_total == base.item_total
    assert fugl_meyer_ue(stronger).true_score == fugl_meyer_ue(base).true_score
    assert stronger.fm_proxy > base.fm_proxy + 1.0
    # and the points that moved are items inside their partial band (or part D), none past its score + 1
    for (k, before), (_, after) in zip(base.scores.points, stronger.scores.points, strict=True):
        assert abs(after - stronger.item(k)) <= (1.8 if k == "D.time" else 1.0), k
        if before != after:
            assert base.item(k) == 1 or k.startswith("D.") or dict(base.scores.faults).get(k), k


def test_probe_is_seeded(probes):
    again = run_probe3d("moderate", seed=0)
    assert again == probes["moderate"]
    other = run_probe3d("moderate", seed=1)
    assert other.fractions != again.fractions


def test_fatigue_carries_in_and_effort_is_reset(probes):
    slacking = LowLevelState(patient=dataclasses.replace(PatientState.fresh(4), effort=0.2), tau_exo=np.zeros(4))
    assert run_probe3d("moderate", state=slacking, seed=0) == probes["moderate"]
    tired = run_block("resistive", "active", "moderate", 20.0, 3, arm="arm4").final_state
    assert tired.patient.fatigued_fraction > 0
    p = run_probe3d("moderate", state=tired, seed=0)
    assert 0.0 <= p.fm_proxy <= 66.0 and p.fractions != probes["moderate"].fractions


def test_postures_keep_the_margin_inside_the_exo_ranges(exo_range):
    postures = item_postures(exo_range)
    assert set(postures) == set(MOVEMENTS)
    lo, hi = exo_range[:, 0] + TARGET_MARGIN - 1e-9, exo_range[:, 1] - TARGET_MARGIN + 1e-9
    for start, target in postures.values():
        for q in (start, target):
            assert np.all((np.array(q) >= lo) & (np.array(q) <= hi)), q
    start, target = postures["shoulder_flexion_90_180"]
    assert target[0] == pytest.approx(exo_range[0, 1] - TARGET_MARGIN)  # the exo's 120 deg stop, not 180


def test_coordination_targets_put_the_hand_there():
    q, hand = coordination_targets(1.75, 75.0)
    model = block_physics(1.75, 75.0, arm="arm4").model
    data = mujoco.MjData(model)
    for row, want in zip(q, hand, strict=True):
        for j, name in enumerate(arm_spec("arm4").human_joints):
            data.qpos[model.joint(name).qposadr[0]] = row[j]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.site_xpos[model.site("hand").id], want, atol=1e-3)


def test_elevation_of_the_upper_arm():
    q = np.array([[0.0, 0.0, 0.3, 1.0], [np.pi / 2, 0.0, 0.0, 0.0], [0.0, np.pi / 2, 0.0, 0.0], [0.5, 0.5, 0.0, 0.0]])
    np.testing.assert_allclose(elevation(q), [0.0, np.pi / 2, np.pi / 2, np.arccos(np.cos(0.5) ** 2)])


def test_bad_input_names_the_argument(probes):
    with pytest.raises(Probe3DError, match="patient: unknown preset 'nobody'"):
        run_probe3d("nobody")
    with pytest.raises(Probe3DError, match="patient: expected a preset name or PatientParams"):
        run_probe3d(3)
    with pytest.raises(Probe3DError, match="seed: must be a non-negative int"):
        run_probe3d("mild", seed=-1)
    with pytest.raises(Probe3DError, match="state: expected LowLevelState or None"):
        run_probe3d("mild", state="tired")
    planar = run_block("transparent", "active", "mild", 0.5, 0).final_state
    with pytest.raises(Probe3DError, match="state: a state of 2 joints, arm 'arm4' has 4"):
        run_probe3d("mild", state=planar)
    with pytest.raises(Probe3DError, match="exo_range: expected a finite"):
        item_postures(np.zeros((2, 2)))


def test_main_prints_the_table(probes, capsys):
    main()
    out = capsys.readouterr().out
    for name in PRESETS:
        row = next(line for line in out.splitlines() if line.strip().startswith(name))
        assert f"{probes[name].item_total:6.1f} {probes[name].fm_proxy:8.1f}" in row
