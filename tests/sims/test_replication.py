"""Virtual replications: protocol files (shipped ones and bad ones), the population, the course's
calendar, the analysis against known answers, the study (reproducible, resumable, refuses a changed
protocol), the CLI."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sims.cli.main import main
from sims.replication.analysis import Z95, compare_row
from sims.replication.calibration import calibrate
from sims.replication.course import ReplicationError, replication_steps
from sims.replication.population import candidate, preset_between
from sims.replication.protocol import PROTOCOLS, ProtocolError, Published, load_protocol, shipped_protocols
from sims.replication.results import Assessment, PatientCourse
from sims.replication.runner import ReplicationConfig, iter_tasks, run_replication
from sims.replication.therapy import PRACTICE_SHARE, policy_name, session_practice
from sims.trial.results import ProbeSummary

pytestmark = [pytest.mark.filterwarnings("ignore::ResourceWarning")]

TINY = """
[trial]
name = "tiny"
citation = "A made-up trial (tests only)"
role = "validation"

[population]
n = 4
days_since_stroke = [180, 3650]
fm_ue_baseline = [5, 60]

[[arm]]
name = "robot"
n = 2
therapy = "fixed:assist_as_needed,active"
sessions = 2
sessions_per_week = 3
repetitions_per_session = 100

[[arm]]
name = "control"
n = 2
therapy = "none"

[[outcome]]
measure = "fm_ue"
weeks = [1]

[[published]]
contrast = ["robot", "control"]
week = 1
measure = "fm_ue"
diff = 1.0
ci = [-1.0, 3.0]
source = "made up"

[[published]]
arm = "robot"
week = 1
measure = "fm_ue"
change = 0.5
ci = [-1.0, 2.0]
source = "made up"
"""


def write(tmp_path: Path, text: str = TINY, name: str = "tiny.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def fast(protocol: Path, **kw: Any) -> ReplicationConfig:
    return ReplicationConfig(protocols=(load_protocol(protocol),), blocks=1, block_duration=2.0, **kw)


# --- protocol files ---------------------------------------------------------------------------------


@pytest.mark.parametrize("path", shipped_protocols(), ids=lambda p: p.stem)
def test_every_shipped_protocol_loads_with_a_citation_and_rows(path: Path) -> None:
    p = load_protocol(path)
    assert p.name == path.stem and p.citation and p.published
    assert p.role in ("calibration", "validation")
    assert sum(a.n for a in p.arms) <= p.n
    for row in p.published:
        assert row.source and row.week in p.weeks


def test_the_calibration_trial_is_lo2010_and_the_others_are_validation() -> None:
    roles = {p.stem: load_protocol(p).role for p in shipped_protocols()}
    assert roles == {"lo2010": "calibration", "lang2016": "validation", "kahn2006": "validation",
                     "dromerick2021": "validation"}  # fmt: skip


def test_a_shipped_protocol_is_found_by_its_name() -> None:
    assert load_protocol("lo2010").arm("robot").n == 49


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (('role = "validation"', 'role = "test"'), "trial.role: expected one of calibration, validation"),
        (('n = 2\ntherapy = "none"', 'n = 2\ntherapy = "none"\nsessions = 3'), "arm 'control'.sessions: not for"),
        (("repetitions_per_session = 100", "repetitions_per_session = 100\nminutes_per_session = 5"), "exactly one"),
        (("sessions = 2", "sessions = 2.5"), "arm 'robot'.sessions: expected an integer >= 1"),
        (("sessions_per_week = 3", "sessions_per_week = nan"), "sessions_per_week: expected a finite number"),
        (("days_since_stroke = [180, 3650]", "days_since_stroke = [3650, 180]"), "low above high"),
        (("fm_ue_baseline = [5, 60]", "fm_ue_baseline = [5, 70]"), "fm_ue_baseline: must be >= 0 and <= 66"),
        (('contrast = ["robot", "control"]', 'contrast = ["robot", "sham"]'), "no arm 'sham'"),
        (("diff = 1.0", "diff = 5.0"), "lies outside its interval"),
        (('week = 1\nmeasure = "fm_ue"\ndiff', 'week = 2\nmeasure = "fm_ue"\ndiff'), "not an assessment week"),
        (("citation =", "cite ="), "unknown key 'cite'"),
        (('measure = "fm_ue"\nchange', 'measure = "arat"\nchange'), "no [[outcome]] measures 'arat'"),
    ],
)
def test_a_bad_protocol_is_refused_naming_the_file_table_and_key(tmp_path: Path, change: tuple[str, str],
                                                                 message: str) -> None:  # fmt: skip
    old, new = change
    assert old in TINY
    path = write(tmp_path, TINY.replace(old, new, 1))
    with pytest.raises(ProtocolError, match=None) as info:
        load_protocol(path)
    assert str(path) in str(info.value) and message in str(info.value), str(info.value)


def test_a_file_that_is_not_toml_or_missing_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ProtocolError, match="not a valid TOML file"):
        load_protocol(write(tmp_path, "[trial\nname ="))
    with pytest.raises(ProtocolError, match="no such protocol file .*shipped: .*lo2010"):
        load_protocol(tmp_path / "missing.toml")


def test_a_row_on_another_scale_needs_its_standardized_effect(tmp_path: Path) -> None:
    text = TINY.replace("weeks = [1]", 'weeks = [1]\n\n[[outcome]]\nmeasure = "arat"\nweeks = [1]')
    text = text.replace('measure = "fm_ue"\nchange', 'measure = "arat"\nchange')
    with pytest.raises(ProtocolError, match="compared by its standardized effect"):
        load_protocol(write(tmp_path, text))


# --- therapy, population --------------------------------------------------------------------------


def test_therapies_map_to_trial_policies_and_doses() -> None:
    lo = load_protocol("lo2010")
    assert policy_name(lo.arm("robot")) == "fixed:assist_as_needed,active"
    assert policy_name(lo.arm("intensive_comparison")) == "fixed:transparent,active"
    assert session_practice(lo.arm("robot")) == pytest.approx(60 * 60 * PRACTICE_SHARE) == pytest.approx(2048.0)
    lang = load_protocol("lang2016")
    assert [session_practice(a) for a in lang.arms] == [200.0, 400.0, 600.0]  # 100/200/300 reaches of 2 s


def test_candidates_span_the_severity_range_and_keep_their_days() -> None:
    strengths, days = [], []
    for c in range(60):
        patient, recovery = candidate([1, 2, c], f"p{c}", (60.0, 90.0))
        strengths.append(float(np.mean(patient.strength)))
        days.append(recovery.days_since_stroke)
    assert min(strengths) < 0.06 and max(strengths) > 0.5
    assert min(days) >= 60.0 and max(days) <= 90.0
    assert candidate([1, 2, 3], "x", (60.0, 90.0)) == candidate([1, 2, 3], "x", (60.0, 90.0))


def test_a_patient_between_the_presets_takes_the_nearest_spasticity() -> None:
    p = preset_between(0.25, "x")
    assert p.strength == (0.25, 0.25) and p.modified_ashworth == 1.5 and 0.06 < p.noise_cv < 0.08


# --- analysis on known numbers -----------------------------------------------------------------------


_PROBE = ProbeSummary("3d", 30.0, {}, 30.0, 2, (0.5,), ())


def fake(arm: str, base: list[float], follow: list[float], week: float = 1.0) -> list[PatientCourse]:
    """Patients of ``arm`` with these rated baseline and follow-up FM-UE (only what the analysis reads)."""
    return [PatientCourse("tiny", arm, "none", j, f"tiny:{arm}#{j}", 1, 200.0, (0.5, 0.5), False, _PROBE, b,  # type: ignore[arg-type]
                          (Assessment(week, 7.0 * week, f, f, f - b, f, 200.0 + 7.0 * week),))  # type: ignore[arg-type]
            for j, (b, f) in enumerate(zip(base, follow, strict=True))]  # fmt: skip


def test_a_contrast_is_the_ancova_difference_with_its_se_scaled_to_the_published_n(tmp_path: Path) -> None:
    bigger = TINY.replace('n = 2\ntherapy = "fixed', 'n = 8\ntherapy = "fixed').replace("n = 4\n", "n = 10\n")
    p = load_protocol(write(tmp_path, bigger))
    rng = np.random.default_rng(0)
    base_a, base_b = rng.uniform(10, 40, 32), rng.uniform(10, 40, 32)
    courses = {"robot": fake("robot", list(base_a), list(base_a + 3 + rng.normal(0, 1, 32))),
               "control": fake("control", list(base_b), list(base_b + rng.normal(0, 1, 32)))}  # fmt: skip
    row = compare_row(p.published[0], p, courses)
    sim = row["simulated"]
    assert sim["value"] == pytest.approx(3.0, abs=0.7)
    assert sim["n"] == [32, 32] and sim["n_published"] == [8, 2]
    # published n: 1/(1/8 + 1/2) = 1.6 effective patients against 16 simulated
    assert sim["se_at_published_n"] == pytest.approx(sim["se_simulated"] * math.sqrt(16 / 1.6))
    lo, hi = sim["interval_at_published_n"]
    assert hi - lo == pytest.approx(2 * Z95 * sim["se_at_published_n"])
    assert row["agrees"] == (lo <= 1.0 <= hi)
    assert row["direction_agrees"] is True


def test_an_arm_change_is_the_mean_change_with_its_se() -> None:
    p = load_protocol("lo2010")
    row = Published(("robot",), 12.0, "fm_ue", 3.0, (1.0, 5.0), None, None, "made up")
    courses = {"robot": fake("robot", [20.0] * 5, [20.0 + d for d in (1.0, 2.0, 3.0, 4.0, 5.0)], week=12.0)}
    res = compare_row(row, p, courses)
    sd = float(np.std([1, 2, 3, 4, 5], ddof=1))
    assert res["simulated"]["value"] == 3.0
    assert res["simulated"]["se_at_published_n"] == pytest.approx(sd / math.sqrt(49))
    assert res["agrees"] is True


def test_too_few_finished_patients_give_no_verdict(tmp_path: Path) -> None:
    p = load_protocol(write(tmp_path))
    row = compare_row(p.published[0], p, {"robot": fake("robot", [10.0], [12.0]), "control": []})
    assert row["agrees"] is None and row["simulated"]["value"] is None


# --- the study ------------------------------------------------------------------------------------


def test_a_course_keeps_the_calendar_screens_on_inclusion_and_is_reproducible(tmp_path: Path) -> None:
    config = fast(write(tmp_path))
    tasks = list(iter_tasks(config))
    assert [t.key for t in tasks] == ["tiny/robot/0000", "tiny/control/0000", "tiny/robot/0001", "tiny/control/0001"]
    out = [t.fn(t.payload) for t in tasks]
    again = tasks[0].fn(tasks[0].payload)
    assert dataclasses.replace(again, timing={}, seconds=0.0) == dataclasses.replace(out[0], timing={}, seconds=0.0)
    robot, control = out[0], out[1]
    assert [s.day for s in robot.sessions] == pytest.approx([0.0, 7 / 3])
    assert control.sessions == () and [a.week for a in control.assessments] == [1.0]
    assert robot.patient != control.patient  # a parallel-group trial: each arm its own patients
    for c in out:
        assert 5 <= c.fm_ue_baseline <= 60 and c.screened >= 1
        assert c.assessments[0].fm_ue_change == c.assessments[0].fm_ue - c.fm_ue_baseline
        assert PatientCourse.from_json(json.loads(json.dumps(c.to_json()))) == c  # the file reads back whole


def test_an_inclusion_range_the_model_cannot_meet_fails_with_a_clear_message(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("sims.replication.course.MAX_CANDIDATES", 3)
    config = fast(write(tmp_path, TINY.replace("fm_ue_baseline = [5, 60]", "fm_ue_baseline = [65.2, 65.8]")))
    task = next(iter_tasks(config))  # no integer score lies in the range
    with pytest.raises(ReplicationError, match=r"none of 3 candidates had a baseline FM-UE in \[65.2, 65.8\]"):
        next(replication_steps(task.payload))


def test_an_unknown_therapy_is_refused_before_anything_is_created(tmp_path: Path) -> None:
    config = fast(write(tmp_path, TINY.replace('therapy = "fixed:assist_as_needed,active"', 'therapy = "magic"')))
    with pytest.raises(ReplicationError, match="arm 'robot': therapy 'magic': unknown"):
        run_replication(config, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_the_study_writes_its_reports_resumes_and_refuses_a_changed_protocol(tmp_path: Path) -> None:
    path = write(tmp_path)
    out = tmp_path / "out"
    result = run_replication(fast(path), out, progress=False)
    assert not result.failed and len(result.outcomes) == 4
    report = json.loads((out / "replication.json").read_text())
    (proto,) = report["protocols"]
    assert proto["name"] == "tiny" and len(proto["rows"]) == 2 and proto["arms"]["robot"]["n"] == 2
    for row in proto["rows"]:
        assert row["agrees"] in (True, False) and len(row["simulated"]["interval_at_published_n"]) == 2
    md = (out / "replication.md").read_text()
    assert "| robot - control, week 1 (fm_ue) | FM-UE points | 1.00 [-1.00, 3.00] |" in md
    assert (out / "replication.png").stat().st_size > 10_000

    again = run_replication(fast(path), out, progress=False, resume=True)
    assert {o.status for o in again.outcomes} == {"skipped"}
    assert json.loads((out / "replication.json").read_text())["protocols"] == report["protocols"]

    path.write_text(TINY.replace("diff = 1.0", "diff = 1.5"), encoding="utf-8")
    with pytest.raises(ReplicationError, match="its content changed since the replication started"):
        run_replication(fast(path), out, progress=False, resume=True)


def test_the_command_runs_a_protocol_and_prints_the_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path)
    out = tmp_path / "cli"
    code = main(["replicate", str(path), "--out", str(out), "--blocks", "1", "--block-duration", "4",
                 "--no-progress", "--no-plots"])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "# Virtual replications of published trials" in printed and "## tiny (validation)" in printed
    assert not (out / "replication.png").exists()


def test_the_command_names_a_bad_protocol_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = write(tmp_path, TINY.replace('role = "validation"', 'role = "maybe"'))
    code = main(["replicate", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "trial.role" in err and not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("sessions = 24\n", "sessions = 100000000\n", r"arm 'robot'.sessions: 100000000 at 3 a week from week 0 "
         r"end in week 33333333, after week 520"),
        ('sessions_per_week = 3\nminutes', 'start_week = 1e300\nsessions_per_week = 3\nminutes',
         r"arm 'robot'.start_week: must be >= 0 and <= 520, got 1e\+300"),
        ("n = 10\n", "n = 11\n", r"population.n: 19, fewer than the 20 patients its arms' n add up to"),
    ],
)  # fmt: skip
def test_a_protocol_that_would_run_for_ever_or_oversubscribe_its_population_is_refused(
    tmp_path: Path, old: str, new: str, message: str
) -> None:
    text = (PROTOCOLS / "kahn2006.toml").read_text()
    assert text.count(old) >= 1
    path = tmp_path / "p.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ProtocolError, match=message):
        load_protocol(path)


def test_shipped_protocols_copied_elsewhere_still_load(tmp_path: Path) -> None:
    for p in shipped_protocols():
        copy = tmp_path / p.name
        shutil.copy(p, copy)
        assert load_protocol(copy).name == p.stem


# --- calibration ------------------------------------------------------------------------------------


def test_calibration_refuses_a_validation_protocol_and_an_uncalibrated_parameter(tmp_path: Path) -> None:
    with pytest.raises(ReplicationError, match="only protocols marked calibration"):
        calibrate([load_protocol(write(tmp_path))], "session_gain", [1.0], tmp_path / "c")
    cal = load_protocol(write(tmp_path, TINY.replace('role = "validation"', 'role = "calibration"'), "cal.toml"))
    with pytest.raises(ReplicationError, match="origin is 'literature'; only parameters marked calibrated"):
        calibrate([cal], "fast_time_constant", [1.0], tmp_path / "c")
    with pytest.raises(ReplicationError, match="not in the parameter card"):
        calibrate([cal], "magic", [1.0], tmp_path / "c")
    assert not (tmp_path / "c").exists()


def test_the_config_loads_protocols_by_name_or_file_and_refuses_anything_else() -> None:
    config = ReplicationConfig(protocols=("lo2010", shipped_protocols()[0]))
    assert [p.name for p in config.protocols] == ["lo2010", shipped_protocols()[0].stem]
    with pytest.raises(ReplicationError, match="got one; wrap it in a tuple"):
        ReplicationConfig(protocols="lo2010")  # type: ignore[arg-type]
    with pytest.raises(ReplicationError, match="expected a Protocol, a shipped name or a file, got int"):
        ReplicationConfig(protocols=(3,))  # type: ignore[arg-type]
    with pytest.raises(ProtocolError, match="nosuch: no such protocol file"):
        ReplicationConfig(protocols=("nosuch",))


@pytest.mark.parametrize("bad", ["0", "-1", "nan", "inf", "2e6", "x"])
def test_the_command_and_the_config_refuse_a_factor_by_one_rule(tmp_path: Path, capsys, bad: str) -> None:
    out = tmp_path / "c"
    code = main(["calibrate", "lo2010", "--parameter", "session_gain", "--factors", "1", bad, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and not out.exists(), err
    assert err.startswith("camdp calibrate: error: --factors: expected a factor > 0 and <= 1e+06, got"), err
    if bad != "x":
        with pytest.raises(ReplicationError, match=r"factor of session_gain: expected a factor > 0 and <= 1e\+06"):
            ReplicationConfig(protocols=("lo2010",), recovery_scale=(("session_gain", float(bad)),))


def test_calibration_runs_the_grid_and_names_the_card_value(tmp_path: Path) -> None:
    cal = load_protocol(write(tmp_path, TINY.replace('role = "validation"', 'role = "calibration"'), "cal.toml"))
    out = tmp_path / "c"
    res = calibrate([cal], "session_gain", [1.0, 3.0], out, blocks=1, block_duration=2.0, progress=False)
    assert res.factors == (1.0, 3.0) and res.best in (1.0, 3.0) and all(math.isfinite(x) for x in res.losses)
    assert (out / "factor-1" / "replication.json").is_file() and (out / "factor-3" / "replication.json").is_file()
    saved = json.loads((out / "calibration.json").read_text())
    assert saved["best"] == res.best and saved["card"]["write"].startswith("median = ")
    assert "# Calibration of `recovery.session_gain`" in (out / "calibration.md").read_text()
    # a larger factor on the practice gain cannot lower the simulated robot change
    grid = {g["factor"]: {r["label"]: r["simulated"] for r in g["rows"]} for g in saved["grid"]}
    label = "robot change, week 1 (fm_ue)"
    assert grid[3.0][label] >= grid[1.0][label] - 1e-9
