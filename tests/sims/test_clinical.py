"""The clinical abstraction on real blocks: probe-rated impairment, own-work participation, aligned reward."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from low_layer import run_block
from low_layer.patient.recovery.dose import practice_from_block
from low_layer.patient.recovery.dynamics import learning_signal
from low_layer.patient.recovery.params import RecoveryParams
from low_layer.probe3d import run_probe3d
from sims.clinical import (
    ClinicalAbstraction,
    ClinicalAbstractionError,
    challenge,
    impairment_from_fm,
    preset_probe_fm,
)


@pytest.fixture(scope="module")
def blocks():
    """A few real 6 s blocks: (patient, strategy, controller) -> BlockResult."""
    out = {}
    for patient in ("mild", "severe"):
        for strategy in ("active", "passive"):
            for controller in ("transparent", "assist_as_needed", "passive_tracking"):
                out[patient, strategy, controller] = run_block(controller, strategy, patient, 6.0, 3)
    return out


def test_impairment_bands_follow_hoonhorst_2015():
    assert [impairment_from_fm(x) for x in (66, 48, 47.9, 32, 31.9, 0)] == [0, 0, 1, 1, 2, 2]
    with pytest.raises(ClinicalAbstractionError, match="fm"):
        impairment_from_fm(70)


def test_presets_are_rated_by_their_probe_into_their_own_class():
    assert [impairment_from_fm(preset_probe_fm(p)) for p in ("mild", "moderate", "severe")] == [0, 1, 2]


def test_impairment_comes_from_the_probe_not_from_the_block(blocks):
    ab = ClinicalAbstraction()
    for (patient, _, _), result in blocks.items():
        imp, _ = ab.shared_parts(ab(result).state[1])
        assert imp == (0 if patient == "mild" else 2)  # a passive block never reads "no movement"
    assert ab.with_probe(20.0).impairment == 2
    forced = ab.with_probe(60.0)(blocks["severe", "active", "transparent"])
    assert forced.state[1] == ab.shared_index(0, forced.state[1] % 3)


def test_participation_is_the_patients_own_work(blocks):
    ab = ClinicalAbstraction()
    for (_, strategy, _), result in blocks.items():
        f = ab(result).features
        if strategy == "passive":
            assert f["participation"] < 0.15
            assert ab(result).state[0] == 0
    mild_transparent = ab(blocks["mild", "active", "transparent"]).features
    assert mild_transparent["participation"] > 0.5  # the patient does the work, whatever the motor torque
    assert ab(blocks["mild", "active", "transparent"]).state[2] == 0
    assert ab(blocks["mild", "passive", "passive_tracking"]).state[2] == 2


def test_rewards_are_bounded_and_safety_stops_get_the_floor(blocks):
    ab = ClinicalAbstraction()
    for result in blocks.values():
        out = ab(result)
        assert all(ab.reward_floor <= r <= 1.0 for r in out.rewards)
        if result.status == "safety_stop":
            assert out.rewards[1] == ab.reward_floor


def test_product_reward_ranks_blocks_like_the_recovery_models_learning_signal(blocks):
    ab = ClinicalAbstraction()
    params = RecoveryParams()
    reward, signal = [], []
    for result in blocks.values():
        r = ab(result).rewards
        reward.append(r[0] * r[1] * r[2])
        signal.append(float(np.mean(learning_signal(practice_from_block(result), params))))
    rank = np.argsort(np.argsort(reward)), np.argsort(np.argsort(signal))
    rho = np.corrcoef(*rank)[0, 1]
    assert rho > 0.8


def test_challenge_point_peaks_at_the_optimum():
    e = np.linspace(0.0, 1.0, 101)
    phi = challenge(e, 0.2)
    assert e[np.argmax(phi)] == pytest.approx(0.2)
    assert challenge(0.2, 0.2) == pytest.approx(1.0)
    assert phi[0] == 0.0


def test_labels_shape_and_initial_state():
    ab = ClinicalAbstraction(impairment=1)
    labels = ab.state_labels()
    assert tuple(len(labels[k]) for k in ("S0", "Ss", "S1")) == ab.state_shape == (3, 9, 3)
    assert ab.initial_state() == (2, 3, 0)
    assert ClinicalAbstraction().initial_state(3) == (2, 6, 0)
    for ss in range(9):
        assert ab.shared_index(*ab.shared_parts(ss)) == ss
    assert labels["Ss"][ab.shared_index(2, 1)] == "severe, tiring"


def test_bad_thresholds_name_the_field():
    with pytest.raises(ClinicalAbstractionError, match="fatigue_edges"):
        ClinicalAbstraction(fatigue_edges=(0.3, 0.1))
    with pytest.raises(ClinicalAbstractionError, match="impairment"):
        ClinicalAbstraction(impairment=3)
    with pytest.raises(ClinicalAbstractionError, match="assist_cost"):
        ClinicalAbstraction(assist_cost=1.0)
    with pytest.raises(ClinicalAbstractionError, match="unknown for patient"):
        dataclasses.replace(ClinicalAbstraction())._impairment("mild#3")
    with pytest.raises(ClinicalAbstractionError, match="missing or non-finite 'error'"):
        ClinicalAbstraction().rate({"fatigue": 0.0, "participation": 0.5, "assistance": 0.0, "impairment": 0})


def test_arm4_presets_are_rated_on_the_fm_ue_scale_of_the_3d_probe():
    """The bands are FM-UE bands: the 3D probe's item total places arm4's presets, not its continuous proxy."""
    ab = ClinicalAbstraction()
    probes = {p: run_probe3d(p, seed=0) for p in ("mild", "moderate", "severe")}
    # arm4's moderate preset scores 53.1 items, inside the mild band (a known limitation, docs/explanation/arm4.md)
    assert [ab.with_probe(probes[p]).impairment for p in ("mild", "moderate", "severe")] == [0, 0, 2]
    severe = probes["severe"]
    assert severe.fm_proxy >= 32.0 > severe.item_total  # the proxy alone would call the severe arm moderate
