"""A trial as a clinical trial reports it: the analysis plan fixed before the first course, the flow, the MCSE."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

import pytest

from sims.runtime.files import sha256_json
from sims.trial.config import TrialConfig, TrialError
from sims.trial.course import CourseTask, run_course
from sims.trial.endpoints import DEFAULT_ENDPOINT, ENDPOINTS
from sims.trial.plan import PLAN_FILE, analysis_plan
from sims.trial.runner import run_trial

ENDPOINT, ENDPOINT_DESCRIPTION = DEFAULT_ENDPOINT, ENDPOINTS[DEFAULT_ENDPOINT].description

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore:.*(multi-threaded|fork).*:DeprecationWarning"),
]


def _tiny(**kw: Any) -> TrialConfig:
    base: dict[str, Any] = dict(patients=3, sessions=1, blocks=1, block_duration=2.0, rest_between_blocks=0.0,
                                policies=("heuristic", "none"), retries=0)  # fmt: skip
    return TrialConfig(**(base | kw))


def test_the_plan_is_on_disk_before_the_first_course_and_in_the_report(tmp_path: Path) -> None:
    out = tmp_path / "t"
    seen: list[str] = []

    def watching(task: CourseTask) -> Any:
        plan_file = out / PLAN_FILE
        assert plan_file.is_file(), "a course ran before the analysis plan was written"
        manifest = json.loads((out / "manifest.json").read_text())
        seen.append(manifest["analysis_plan_sha256"])
        assert sha256_json(json.loads(plan_file.read_text())) == manifest["analysis_plan_sha256"]
        return run_course(task)

    cfg = _tiny()
    res = run_trial(cfg, out, progress=False, record=False, plots=False, course_fn=watching)
    assert len(seen) == 6 and len(set(seen)) == 1
    saved = res.report["analysis_plan"]
    assert saved["sha256"] == seen[0] and saved["file"] == PLAN_FILE and saved["written"] == "before the first course"
    assert saved["plan"] == json.loads((out / PLAN_FILE).read_text())
    assert saved["plan"]["comparisons"] == [["heuristic", "none"]]
    assert saved["plan"]["primary_endpoint"]["name"] == ENDPOINT
    assert "Analysis plan `analysis_plan.json`" in (out / "summary.md").read_text()


def test_the_plan_depends_on_the_config_only() -> None:
    a = analysis_plan(_tiny(), endpoint=ENDPOINT, endpoint_description=ENDPOINT_DESCRIPTION)
    b = analysis_plan(_tiny(), endpoint=ENDPOINT, endpoint_description=ENDPOINT_DESCRIPTION)
    assert sha256_json(a) == sha256_json(b) and "robust" not in a
    robust = analysis_plan(_tiny(uncertainty=4), endpoint=ENDPOINT, endpoint_description=ENDPOINT_DESCRIPTION)
    assert robust["robust"]["draws"] == 4 and robust["design"]["patients"] == 12


def test_a_resume_under_another_plan_is_refused_before_any_work(tmp_path: Path) -> None:
    out = tmp_path / "t"
    cfg = _tiny(patients=2, policies=("none",))
    run_trial(cfg, out, progress=False, record=False, plots=False)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["analysis_plan_sha256"] = hashlib.sha256(b"another plan").hexdigest()
    (out / "manifest.json").write_text(json.dumps(manifest))
    before = (out / "trial.json").read_bytes()
    with pytest.raises(TrialError, match="analysis plan differs from the one written before the first course"):
        run_trial(cfg, out, resume=True, progress=False, record=False, plots=False)
    assert (out / "trial.json").read_bytes() == before


def test_the_flow_counts_losses_and_the_mcse_is_sd_over_root_n(tmp_path: Path) -> None:
    def flaky(task: CourseTask) -> Any:
        if task.policy_name == "heuristic" and task.index == 1:
            raise RuntimeError("worker lost")
        return run_course(task)

    res = run_trial(_tiny(), tmp_path, progress=False, record=False, plots=False, course_fn=flaky)
    flow = res.report["flow"]
    assert flow["enrolled"] == 3 and flow["lost"] == ["course/heuristic/0001"]
    assert flow["arms"]["heuristic"] == {"allocated": 3, "completed": 2, "lost_to_simulation_failure": 1, "not_run": 0,
                                         "analysed": 2, "diverged_blocks": 0}  # fmt: skip
    assert flow["arms"]["none"]["completed"] == 3 and flow["paired_analysed"] == {"heuristic vs none": 2}
    for p in res.report["policies"].values():
        ep = p["endpoint"]
        assert ep["mcse"] == pytest.approx(ep["sd"] / math.sqrt(ep["n"]))
    (cmp,) = res.report["comparisons"]
    assert cmp["mcse"] == pytest.approx(cmp["sd"] / math.sqrt(2))
    summary = (tmp_path / "summary.md").read_text()
    assert "## Flow (CONSORT)" in summary and "| heuristic | 3 | 2 | 1 | 0 | 2 |" in summary


def test_a_trial_that_started_without_a_plan_says_when_it_got_one(tmp_path: Path) -> None:
    out = tmp_path / "t"
    cfg = _tiny(patients=2, policies=("none",))
    run_trial(cfg, out, progress=False, record=False, plots=False)
    manifest = json.loads((out / "manifest.json").read_text())
    for key in ("analysis_plan_sha256", "analysis_plan_written"):
        del manifest[key]  # as a trial started by a version that wrote no plan
    (out / "manifest.json").write_text(json.dumps(manifest))
    (out / PLAN_FILE).unlink()
    res = run_trial(cfg, out, resume=True, progress=False, record=False, plots=False)
    assert res.report["analysis_plan"]["written"] == "at a resume, after 2 tasks had finished"
    again = run_trial(cfg, out, resume=True, progress=False, record=False, plots=False)
    assert again.report["analysis_plan"]["written"] == "at a resume, after 2 tasks had finished"  # kept
