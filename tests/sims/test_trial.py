"""Virtual trials: configuration, policies, statistics, courses (paired, reproducible), the report,
the recording, engines (local pool and a loopback Dask cluster), resume after a kill, the CLI."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats

from high_layer.spec import load_camdp
from sims.cli.main import main
from sims.designs import DESIGNS
from sims.episode.decisions import REST, Practice
from sims.episode.setup import default_policy_path, default_spec_path
from sims.trial import TrialConfig, TrialError, run_trial
from sims.trial.course import CourseTask, course_seed, run_course
from sims.trial.policies import (
    ClinicianHeuristic,
    LastBlock,
    NoTherapy,
    Observation,
    ProbeView,
    SchedulePolicy,
    parse_policy,
    policy_key,
)
from sims.trial.recording import read_trial_recording
from sims.trial.results import CourseResult
from sims.trial.runner import course_key, make_tasks, trial_cohort
from sims.trial.stats import interval, paired_difference, paired_sample_size

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore:.*(multi-threaded|fork).*:DeprecationWarning"),
]

#: Keys of a course result that measure the machine, not the simulation.
TIMING_KEYS = ("timing", "seconds", "cpu_seconds")


def tiny(**kw: Any) -> TrialConfig:
    """Two patients, one short session of two short blocks."""
    base: dict[str, Any] = dict(patients=2, sessions=1, blocks=2, block_duration=2.0, rest_between_blocks=5.0,
                                policies=("heuristic", "none"))  # fmt: skip
    return TrialConfig(**(base | kw))


def strip(course: CourseResult | dict[str, Any]) -> dict[str, Any]:
    data = course.to_json() if isinstance(course, CourseResult) else course
    return {k: v for k, v in data.items() if k not in TIMING_KEYS}


@pytest.fixture(scope="module")
def spec():
    return load_camdp(default_spec_path())


# -- configuration and policies -------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (dict(patients=1), "TrialConfig.patients: expected an integer >= 2, got 1"),
        (dict(sessions=0), "sessions: expected a positive integer"),
        (dict(seed=1.5), "seed: expected a non-negative integer"),
        (dict(block_duration=5000.0), "block_duration: expected seconds > 0 and <= 3600"),
        (dict(session_practice=1e300), "session_practice: expected seconds > 0 and <= 86400"),
        (dict(hours_between_sessions=1e300), "hours_between_sessions: expected hours > 0 and <= 8760"),
        (dict(rest_between_blocks=1e300), "rest_between_blocks: expected seconds from 0 to 3600"),
        (dict(block_duration=-1.0), "block_duration: expected seconds > 0"),
        (dict(policies=()), "at least one policy"),
        (dict(policies=("none", "none")), "none given more than once"),
        (dict(policies="none"), "one string"),
        (dict(rest_between_blocks=math.nan), "rest_between_blocks"),
    ],
)
def test_config_rejects_bad_values_with_a_named_message(kw, match):
    with pytest.raises(TrialError, match=match):
        tiny(**kw)


def test_config_block_represents_a_share_of_the_session():
    cfg = TrialConfig(blocks=8, session_practice=2048.0)
    assert cfg.represents == 256.0 and cfg.cohort_seed != cfg.seed
    assert cfg.as_dict()["policies"] == list(cfg.policies)


def test_parse_policy_names(spec, tmp_path):
    assert isinstance(parse_policy("none", spec), NoTherapy) and not parse_policy("none", spec).practises
    assert isinstance(parse_policy("heuristic", spec), ClinicianHeuristic)
    fixed = parse_policy("fixed:assist_as_needed,active", spec)
    assert isinstance(fixed, SchedulePolicy)
    obs = Observation(0, 0, (0, 2, 0), ProbeView(40.0, 2, 0.6), None, 0.0)
    assert fixed.decide(obs, np.random.default_rng(0)) == Practice("assist_as_needed", "active")
    camdp = parse_policy(str(default_policy_path()), spec)
    assert isinstance(camdp, SchedulePolicy) and camdp.describe()["schedule"] == "policy"
    with pytest.raises(TrialError, match="unknown controller 'hover'"):
        parse_policy("fixed:hover,active", spec)
    with pytest.raises(TrialError, match="expected fixed:CONTROLLER,STRATEGY"):
        parse_policy("fixed:assist_as_needed", spec)
    with pytest.raises(TrialError, match="no such policy file"):
        parse_policy(str(tmp_path / "missing.json"), spec)
    with pytest.raises(TrialError, match="unknown; expected none, heuristic"):
        parse_policy("clever", spec)
    assert policy_key("fixed:assist_as_needed,active") == "fixed-assist_as_needed-active"
    assert policy_key("a/b.json") != policy_key("c/b.json") and "/" not in policy_key("a/b.json")


def _obs(nihss: int, last: LastBlock | None = None, fatigue: float = 0.0) -> Observation:
    return Observation(0, 1, (0, 2, 0), ProbeView(40.0, nihss, 0.5), last, fatigue)


def test_heuristic_rules():
    h, rng = ClinicianHeuristic(), np.random.default_rng(0)
    # 3. start from the probe: no movement -> robot completes the movement, impaired -> AAN, able -> harder
    assert h.decide(_obs(4), rng) == Practice("passive_tracking", "active")
    assert h.decide(_obs(3), rng) == Practice("assist_as_needed", "active")
    assert h.decide(_obs(1), rng) == Practice("transparent", "active")
    assert h.decide(_obs(0), rng) == Practice("resistive", "active")
    # 1. rest when tiring
    assert h.decide(_obs(2, fatigue=0.25), rng) is REST
    # 4. challenge point: too easy -> less help; too hard or a safety stop -> more help
    easy = LastBlock("assist_as_needed", "active", "ok", 0.05)
    hard = LastBlock("transparent", "active", "ok", 0.4)
    stop = LastBlock("transparent", "active", "safety_stop", 0.05)
    assert h.decide(_obs(2, easy), rng) == Practice("transparent", "active")
    assert h.decide(_obs(2, hard), rng) == Practice("assist_as_needed", "active")
    assert h.decide(_obs(2, stop), rng) == Practice("assist_as_needed", "active")
    # a patient who can move never gets passive guidance; resistive only for a small deficit
    aan_hard = LastBlock("assist_as_needed", "active", "ok", 0.5)
    assert h.decide(_obs(2, aan_hard), rng) == Practice("assist_as_needed", "active")
    assert h.decide(_obs(2, LastBlock("transparent", "active", "ok", 0.05)), rng) == Practice("transparent", "active")
    assert h.decide(_obs(1, LastBlock("transparent", "active", "ok", 0.05)), rng) == Practice("resistive", "active")
    # never passive-only: the strategy is always active
    for nihss in range(5):
        act = h.decide(_obs(nihss), rng)
        assert isinstance(act, Practice) and act.strategy == "active"


# -- statistics ------------------------------------------------------------------------------------
def test_interval_matches_scipy_and_handles_missing():
    x = [1.0, 2.5, None, 4.0, 3.5, math.nan, 2.2]
    iv = interval(x)
    clean = [1.0, 2.5, 4.0, 3.5, 2.2]
    lo, hi = stats.t.interval(0.95, len(clean) - 1, loc=np.mean(clean), scale=stats.sem(clean))
    assert (iv.lo, iv.hi) == pytest.approx((lo, hi)) and iv.n == 5
    assert math.isnan(interval([1.0]).lo) and interval([]).n == 0


def test_sample_size_for_80_percent_power():
    # standard paired-t answers (two-sided alpha 0.05, power 0.8): d = 0.5 -> 34, d = 1 -> 10, d = 0.2 -> 199
    assert paired_sample_size(0.5, 1.0) == 34
    assert paired_sample_size(-1.0, 1.0) == 10
    assert paired_sample_size(0.2, 1.0) == 199
    assert paired_sample_size(0.0, 1.0) is None
    n = paired_sample_size(0.5, 1.0)
    assert n is not None
    for m, above in ((n, True), (n - 1, False)):
        crit = stats.t.ppf(0.975, m - 1)
        power = stats.nct.sf(crit, m - 1, 0.5 * np.sqrt(m)) + stats.nct.cdf(-crit, m - 1, 0.5 * np.sqrt(m))
        assert (power >= 0.8) == above


def test_paired_difference_uses_pairs_only():
    rng = np.random.default_rng(1)
    a = rng.normal(5, 2, 12)
    b = a - 0.8 + rng.normal(0, 0.3, 12)
    a_l, b_l = list(a), list(b)
    b_l[3] = None
    d = paired_difference("a", a_l, "b", b_l)
    diffs = np.delete(a - b, 3)
    assert d.diff.n == 11 and d.diff.mean == pytest.approx(diffs.mean())
    assert d.p_value == pytest.approx(stats.ttest_rel(np.delete(a, 3), np.delete(b, 3)).pvalue)
    assert d.diff.lo < d.diff.mean < d.diff.hi and d.bootstrap_ci[0] < d.diff.mean < d.bootstrap_ci[1]
    assert d.n_for_80_power == paired_sample_size(d.diff.mean, d.diff.sd)
    with pytest.raises(ValueError, match="a has 12 patients, b 11"):
        paired_difference("a", a_l, "b", b_l[:-1])


# -- courses ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def courses():
    """Patient 1 of a tiny cohort (two sessions) under three policies."""
    cfg = tiny(sessions=2, policies=("fixed:assist_as_needed,active", "fixed:assist_as_needed,passive", "none"),
               spec=str(DESIGNS["nihss"].spec_path))  # fmt: skip
    tasks = {t.payload.policy_name: t for t in make_tasks(cfg) if t.payload.index == 1}
    return cfg, tasks, {name: t.fn(t.payload) for name, t in tasks.items()}


def test_course_is_reproducible_bit_for_bit(courses):
    cfg, tasks, done = courses
    name = "fixed:assist_as_needed,active"
    again = run_course(tasks[name].payload)
    assert strip(again) == strip(done[name])


def test_every_policy_meets_the_same_patient_with_the_same_seeds(courses):
    cfg, tasks, done = courses
    patients = {t.payload.patient for t in tasks.values()}
    recoveries = {t.payload.recovery for t in tasks.values()}
    assert len(patients) == 1 and len(recoveries) == 1  # same body, impairment and recovery parameters
    baselines = [c.baseline for c in done.values()]
    assert all(b == baselines[0] for b in baselines)  # the baseline probe is the same probe
    assert trial_cohort(cfg)[1] == trial_cohort(tiny(patients=5))[1]  # patient k does not depend on the size
    assert course_seed(cfg, 1, 0, 1, 0) != course_seed(cfg, 1, 0, 0, 0)


def test_none_shows_only_spontaneous_change(courses):
    """No therapy: no blocks, no dose, the recovery state never moves; the endpoint is probe noise."""
    cfg, tasks, done = courses
    c = done["none"]
    patient = tasks["none"].payload.patient
    assert c.blocks == () and c.totals.counts.practice_blocks == 0 and c.totals.counts.active_repetitions == 0
    assert c.totals.final_recovered == (0.0, 0.0)
    assert c.totals.final_strength == tuple(patient.strength)
    assert all(s.strength == tuple(patient.strength) for s in c.sessions)
    # the change is exactly the measurement noise of two probes of the unchanged patient
    from low_layer.probe import run_probe

    post = run_probe(patient, None, course_seed(cfg, 1, cfg.sessions, 0, 4)).fm_proxy
    assert c.post.fm_proxy == post
    assert c.endpoint == pytest.approx(post - c.baseline.fm_proxy)
    assert abs(c.endpoint) < 2.0  # a few tenths of a point: probe-to-probe variability


def test_active_practice_carries_recovery_across_blocks_and_sessions(courses):
    cfg, tasks, done = courses
    active, passive = done["fixed:assist_as_needed,active"], done["fixed:assist_as_needed,passive"]
    by_session = [[b.recovered for b in active.blocks if b.session == s] for s in range(cfg.sessions)]
    for rec in by_session:  # every active block adds to the recovered fraction
        assert rec[0] > 0 and all(r1 > r0 for r0, r1 in zip(rec[:-1], rec[1:], strict=False))
    s0, s1 = active.sessions
    assert s0.recovered and np.mean(s0.recovered) == pytest.approx(by_session[0][-1])
    # the second session starts from what the first kept: after its first block it is past the first
    # session's first block (retention), though part of the first session's gain was lost overnight
    first_block_s2 = [b for b in active.blocks if b.session == 1][0]
    assert first_block_s2.recovered > by_session[0][0]
    assert all(x > y for x, y in zip(s1.strength, tasks["none"].payload.patient.strength, strict=True))
    # a limp arm moved by the robot is not practice
    assert passive.totals.counts.active_repetitions == 0 and passive.totals.final_recovered == (0.0, 0.0)
    # fatigue fully recovered between sessions: the second session's first block starts fresh
    assert first_block_s2.fatigue_before < 1e-6
    # supported rests between blocks
    assert all(b.fatigue_before <= 1.0 for b in active.blocks)
    assert sum(1 for b in active.blocks if b.action == "practice") == cfg.sessions * cfg.blocks


# -- the whole trial: report, recording, engines, resume, CLI ---------------------------------------
REQUIRED = {"endpoint", "policies", "comparisons", "sample_size", "config", "assessments", "run"}
POLICY_KEYS = {"endpoint", "per_patient", "dose", "fatigue", "safety_stops", "curve"}


def check_report(out: Path, cfg: TrialConfig) -> dict[str, Any]:
    report = json.loads((out / "trial.json").read_text())
    assert set(report) >= REQUIRED and report["endpoint"] == "fm_proxy_change"
    assert list(report["policies"]) == list(cfg.policies)
    for p in report["policies"].values():
        assert set(p) >= POLICY_KEYS
        assert set(p["endpoint"]) >= {"mean", "ci"} and len(p["endpoint"]["ci"]) == 2
        assert len(p["per_patient"]) == cfg.patients
        assert set(p["dose"]) >= {"active_repetitions", "active_minutes"}
        assert len(p["curve"]) == cfg.sessions + 1 and p["curve"][0]["mean"] == 0.0
        vals = [pp["endpoint"] for pp in p["per_patient"]]
        assert p["endpoint"]["mean"] == pytest.approx(np.mean(vals))
    n = len(cfg.policies)
    assert len(report["comparisons"]) == n * (n - 1) // 2
    for c in report["comparisons"]:
        assert {"a", "b", "diff", "ci", "n_for_80_power", "bootstrap_ci", "p_value"} <= set(c)
        a = [pp["endpoint"] for pp in report["policies"][c["a"]]["per_patient"]]
        b = [pp["endpoint"] for pp in report["policies"][c["b"]]["per_patient"]]
        assert c["diff"] == pytest.approx(np.mean(np.subtract(a, b)))
    summary = (out / "summary.md").read_text()
    assert "# Virtual trial summary" in summary and "Paired differences" in summary
    return report


def test_run_trial_report_plots_and_recording(tmp_path):
    cfg = tiny(policies=("heuristic", "fixed:transparent,active", "none"))
    res = run_trial(cfg, tmp_path, progress=False)
    assert not res.failed and len(res.outcomes) == cfg.patients * 3
    report = check_report(tmp_path, cfg)
    for fig in ("recovery_curves.png", "trajectories.png", "gain_vs_dose.png", "comparisons.png"):
        assert (tmp_path / fig).stat().st_size > 10_000, fig
    # the recording reads back: every probe of every course, with the values of the results
    back = read_trial_recording(tmp_path / "trial.rrd")
    assert len(back) == 3 * cfg.patients * (2 * cfg.sessions + 1)
    for name in cfg.policies:
        for k, course in enumerate(res.courses[name]):
            assert course is not None
            got = back[(back.policy == policy_key(name)) & (back.patient == k)].fm_proxy.tolist()
            want = [x for s in course.sessions for x in (s.probe_start.fm_proxy, s.probe_end.fm_proxy)]
            assert got == want + [course.post.fm_proxy]
    assert report["policies"]["none"]["dose"]["active_repetitions"]["mean"] == 0.0
    with pytest.raises(TrialError, match="--resume"):
        run_trial(cfg, tmp_path, progress=False)
    with pytest.raises(TrialError, match="differs in blocks"):
        run_trial(tiny(blocks=3, policies=cfg.policies), tmp_path, resume=True, progress=False)
    with pytest.raises(OSError, match="cannot read the trial recording"):
        read_trial_recording(tmp_path / "summary.md")


def test_failed_course_is_reported_and_the_others_kept(tmp_path):
    def flaky(task: CourseTask) -> CourseResult:
        if task.policy_name == "heuristic" and task.index == 0:
            raise RuntimeError("worker lost")
        return run_course(task)

    cfg = tiny(retries=0)
    res = run_trial(cfg, tmp_path, progress=False, record=False, plots=False, course_fn=flaky)
    assert [o.key for o in res.failed] == [course_key("heuristic", 0)]
    report = json.loads((tmp_path / "trial.json").read_text())
    assert report["policies"]["heuristic"]["per_patient"][0] is None
    assert report["policies"]["heuristic"]["endpoint"]["n"] == 1
    assert report["comparisons"][0]["n"] == 1 and report["run"]["failed"][0]["error"].endswith("worker lost")


def _results(out: Path, cfg: TrialConfig) -> dict[str, dict[str, Any]]:
    from sims.runtime.store import ResultStore

    store = ResultStore(out)
    return {course_key(n, k): strip(store.load(course_key(n, k))) for n in cfg.policies for k in range(cfg.patients)}


def test_local_pool_and_dask_cluster_give_identical_trials(dask_cluster, tmp_path):
    import multiprocessing

    cfg = tiny(policies=("random", "heuristic"))
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        a = run_trial(cfg, tmp_path / "local", ex, progress=False, record=False, plots=False)
    with dask_cluster.get_executor(pure=False) as ex:
        b = run_trial(cfg, tmp_path / "dask", ex, progress=False, record=False, plots=False)
    assert not a.failed and not b.failed
    assert _results(tmp_path / "local", cfg) == _results(tmp_path / "dask", cfg)
    ra, rb = (json.loads((p / "trial.json").read_text()) for p in (tmp_path / "local", tmp_path / "dask"))
    assert ra["policies"] == rb["policies"] and ra["comparisons"] == rb["comparisons"]


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX process groups")
def test_cli_resumes_after_a_kill(tmp_path, capsys):
    out = tmp_path / "killed"
    args = ["trial", "--patients", "3", "--sessions", "1", "--blocks", "1", "--block-duration", "4",
            "--policies", "fixed:assist_as_needed,active", "none", "--out", str(out), "--workers", "1",
            "--rest", "0", "--no-progress", "--no-plots"]  # fmt: skip
    env = os.environ | {"MUJOCO_GL": "egl", "PYTHONWARNINGS": "ignore"}
    log = open(tmp_path / "killed.log", "wb")  # noqa: SIM115 (closed below)
    proc = subprocess.Popen([sys.executable, "-m", "sims.cli.main", *args], stdout=log, stderr=log,
                            start_new_session=True, env=env)  # fmt: skip
    results = out / "results" / "course"
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and len(list(results.glob("*/*.json"))) < 2:
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        log.close()
    written = list(results.glob("*/*.json"))
    assert 2 <= len(written) < 6, (tmp_path / "killed.log").read_text(errors="replace")[-2000:]
    # A result is finished once the manifest lists it (its digest is written right after the file): a
    # kill between the two leaves a result the resume must redo, so only the listed ones must stay.
    listed = json.loads((out / "manifest.json").read_text()).get("tasks", {})
    before = {
        p: p.stat().st_mtime_ns
        for p in written
        if listed.get(p.relative_to(out / "results").with_suffix("").as_posix(), {}).get("status") == "ok"
    }
    assert len(before) >= len(written) - 1  # at most the one being recorded at the kill
    assert not (out / "trial.json").exists()
    assert main(args) == 2 and "--resume" in capsys.readouterr().err
    assert main([*args, "--resume"]) == 0
    assert "# Virtual trial summary" in capsys.readouterr().out
    assert all(p.stat().st_mtime_ns == t for p, t in before.items())  # finished courses were not redone
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["finished"] is True and len(manifest["tasks"]) == 6
    cfg = TrialConfig(patients=3, sessions=1, blocks=1, block_duration=4.0, rest_between_blocks=0.0,
                      policies=("fixed:assist_as_needed,active", "none"))  # fmt: skip
    check_report(out, cfg)
    # the resumed trial equals an uninterrupted one
    with ThreadPoolExecutor(2) as ex:
        run_trial(cfg, tmp_path / "clean", ex, progress=False, record=False, plots=False)
    assert _results(out, cfg) == _results(tmp_path / "clean", cfg)


def test_cli_bad_policy_is_one_line(tmp_path, capsys):
    code = main(["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--policies", "clever",
                 "--out", str(tmp_path / "x"), "--no-progress"])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert err.startswith("camdp trial: error: --policies 'clever': unknown")
    assert not (tmp_path / "x").exists()


def test_cli_trial_options_follow_the_same_rules_as_every_command(tmp_path, capsys):
    base = ["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--policies", "none", "--no-progress"]
    out = ["--out", str(tmp_path / "x")]
    for extra, needle in (
        (["--block-duration", "1e-300"], "--block-duration: expected seconds from 4 to 3600, got 1e-300"),
        (["--block-duration", "3.999"], "--block-duration: expected seconds from 4 to 3600, got 3.999"),
        (["--block-duration", "5000"], "--block-duration: expected seconds from 4 to 3600, got 5000"),
        (["--session-practice", "1e300"], "--session-practice: expected seconds > 0 and <= 86400, got 1e300"),
        (["--hours-between", "1e300"], "--hours-between: expected hours > 0 and <= 8760, got 1e300"),
        (["--rest", "1e300"], "--rest: expected seconds from 0 to 3600, got 1e300"),
        (["--scheduler", ""], "--scheduler: expected an address like tcp://127.0.0.1:8786"),
        (["--patients", "1"], "--patients: expected an integer >= 2, got 1"),
        (["--seed", "1.5"], "--seed: expected an integer, got '1.5'"),
    ):
        assert main([*base, *out, *extra]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and needle in err and "campaign" not in err and "TrialConfig" not in err, err
    assert main([*base, "--out", ""]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out: expected a directory name" in err
    assert not (tmp_path / "x").exists()


def test_cli_fixed_in_the_other_order_is_refused_with_a_hint(tmp_path, capsys):
    code = main(["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--policies",
                 "fixed:active,transparent",
                 "--out", str(tmp_path / "x"), "--no-progress"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "the order is fixed:CONTROLLER,STRATEGY: fixed:transparent,active" in err and not (tmp_path / "x").exists()
