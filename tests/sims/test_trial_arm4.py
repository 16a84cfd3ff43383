"""A virtual trial on the four-joint 3D arm: courses, the 3D probe as the measurement, and what the report says."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sims.trial import TrialConfig, TrialError, run_trial


@pytest.fixture(scope="module")
def trial(tmp_path_factory):
    out = tmp_path_factory.mktemp("trial_arm4") / "t"
    cfg = TrialConfig(patients=2, sessions=1, blocks=1, policies=("fixed:assist_as_needed,active",), seed=5, arm="arm4")
    return run_trial(cfg, out, progress=False, record=False, plots=False), out


def test_a_trial_runs_on_arm4_and_says_so(trial):
    res, out = trial
    report = json.loads((out / "trial.json").read_text())
    assert report["config"]["arm"] == "arm4"
    assert "on the arm-exo model `arm4`" in (out / "summary.md").read_text()
    courses = res.courses["fixed:assist_as_needed,active"]
    assert len(courses) == 2
    for c in courses:
        base = c.baseline
        # the 3D probe's own items are the measurement: ten 0/1/2 items, the work-area ratio beside them
        assert base.kind == "3d" and len(base.fm_ue_items) == 10 and set(base.fm_ue_items.values()) <= {0, 1, 2}
        assert 0.0 <= base.fm_ue_true <= 66.0 and 0.0 < base.work_area_ratio <= 1.5
        assert c.totals.counts.practice_blocks == 1 and len(c.sessions[0].strength) == 2


def test_a_planar_trial_keeps_its_manifest_without_an_arm():
    assert "arm" not in TrialConfig(patients=2, sessions=1, blocks=1, policies=("none",)).as_dict()
    with pytest.raises(TrialError, match="TrialConfig.arm: unknown arm 'arm9'"):
        TrialConfig(patients=2, sessions=1, blocks=1, policies=("none",), arm="arm9")
    assert Path  # used by the fixture's paths
