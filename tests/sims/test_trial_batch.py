"""Courses run in lockstep (batched blocks) give the same trial as courses run one by one."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from sims.designs import DESIGNS
from sims.trial.config import TrialConfig, TrialError
from sims.trial.course import run_course, run_course_group
from sims.trial.results import CourseResult
from sims.trial.runner import make_tasks, run_trial

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore:.*(multi-threaded|fork).*:DeprecationWarning"),
]

#: Keys of a course result that measure the machine, not the simulation.
TIMING_KEYS = ("timing", "seconds", "cpu_seconds")


def _strip(course: CourseResult) -> dict[str, Any]:
    return {k: v for k, v in course.to_json().items() if k not in TIMING_KEYS}


def _config() -> TrialConfig:
    return TrialConfig(
        patients=2, sessions=1, blocks=2, block_duration=1.5, rest_between_blocks=5.0,
        policies=("heuristic", "none", "random", "fixed:passive_tracking,passive"),
        spec=str(DESIGNS["nihss"].spec_path),
    )  # fmt: skip


def test_course_group_equals_courses_one_by_one() -> None:
    payloads = [t.payload for t in make_tasks(_config())]
    alone = [run_course(p) for p in payloads]
    together = run_course_group(payloads).courses
    assert [_strip(c) for c in together] == [_strip(c) for c in alone]


def test_trial_with_batched_courses_writes_the_same_report(tmp_path: Path) -> None:
    cfg = _config()
    one = run_trial(cfg, tmp_path / "one", progress=False, record=False, plots=False)
    many = run_trial(cfg, tmp_path / "many", progress=False, record=False, plots=False, batch=3)
    assert [t.key.split("/")[0] for t in make_tasks(cfg, 3)] == ["group"] * 3
    for name in cfg.policies:
        assert [_strip(c) for c in many.courses[name] if c] == [_strip(c) for c in one.courses[name] if c]
    a = json.loads((tmp_path / "one" / "trial.json").read_text())
    b = json.loads((tmp_path / "many" / "trial.json").read_text())
    assert a["policies"] == b["policies"] and a["comparisons"] == b["comparisons"]


def test_batch_must_be_a_positive_int() -> None:
    with pytest.raises(TrialError, match="--batch: expected a positive integer, got 0"):
        make_tasks(_config(), 0)


def test_cli_batch_writes_the_same_trial_json_and_is_kept_on_resume(tmp_path: Path, capsys: Any) -> None:
    from sims.cli.main import main

    args = ["trial", "--patients", "2", "--sessions", "1", "--blocks", "2", "--block-duration", "4", "--rest", "5",
            "--policies", "heuristic", "none", "random", "--no-progress", "--no-plots", "--no-record"]  # fmt: skip
    assert main([*args, "--out", str(tmp_path / "one")]) == 0
    assert main([*args, "--out", str(tmp_path / "many"), "--batch", "4"]) == 0
    capsys.readouterr()
    a, b = (json.loads((tmp_path / d / "trial.json").read_text()) for d in ("one", "many"))
    assert {k: v for k, v in a.items() if k != "run"} == {k: v for k, v in b.items() if k != "run"}
    same = ("courses", "courses_ok", "courses_run", "failed", "blocks_simulated", "probes")
    assert {k: a["run"][k] for k in same} == {k: b["run"][k] for k in same} and a["run"]["courses"] == 6
    assert json.loads((tmp_path / "many" / "manifest.json").read_text())["batch"] == 4
    code = main([*args, "--out", str(tmp_path / "many"), "--resume", "--batch", "2"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "resume with --batch 4" in err, err
    assert main([*args, "--out", str(tmp_path / "many"), "--resume", "--batch", "4"]) == 0
    capsys.readouterr()
    code = main([*args, "--out", str(tmp_path / "zero"), "--batch", "0"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.endswith("--batch: expected a positive integer, got 0 (see camdp trial --help)"), err
    assert not (tmp_path / "zero").exists()
