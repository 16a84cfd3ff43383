"""Clinical CaMDP policies as trial policies: files, decisions, the rest action."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from high_layer.policy_io import save_policy
from sims.clinical.analysis import CONTROLLERS, STRATEGIES, clinical_labels
from sims.clinical.policy import ClinicalPolicyError, ClinicalTrialPolicy, load_trial_policy, save_centralized
from sims.episode.decisions import REST, Practice


def test_decentralized_policy_plays_its_pairs_and_rests():
    pi0 = np.zeros((3, 9), int)
    pi0[1, 4] = 1  # partial participation, (moderate, tiring) -> rest
    pi1 = np.full((3, 9), 1)
    pol = ClinicalTrialPolicy.decentralized(pi0, pi1, STRATEGIES, CONTROLLERS)
    rng = np.random.default_rng(0)
    assert pol.decide(SimpleNamespace(abstract_state=(1, 4, 2)), rng) is REST
    assert pol.decide(SimpleNamespace(abstract_state=(2, 4, 0)), rng) == Practice("assist_as_needed", "active")
    assert pol.describe()["policy"] == "clinical-decentralized"


def test_files_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    pi0, pi1 = rng.integers(0, 2, (3, 9)), rng.integers(0, 4, (3, 9))
    dec = tmp_path / "dec.json"
    save_policy(dec, pi0, pi1, clinical_labels())
    a = load_trial_policy(dec)
    assert a == ClinicalTrialPolicy.decentralized(pi0, pi1, STRATEGIES, CONTROLLERS, str(dec))
    pi = rng.integers(0, 8, 81)
    cen = tmp_path / "cen.json"
    save_centralized(cen, pi, STRATEGIES, CONTROLLERS, meta={"comment": "test"})
    b = load_trial_policy(cen)
    assert b.kind == "centralized"
    assert [a0 * 4 + a1 for a0, a1 in b.joint_actions] == pi.tolist()


def test_bad_files_name_the_problem(tmp_path):
    with pytest.raises(ClinicalPolicyError, match="no such clinical policy file"):
        load_trial_policy(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"kind": "centralized", "labels": {"A0": ["active"], "A1": ["x"], "S0": ["a"]}}))
    with pytest.raises(ClinicalPolicyError, match="state labels"):
        load_trial_policy(bad)
    with pytest.raises(ClinicalPolicyError, match="joint actions for 81 states"):
        ClinicalTrialPolicy(((0, 0),), STRATEGIES, CONTROLLERS, "centralized")


def test_shipped_clinical_spec_and_policies_fit_together():
    from pathlib import Path

    from high_layer.solvers.evaluation import evaluate_policy
    from high_layer.spec import load_camdp

    data = Path(__file__).resolve().parents[2] / "sims" / "data"
    spec = load_camdp(data / "clinical_camdp.json")
    assert spec.labels == clinical_labels() and spec.reward.name.lower() == "product"
    dec = load_trial_policy(data / "clinical_policy.json")
    cen = load_trial_policy(data / "clinical_centralized_policy.json")
    assert dec.kind == "decentralized" and cen.kind == "centralized"
    meta = json.loads((data / "clinical_policy.json").read_text())
    pi0 = np.array([[dec.joint_actions[(s0 * 9 + ss) * 3][0] for ss in range(9)] for s0 in range(3)])
    pi1 = np.array([[dec.joint_actions[ss * 3 + s1][1] for ss in range(9)] for s1 in range(3)])
    assert np.all(np.isfinite(evaluate_policy(spec, pi0, pi1).V))
    assert meta["objective"] > 0


def test_a_trial_course_rates_rests_and_blocks_with_the_clinical_abstraction():
    from low_layer import PATIENTS
    from low_layer.patient.recovery.params import RecoveryParams
    from sims.clinical import impairment_from_fm
    from sims.trial.config import TrialConfig
    from sims.trial.course import CourseTask, run_course

    # rest unless the exo already holds the arm (assistance state 2), then practise unassisted
    shape = (3, 9, 3)
    pairs = tuple((0, 0) if np.unravel_index(s, shape)[2] == 2 else (1, 0) for s in range(81))
    policy = ClinicalTrialPolicy(pairs, STRATEGIES, CONTROLLERS, "centralized", "test")
    cfg = TrialConfig(patients=2, sessions=1, blocks=3, block_duration=3.0, policies=("x",), rest_between_blocks=5.0)
    out = run_course(CourseTask(cfg, "x", policy, 0, PATIENTS["moderate"], RecoveryParams()))
    rows = out.blocks
    assert [r.action for r in rows] == ["rest", "practice", "rest"]
    imp = impairment_from_fm(out.sessions[0].probe_start.fm_proxy)
    assert rows[1].controller == "transparent" and rows[1].detail.abstract_state[1] // 3 == imp
