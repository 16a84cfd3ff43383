"""A trial's cohort at a chosen time since stroke (``--days-since-stroke``): subacute patients recover
spontaneously without therapy, and the other draws of the cohort do not move."""

from __future__ import annotations

import dataclasses

import pytest

from sims.cli.main import main
from sims.trial import TrialConfig, TrialError
from sims.trial.course import CourseTask, run_course
from sims.trial.policies import NoTherapy
from sims.trial.runner import trial_patient


def test_the_range_replaces_only_the_time_since_stroke() -> None:
    chronic = TrialConfig(patients=3, sessions=1, blocks=1, seed=4)
    subacute = dataclasses.replace(chronic, days_since_stroke=(14.0, 30.0))
    for k in range(3):
        (p0, r0), (p1, r1) = trial_patient(chronic, k), trial_patient(subacute, k)
        assert p0 == p1 and 14.0 <= r1.days_since_stroke <= 30.0 and r0.days_since_stroke >= 180.0
        assert dataclasses.replace(r1, days_since_stroke=r0.days_since_stroke) == r0
    assert "days_since_stroke" not in chronic.as_dict()  # the manifest of a card cohort is unchanged
    assert subacute.as_dict()["days_since_stroke"] == [14.0, 30.0]


@pytest.mark.parametrize("days", [(30.0, 14.0), (-1.0, 5.0), (1.0,), "14-30", (1.0, float("nan"))])
def test_a_bad_range_is_refused(days: object) -> None:
    with pytest.raises(TrialError, match="days"):
        TrialConfig(patients=2, sessions=1, blocks=1, days_since_stroke=days)  # type: ignore[arg-type]


def test_subacute_patients_without_therapy_recover_and_chronic_ones_do_not() -> None:
    out = {}
    for name, days in (("subacute", (14.0, 20.0)), ("chronic", None)):
        cfg = TrialConfig(patients=2, sessions=3, blocks=1, block_duration=4.0, seed=11, policies=("none",),
                          hours_between_sessions=24.0 * 14, days_since_stroke=days, presets=("moderate",))  # fmt: skip
        gains = []
        for k in range(2):
            patient, recovery = trial_patient(cfg, k)
            course = run_course(CourseTask(cfg, "none", NoTherapy(), k, patient, recovery))
            gains.append(course.post.fm_ue_true - course.baseline.fm_ue_true)
        out[name] = gains
    assert min(out["subacute"]) > 1.0, out  # six weeks of spontaneous recovery, a few weeks after the stroke
    assert max(abs(g) for g in out["chronic"]) < 2.46, out  # within the FM-UE's SEM (the card's 2.46)


def test_the_command_takes_the_range(tmp_path, capsys) -> None:  # noqa: ANN001
    code = main(["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--block-duration", "4",
                 "--policies", "none", "--out", str(tmp_path / "t"), "--days-since-stroke", "14", "30",
                 "--no-record", "--no-plots", "--no-progress"])  # fmt: skip
    assert code == 0
    code = main(["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--policies", "none",
                 "--out", str(tmp_path / "u"), "--days-since-stroke", "30", "14"])  # fmt: skip
    assert code == 2 and "--days-since-stroke" in capsys.readouterr().err and not (tmp_path / "u").exists()
