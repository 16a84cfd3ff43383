"""A trial course records the FM-UE (0-66, rater error per assessment and arm) at every probe."""

from __future__ import annotations

from sims.trial.config import TrialConfig
from sims.trial.course import run_course
from sims.trial.runner import make_tasks


def test_every_probe_has_an_fm_ue_and_the_rater_error_does_not_cancel_between_arms() -> None:
    cfg = TrialConfig(
        patients=2, sessions=2, blocks=1, block_duration=3.0, policies=("none", "fixed:transparent,active")
    )
    tasks = [t for t in make_tasks(cfg) if t.payload.index == 0]
    out = {t.payload.policy_name: run_course(t.payload) for t in tasks}
    for c in out.values():
        rated = [(c.fm_ue_baseline, c.baseline), (c.fm_ue_post, c.post)]
        rated += [(s.fm_ue_start, s.probe_start) for s in c.sessions] + [(s.fm_ue_end, s.probe_end) for s in c.sessions]
        for fm, probe in rated:
            assert isinstance(fm, int) and 0 <= fm <= 66
            assert abs(fm - probe.fm_ue_true) < 4 * 2.46
            assert set(probe.fm_ue_items) >= {"A.II.elbow_flexion", "D.time"}
        assert c.fm_ue_change == c.fm_ue_post - c.fm_ue_baseline
        days = [s.days_since_stroke for s in c.sessions]
        assert days[0] >= 180 and days[1] - days[0] == cfg.hours_between_sessions / 24.0
    none, active = out["none"], out["fixed:transparent,active"]
    # the same patient and probe (paired): the probe summary agrees, the raters' scores do not always
    assert none.baseline == active.baseline
    pairs = [(none.fm_ue_baseline, active.fm_ue_baseline)]
    pairs += [(a.fm_ue_start, b.fm_ue_start) for a, b in zip(none.sessions, active.sessions, strict=True)]
    assert any(x != y for x, y in pairs)
    # no therapy in a chronic patient: the error-free score does not move beyond the probe's own noise
    assert abs(none.post.fm_ue_true - none.baseline.fm_ue_true) < 2.46
