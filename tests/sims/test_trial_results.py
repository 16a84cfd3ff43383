"""A course is a typed value inside the trial; JSON only where a study directory writes and reads it."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from sims.errors import ResultFormatError, SimsError
from sims.runtime.store import ResultStore, StateError, TaskOutcome
from sims.trial.config import TrialConfig, TrialError
from sims.trial.course import run_course, run_course_group
from sims.trial.results import BlockRow, CourseGroupResult, CourseResult, ProbeSummary, SessionResult
from sims.trial.runner import make_tasks


@pytest.fixture(scope="module")
def courses() -> list[CourseResult]:
    """Patient 0 under a policy that practises and rests (the heuristic) and under no therapy."""
    cfg = TrialConfig(patients=2, sessions=2, blocks=2, block_duration=2.0, rest_between_blocks=5.0,
                      policies=("heuristic", "none"))  # fmt: skip
    return [run_course(t.payload) for t in make_tasks(cfg) if t.payload.index == 0]


def test_a_course_is_typed_all_the_way_down(courses: list[CourseResult]) -> None:
    active, none = courses
    assert isinstance(active, CourseResult) and isinstance(active.baseline, ProbeSummary)
    assert all(isinstance(s, SessionResult) for s in active.sessions) and len(active.sessions) == 2
    assert all(isinstance(b, BlockRow) for b in active.blocks) and len(active.blocks) == 4
    practised = [b for b in active.blocks if b.action == "practice"]
    assert practised and all(b.detail is not None and b.label == f"{b.controller}/{b.strategy}" for b in practised)
    assert active.totals.counts.practice_blocks == sum(s.counts.practice_blocks for s in active.sessions)
    assert active.fm_ue_change == active.fm_ue_post - active.fm_ue_baseline
    assert active.endpoint == pytest.approx(active.post.fm_proxy - active.baseline.fm_proxy)
    assert active.rested_fm_proxy() == [s.probe_start.fm_proxy for s in active.sessions] + [active.post.fm_proxy]
    assert active.baseline.kind == "planar" and len(active.baseline.subscores) == 4
    assert none.blocks == () and none.preset == active.preset
    with pytest.raises(dataclasses.FrozenInstanceError):
        active.endpoint = 0.0  # type: ignore[misc]


def test_json_round_trip_is_exact_and_keeps_the_file_format(courses: list[CourseResult]) -> None:
    for c in courses:
        data = json.loads(json.dumps(c.to_json(), allow_nan=False))
        assert CourseResult.from_json(data) == c
        assert CourseResult.from_json(data).to_json() == data
    data = courses[0].to_json()
    # the keys of the course files earlier versions wrote, in their order
    assert list(data) == ["policy", "describe", "index", "patient", "baseline", "post", "fm_ue_baseline",
                          "fm_ue_post", "fm_ue_change", "sessions", "blocks", "totals", "timing", "seconds",
                          "cpu_seconds", "endpoint"]  # fmt: skip
    assert list(data["sessions"][0])[:7] == ["practice_blocks", "rests", "safety_stops", "diverged",
                                             "active_repetitions", "active_seconds", "session"]  # fmt: skip
    assert list(data["blocks"][0])[-1] == "recovered" and "subscores" in data["baseline"]
    group = CourseGroupResult(tuple(courses))
    assert CourseGroupResult.from_json(json.loads(json.dumps(group.to_json()))) == group


def test_a_malformed_course_names_the_key(courses: list[CourseResult]) -> None:
    data = courses[0].to_json()
    broken = json.loads(json.dumps(data))
    del broken["sessions"][1]["probe_end"]["fm_proxy"]
    with pytest.raises(ResultFormatError, match=r"^sessions\[1\]\.probe_end\.fm_proxy: missing$"):
        CourseResult.from_json(broken)
    broken = json.loads(json.dumps(data))
    broken["totals"]["diverged"] = "none"
    with pytest.raises(ResultFormatError, match=r"^totals\.diverged: expected an integer, got 'none'$"):
        CourseResult.from_json(broken)
    broken = json.loads(json.dumps(data))
    broken["fm_ue_change"] += 1
    with pytest.raises(ResultFormatError, match="fm_ue_change: .* is not fm_ue_post - fm_ue_baseline"):
        CourseResult.from_json(broken)
    with pytest.raises(ResultFormatError, match=r"^blocks\[0\]\.action: expected 'rest' or 'practice'"):
        CourseResult.from_json(data | {"blocks": [data["blocks"][0] | {"action": "nap"}]})
    with pytest.raises(ResultFormatError, match="^result: expected an object, got list"):
        CourseResult.from_json([])


def test_the_store_writes_a_typed_result_and_reads_it_back(courses: list[CourseResult], tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    store.record("course/a", courses[0], TaskOutcome("course/a", "ok", 1))
    assert json.loads(store.result_path("course/a").read_text()) == courses[0].to_json()
    assert store.load("course/a", CourseResult) == courses[0]
    assert store.load("course/a") == courses[0].to_json()  # untyped: the JSON object itself
    # a result of the wrong shape (here a course group's) is refused naming the file and the key
    store.record("course/b", {"courses": []}, TaskOutcome("course/b", "ok", 1))
    with pytest.raises(StateError, match=r"course/b\.json: not a CourseResult: policy: missing"):
        store.load("course/b", CourseResult)


def test_a_course_group_is_the_courses_one_by_one(courses: list[CourseResult]) -> None:
    cfg = TrialConfig(patients=2, sessions=2, blocks=2, block_duration=2.0, rest_between_blocks=5.0,
                      policies=("heuristic", "none"))  # fmt: skip
    payloads = [t.payload for t in make_tasks(cfg) if t.payload.index == 0]
    group = run_course_group(payloads)
    untimed = [dataclasses.replace(c, timing={}, seconds=0.0, cpu_seconds=0.0) for c in (*group.courses, *courses)]
    assert untimed[:2] == untimed[2:]


def test_a_course_without_session_probes_has_the_same_patient_course() -> None:
    """Probes change nothing: skipping the session probes keeps every block, the recovery and both ends."""
    cfg = TrialConfig(patients=2, sessions=3, blocks=2, block_duration=2.0, rest_between_blocks=5.0,
                      policies=("fixed:transparent,active", "none", "heuristic"))  # fmt: skip
    tasks = {t.payload.policy_name: t.payload for t in make_tasks(cfg) if t.payload.index == 1}
    for name in ("fixed:transparent,active", "none"):
        full = run_course(tasks[name])
        lean = run_course(dataclasses.replace(tasks[name], session_probes=False))
        assert lean.baseline == full.baseline and lean.post == full.post and lean.endpoint == full.endpoint
        assert (lean.fm_ue_baseline, lean.fm_ue_post) == (full.fm_ue_baseline, full.fm_ue_post)
        assert lean.totals == full.totals
        assert [s.strength for s in lean.sessions] == [s.strength for s in full.sessions]
        assert [(b.action, b.status, b.recovered) for b in lean.blocks] == [
            (b.action, b.status, b.recovered) for b in full.blocks]  # fmt: skip
        assert lean.sessions[0].probe_start == full.baseline and lean.sessions[0].probe_end is None
        assert all(s.probe_start is None and s.fm_ue_start is None for s in lean.sessions[1:])
        assert lean.timing["probes"] < full.timing["probes"]
        with pytest.raises(SimsError, match="session 2 of this course has no start probe"):
            lean.rested_fm_proxy()
        back = CourseResult.from_json(json.loads(json.dumps(lean.to_json())))
        assert back == lean  # None probes read back as None
    with pytest.raises(TrialError, match="'heuristic' observes the probe"):
        run_course(dataclasses.replace(tasks["heuristic"], session_probes=False))
