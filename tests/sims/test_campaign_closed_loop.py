"""The closed loop: a campaign learns a policy, then judges it on recovery in a held-out virtual trial."""

from __future__ import annotations

import dataclasses
import json
import shutil
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from high_layer.policy_io import load_policy
from high_layer.spec import load_camdp
from sims.campaign.closed_loop import BASELINE_LABELS, check_held_out, seed_streams, trial_config
from sims.campaign.config import CampaignConfig, CampaignError
from sims.campaign.episode import cohort_patient
from sims.campaign.runner import run_campaign
from sims.cli.main import main
from sims.designs import DESIGNS
from sims.episode.setup import default_spec_path
from sims.exploration import EXPLORATION_SEED
from sims.runtime.files import sha256_file
from sims.trial.config import COHORT_SEED_OFFSET
from sims.trial.runner import trial_cohort

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore:.*(multi-threaded|fork).*:DeprecationWarning"),
]

BASELINES = set(BASELINE_LABELS.values())


def tiny(**kw: Any) -> CampaignConfig:
    """Exploration on the model simulator of the shipped spec (fast); a two-patient trial of short blocks."""
    base: dict[str, Any] = dict(
        episodes=6, blocks=4, block_duration=2.0, eval_patients=2, etas=(0.0, 0.1), eta_learned=0.0,
        simulator="model", evaluate=("episodes", "trial"), trial_patients=2, trial_sessions=1, trial_blocks=2,
        record=False, abstraction="nihss",
    )  # fmt: skip
    return CampaignConfig(**(base | kw))


def _run(cfg: CampaignConfig, out: Path, executor: Any = None, **kw: Any) -> Any:
    """Without figures (test_campaign.py draws them once); the numbers are the same either way."""
    kw.setdefault("plots", False)
    if executor is not None:
        return run_campaign(cfg, out, executor, progress=False, compare=False, **kw)
    with ThreadPoolExecutor(2) as ex:
        return run_campaign(cfg, out, ex, progress=False, compare=False, **kw)


@pytest.fixture(scope="module")
def closed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    out = tmp_path_factory.mktemp("closed") / "c"
    return out, _run(tiny(), out)


def _trial_endpoints(report: dict[str, Any]) -> dict[str, Any]:
    """The campaign's view of its trial without the run's timings."""
    t = report["trial"]
    return {"policies": t["policies"], "comparisons": t["comparisons"]}


# -- the stage ------------------------------------------------------------------------------------
def test_campaign_judges_its_learned_policy_in_a_held_out_trial(closed):
    out, res = closed
    assert not res.failed and not list(out.rglob("*.png"))  # run without figures: none drawn
    report = json.loads((out / "campaign.json").read_text())
    assert report["plots"] == [] and json.loads((out / "estimate" / "report.json").read_text())["plots"] == []
    trial = report["trial"]
    assert trial == res.trial and set(report["comparisons"]) >= {"always_transparent"}  # episodes judged too
    assert set(trial["policies"]) == {"learned"} | BASELINES
    assert set(trial["comparisons"]) == BASELINES
    full = json.loads((out / "trial" / "trial.json").read_text())
    learned_name = trial["policies"]["learned"]["name"]
    assert full["config"]["policies"][0] == learned_name == "learned"
    by_b = {c["b"]: c for c in full["comparisons"] if c["a"] == learned_name}
    for label, c in trial["comparisons"].items():
        ref = by_b[trial["policies"][label]["name"]]
        assert (c["difference"], c["ci"], c["p_value"], c["n_for_80_power"]) == (
            ref["diff"], ref["ci"], ref["p_value"], ref["n_for_80_power"])  # fmt: skip
        assert c["n"] == 2 and c["verdict"] in ("beats", "loses", "inconclusive")
        if c["ci"][0] is not None:
            assert c["ci"][0] <= c["difference"] <= c["ci"][1]
    # the trial ran the learned policy itself: the file holds the solve at eta_learned
    pol = load_policy(out / "trial" / "learned_policy.json", load_camdp(DESIGNS["nihss"].spec_path))
    assert np.array_equal(pol.pi0, report["learned"]["pi0"]) and np.array_equal(pol.pi1, report["learned"]["pi1"])
    played = full["policies"]["learned"]["describe"]
    assert (played["pi0"], played["pi1"]) == (report["learned"]["pi0"], report["learned"]["pi1"])
    assert full["policies"][learned_name]["dose"]["practice_blocks"]["mean"] > 0
    # digests of the trial in the campaign's manifest
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["trial"]["finished"] is True
    assert manifest["trial"]["policy_sha256"] == sha256_file(out / "trial" / "learned_policy.json")
    assert manifest["trial"]["trial_json_sha256"] == sha256_file(out / "trial" / "trial.json")
    summary = (out / "summary.md").read_text()
    assert "held-out virtual trial (closed loop)" in summary
    assert "| baseline | learned - baseline [95 % paired t CI] |" in summary
    assert "patients for 80 % power" in summary and "| always_assist_as_needed |" in summary


def test_trial_only_campaign_skips_the_episode_evaluation(closed, tmp_path):
    res = _run(tiny(evaluate=("trial",)), tmp_path / "t")
    report = json.loads((tmp_path / "t" / "campaign.json").read_text())
    assert "comparisons" not in report and report["plots"] == [] and not list(tmp_path.glob("t/results/eval"))
    # the same exploration learns the same policy, so the same trial comes out
    first = json.loads((closed[0] / "campaign.json").read_text())
    assert report["learned"] == first["learned"] and _trial_endpoints(report) == _trial_endpoints(first)
    assert not res.failed and "over the trial cohort" in (tmp_path / "t" / "summary.md").read_text()


# -- resume -----------------------------------------------------------------------------------------
def _interrupt(payload: Any) -> dict[str, Any]:
    raise KeyboardInterrupt


class _InterruptedExecutor(ThreadPoolExecutor):
    """One worker thread; the trial's course ``after + 1`` (and every later one) is a Ctrl-C in the worker."""

    def __init__(self, after: int) -> None:
        super().__init__(1)
        self.left = after

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        if getattr(fn, "__name__", "") == "run_course":
            self.left -= 1
            fn = _interrupt if self.left < 0 else fn
        return super().submit(fn, *args, **kwargs)


def test_interrupted_trial_resumes_with_the_finished_courses(closed, tmp_path):
    cfg = tiny(evaluate=("trial",))
    out = tmp_path / "r"
    with _InterruptedExecutor(after=5) as ex, pytest.raises(KeyboardInterrupt):
        _run(cfg, out, ex)
    finished = sorted((out / "trial" / "results").rglob("*.json"))
    assert len(finished) == 5 and not (out / "trial" / "trial.json").exists()
    stamps = {p: p.stat().st_mtime_ns for p in finished}
    assert not (out / "campaign.lock").exists()
    with pytest.raises(CampaignError, match="--resume"):
        _run(cfg, out)
    res = _run(cfg, out, resume=True)
    courses = [o for o in res.outcomes if o.key.startswith("course/")]
    assert len(courses) == 12 and sum(o.status == "skipped" for o in courses) == len(finished)
    assert all(p.stat().st_mtime_ns == t for p, t in stamps.items())  # finished courses were not redone
    report = json.loads((out / "campaign.json").read_text())
    assert _trial_endpoints(report) == _trial_endpoints(json.loads((closed[0] / "campaign.json").read_text()))


def test_resume_recomputes_a_changed_course_and_refuses_another_learned_policy(closed, tmp_path):
    out = tmp_path / "c"
    shutil.copytree(closed[0], out)
    before = json.loads((out / "campaign.json").read_text())
    course = sorted((out / "trial" / "results" / "course").rglob("*.json"))[3]
    course.write_text(course.read_text().replace('"endpoint": ', '"endpoint": 1000.0, "was": ', 1))
    events: list[str] = []
    res = _run(tiny(), out, resume=True, on_event=events.append)
    assert [o.key for o in res.outcomes if o.status == "ok"] == [
        str(course.relative_to(out / "trial" / "results").with_suffix(""))
    ]
    assert any("does not match its digest" in e for e in events)
    assert _trial_endpoints(json.loads((out / "campaign.json").read_text())) == _trial_endpoints(before)
    # a trial that started with another policy is not continued with this one
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["trial"]["policy_sha256"] = "0" * 64
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(CampaignError, match="learns another policy than the one its trial started with"):
        _run(tiny(), out, resume=True)
    shutil.rmtree(out / "trial")  # as the message says: the trial runs again, the rest resumes
    res = _run(tiny(), out, resume=True)
    assert sum(o.status == "ok" for o in res.outcomes) == 12 and not res.failed
    assert _trial_endpoints(json.loads((out / "campaign.json").read_text())) == _trial_endpoints(before)
    with pytest.raises(CampaignError, match="differs in trial_patients"):
        _run(tiny(trial_patients=3), out, resume=True)


# -- held-out seeds ---------------------------------------------------------------------------------
def test_trial_cohort_is_held_out_from_exploration_and_estimation():
    cfg = tiny(seed=4, episodes=20)
    streams = seed_streams(cfg)
    assert streams == {"exploration": 4, "evaluation": 4 + 1_000_003, "trial": 4 + COHORT_SEED_OFFSET}
    tcfg = trial_config(cfg, Path(default_spec_path()))
    assert tcfg.cohort_seed == streams["trial"] and tcfg.seed == cfg.seed
    explored = [cohort_patient(k, seed=cfg.seed, presets=cfg.presets, spread=cfg.spread) for k in range(20)]
    held_out = [p for p, _ in trial_cohort(dataclasses.replace(tcfg, patients=20))]
    strengths = {tuple(np.round(p.strength, 12)) for p in explored}
    assert not strengths & {tuple(np.round(p.strength, 12)) for p in held_out}
    # the first entropy word differs, so no seed sequence of the trial is one of the campaign's
    pools = {tuple(np.random.SeedSequence([root, k]).pool) for root in (4, 4 + 1_000_003) for k in range(20)}
    assert not pools & {tuple(np.random.SeedSequence([streams["trial"], k]).pool) for k in range(20)}
    check_held_out(cfg)
    check_held_out(tiny(trial_seed=777))


@pytest.mark.parametrize(
    ("kw", "what"),
    [
        (dict(seed=COHORT_SEED_OFFSET, trial_seed=0), "this campaign's exploration"),
        (dict(seed=COHORT_SEED_OFFSET - 1_000_003, trial_seed=0), "this campaign's evaluation"),
        (dict(trial_seed=EXPLORATION_SEED - COHORT_SEED_OFFSET), "shipped clinical estimate's exploration"),
        (dict(trial_seed=EXPLORATION_SEED + 4 - COHORT_SEED_OFFSET), "shipped clinical estimate's warm"),
    ],
)
def test_a_trial_seed_that_is_not_held_out_is_refused_before_anything_is_written(tmp_path, kw, what):
    with pytest.raises(CampaignError, match=what) as err:
        _run(tiny(**kw), tmp_path / "x")
    assert len(str(err.value).splitlines()) == 1 and "--trial-seed" in str(err.value)
    assert not (tmp_path / "x").exists()
    _run(tiny(evaluate=("episodes",), episodes=2, eval_patients=2, **kw), tmp_path / "y")  # no trial: no check


# -- bad options --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(evaluate=()), "evaluate: expected one or more of episodes, trial"),
        (dict(evaluate="trial"), "evaluate: expected one or more"),
        (dict(evaluate=("trial", "trail")), "evaluate: unknown 'trail'"),
        (dict(evaluate=("trial", "trial")), "evaluate: a value given twice"),
        (dict(abstraction="fugl-meyer"), "abstraction must be one of nihss, clinical"),
        (dict(trial_patients=1), "trial_patients: expected an integer >= 2"),
        (dict(trial_sessions=0), "trial_sessions: expected a positive integer"),
        (dict(trial_blocks=True), "trial_blocks: expected a positive integer"),
        (dict(trial_seed=-1), "trial_seed: expected a non-negative integer"),
    ],
)
def test_bad_closed_loop_options_are_one_line(kw, match):
    with pytest.raises(CampaignError, match=match) as err:
        tiny(**kw)
    assert len(str(err.value).splitlines()) == 1


def test_evaluate_order_is_canonical():
    assert tiny(evaluate=("trial", "episodes")).evaluate == ("episodes", "trial")


def test_bad_trial_batch_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(CampaignError, match="trial_batch: expected a positive integer, got 0"):
        _run(tiny(), tmp_path / "x", trial_batch=0)
    assert not (tmp_path / "x").exists()


def test_cli_closed_loop_and_its_errors(tmp_path, capsys):
    out = tmp_path / "cli"
    argv = ["campaign", "--episodes", "4", "--blocks", "4", "--block-duration", "4", "--simulator", "model",
            "--evaluate", "trial", "--trial-patients", "2", "--trial-sessions", "1", "--trial-blocks", "1",
            "--trial-batch", "4", "--trial-seed", "777", "--out", str(out), "--no-progress", "--no-compare",
            "--no-record", "--no-plots"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "held-out virtual trial (closed loop)" in text and "| always_transparent |" in text
    trial = json.loads((out / "campaign.json").read_text())["trial"]
    assert trial["config"]["seed"] == 777 and trial["seed_streams"]["trial"] == 777 + COHORT_SEED_OFFSET
    assert json.loads((out / "trial" / "manifest.json").read_text())["batch"] == 4
    assert main([*argv, "--resume"]) == 0
    capsys.readouterr()
    assert main([*argv, "--resume", "--trial-batch", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "resume with --trial-batch 4" in err, err
    for bad, needle in (
        (["--evaluate", "trail"], "--evaluate: invalid choice: 'trail'"),
        (["--trial-patients", "1"], "--trial-patients: expected an integer >= 2"),
        (["--trial-batch", "0"], "--trial-batch: expected a positive integer"),
        (["--abstraction", "x"], "--abstraction: invalid choice"),
    ):
        code = main([*argv[:-1], *bad, "--out", str(tmp_path / "bad")])
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "bad").exists()


def test_campaign_learns_in_the_clinical_abstraction(tmp_path):
    res = _run(tiny(abstraction="clinical", evaluate=("trial",)), tmp_path / "k")
    report = json.loads((tmp_path / "k" / "campaign.json").read_text())
    assert not res.failed and report["config"]["abstraction"] == "clinical"
    assert tuple(report["labels"]["A0"]) == ("active", "rest") and len(report["learned"]["pi0"]) == 3  # S0
    full = json.loads((tmp_path / "k" / "trial" / "trial.json").read_text())
    played = full["policies"]["learned"]["describe"]
    assert played["policy"] == "clinical-decentralized" and played["abstraction"].endswith("ClinicalAbstraction")
    assert "rest" in full["policies"]["random"]["actions"]  # the clinical spec's random policy rests too
    assert "abstraction `clinical`" in (tmp_path / "k" / "summary.md").read_text()


# -- the real simulator ---------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("abstraction", ["nihss", "clinical"])
def test_mujoco_campaign_closed_loop(tmp_path, abstraction):
    cfg = tiny(simulator="mujoco", episodes=3, blocks=2, block_duration=4.0, evaluate=("episodes", "trial"),
               trial_blocks=1, abstraction=abstraction)  # fmt: skip
    res = _run(cfg, tmp_path / "m")
    assert not res.failed and len(res.transitions) == 6
    report = json.loads((tmp_path / "m" / "campaign.json").read_text())
    trial = report["trial"]
    assert set(trial["comparisons"]) == BASELINES and trial["run"]["courses_ok"] == 12
    assert sum(trial["policies"]["learned"]["actions"].values()) == pytest.approx(1.0)
    assert set(report["comparisons"]) == {"always_assist_as_needed", "always_transparent", "random_switching"}
