"""Campaigns: engines (local pool and a real Dask cluster on loopback), failures, resume, the report."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from high_layer import CaMDP, Labels, random_camdp, save_camdp
from sims.campaign.config import CampaignConfig, CampaignError
from sims.campaign.episode import EpisodeTask, cohort, episode_returns, simulate_episode
from sims.campaign.report import t_interval
from sims.campaign.runner import run_campaign
from sims.cli.main import main
from sims.runtime.store import ResultStore
from sims.runtime.tasks import Task, run_tasks

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore:.*(multi-threaded|fork).*:DeprecationWarning"),
]


def _mujoco_ready() -> bool:
    try:
        import low_layer
        from sims.episode.loop import default_spec_path
    except ImportError:
        return False
    return hasattr(low_layer, "run_block") and default_spec_path().exists()


MUJOCO = _mujoco_ready()


@pytest.fixture(scope="module")
def spec_path(tmp_path_factory):
    """A rehabilitation-shaped CaMDP (3 x 5 x 3 states, strategies x controllers) for the model simulator."""
    m = random_camdp((3, 5, 3, 2, 4), seed=7, gamma=0.9, concentration=0.5)
    labels = Labels(
        S0=("fresh", "tiring", "exhausted"),
        Ss=tuple(f"nihss {i}" for i in range(5)),
        S1=("low", "moderate", "high"),
        A0=("active", "passive"),
        A1=("transparent", "assist_as_needed", "passive_tracking", "resistive"),
    )
    path = tmp_path_factory.mktemp("spec") / "spec.json"
    save_camdp(CaMDP(m.P0, m.Ps, m.P1, m.R0, m.Rs, m.R1, gamma=0.9, labels=labels), path)
    return str(path)


def small_config(spec_path, **kw):
    base = dict(episodes=12, blocks=12, eval_patients=8, etas=(0.0, 0.1), eta_learned=0.0, simulator="model",
                spec=spec_path, abstraction="nihss")  # fmt: skip
    return CampaignConfig(**(base | kw))


def sim_config(**kw):
    """Real simulator, small episodes and short blocks."""
    base = dict(episodes=4, blocks=2, block_duration=1.0, eval_patients=2, etas=(0.0,), eta_learned=0.0,
                abstraction="nihss")  # fmt: skip
    return CampaignConfig(**(base | kw))


def test_cohort_is_seeded_and_independent_of_size():
    a = cohort(5, seed=3, presets=("mild", "severe"), spread=0.2)
    b = cohort(3, seed=3, presets=("mild", "severe"), spread=0.2)
    assert a[:3] == b and [p.name for p in a[:3]] == ["mild#0", "severe#1", "mild#2"]
    assert a[0] != cohort(1, seed=4, presets=("mild",), spread=0.2)[0]


def test_episode_returns_and_t_interval():
    t = pd.DataFrame({"a0": [0, 1, 1, 0], "a1": [2, 2, 2, 2], "r0": [1.0] * 4, "rs": [0.5] * 4, "r1": [2.0] * 4})
    r = episode_returns(t, 0.5, "product")
    assert r["return"] == pytest.approx(1 + 0.5 + 0.25 + 0.125) and r["a0_switches"] == 2 and r["a1_switches"] == 0
    assert episode_returns(t, 0.5, "sum")["mean_reward"] == pytest.approx(3.5)
    x = [1.0, 2.0, 4.0, 3.5, 2.2]
    m, lo, hi, n = t_interval(x)
    ref = stats.t.interval(0.95, len(x) - 1, loc=np.mean(x), scale=stats.sem(x))
    assert (lo, hi) == pytest.approx(ref) and n == 5 and m == pytest.approx(np.mean(x))


def test_end_to_end_model_campaign_report(spec_path, tmp_path):
    cfg = small_config(spec_path)
    with ThreadPoolExecutor(2) as ex:
        res = run_campaign(cfg, tmp_path, ex, progress=False)
    assert not res.failed and len(res.transitions) == 12 * 12
    report = json.loads((tmp_path / "campaign.json").read_text())
    assert set(report["comparisons"]) == {"always_assist_as_needed", "always_transparent", "random_switching"}
    for c in report["comparisons"].values():
        assert c["verdict"] in ("beats", "loses", "inconclusive") and c["n_pairs"] == 8
        lo, hi = c["difference_ci"]
        assert lo <= c["difference_mean"] <= hi
    assert [r["eta"] for r in report["tradeoff"]] == [0.0, 0.1]
    summary = (tmp_path / "summary.md").read_text()
    assert "| always_transparent |" in summary and "verdict" in summary and "Factorization" in summary
    for f in ("values.png", "tradeoff.png", "estimate/model.json", "estimate/report.json", "transitions.parquet"):
        assert (tmp_path / f).exists(), f
    # the known truth: on the model simulator the learned policy must not lose to random switching
    assert report["comparisons"]["random_switching"]["verdict"] == "beats"


def test_failure_reported_retried_and_others_kept(spec_path, tmp_path):
    calls: dict[str, int] = {}
    lock = threading.Lock()

    def flaky(task: EpisodeTask):
        key = f"{task.config.seed}/{task.config.episode}/{type(task.config.schedule).__name__}"
        with lock:
            calls[key] = calls.get(key, 0) + 1
            n = calls[key]
        if task.config.seed == 0 and task.config.episode == 1 and n == 1:
            raise RuntimeError("worker lost (transient)")
        if task.config.seed == 0 and task.config.episode == 2:
            raise RuntimeError("always fails")
        if task.config.seed == 0 and task.config.episode == 3:
            raise ValueError("bad config")  # deterministic: not retried
        return simulate_episode(task)

    events: list[str] = []
    with ThreadPoolExecutor(2) as ex:
        res = run_campaign(small_config(spec_path), tmp_path, ex, progress=False, plots=False, on_event=events.append,
                           episode_fn=flaky, compare=False)  # fmt: skip
    by_key = {o.key: o for o in res.outcomes}
    assert by_key["explore/0001"].status == "ok" and by_key["explore/0001"].attempts == 2
    assert by_key["explore/0002"].status == "failed" and by_key["explore/0002"].attempts == 2
    assert by_key["explore/0003"].status == "failed" and by_key["explore/0003"].attempts == 1
    assert {o.key for o in res.failed} == {"explore/0002", "explore/0003"}
    assert len(res.transitions) == 10 * 12  # the other ten episodes are kept
    assert any("explore/0001" in e and "retrying" in e for e in events)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["tasks"]["explore/0002"]["error"].endswith("always fails")
    assert "explore/0002" in (tmp_path / "summary.md").read_text()


def test_resume_skips_finished_episodes(spec_path, tmp_path):
    ran: list[str] = []

    def counting(task: EpisodeTask):
        ran.append(f"{task.config.seed}/{task.config.episode}")
        if stop.is_set() and task.config.episode >= 6 and task.config.seed == 0:
            raise KeyboardInterrupt  # the campaign is interrupted
        return simulate_episode(task)

    stop = threading.Event()
    stop.set()
    cfg = small_config(spec_path)
    with ThreadPoolExecutor(1) as ex, pytest.raises(KeyboardInterrupt):
        run_campaign(cfg, tmp_path, ex, progress=False, plots=False, episode_fn=counting, compare=False)
    done = sorted(p.name for p in (tmp_path / "results" / "explore").glob("*.json"))
    assert done == [f"{i:04d}.json" for i in range(6)]
    with pytest.raises(CampaignError, match="--resume"):
        run_campaign(cfg, tmp_path, ThreadPoolExecutor(1), progress=False, plots=False)
    with pytest.raises(CampaignError, match="differs in episodes"):
        run_campaign(small_config(spec_path, episodes=13), tmp_path, ThreadPoolExecutor(1), resume=True)
    stop.clear()
    ran.clear()
    with ThreadPoolExecutor(2) as ex:
        res = run_campaign(
            cfg, tmp_path, ex, resume=True, progress=False, plots=False, episode_fn=counting, compare=False
        )
    explored = sorted(int(k.split("/")[1]) for k in ran if k.startswith("0/"))
    assert explored == list(range(6, 12))  # finished episodes were not redone
    assert sum(o.status == "skipped" for o in res.outcomes) == 6 and not res.failed
    # a deleted result is redone, nothing else
    (tmp_path / "results" / "explore" / "0004.json").unlink()
    ran.clear()
    with ThreadPoolExecutor(1) as ex:
        run_campaign(cfg, tmp_path, ex, resume=True, progress=False, plots=False, episode_fn=counting, compare=False)
    assert ran == ["0/4"]


# -- engines ---------------------------------------------------------------------------------------


def _explore_tasks(cfg: CampaignConfig, spec) -> list[Task]:
    from sims.episode.loop import EpisodeConfig, RandomSchedule

    tasks = []
    for i, patient in enumerate(cohort(cfg.episodes, seed=cfg.seed, presets=cfg.presets, spread=cfg.spread)):
        ec = EpisodeConfig(blocks=cfg.blocks, seed=cfg.seed, patient=patient, block_duration=cfg.block_duration,
                           episode=i, schedule=RandomSchedule())  # fmt: skip
        tasks.append(Task(f"explore/{i:04d}", simulate_episode, EpisodeTask(ec, spec, None, cfg.simulator)))
    return tasks


def _transitions(store: ResultStore, tasks) -> pd.DataFrame:
    return pd.concat([pd.DataFrame(store.load(t.key)["transitions"]) for t in tasks], ignore_index=True)


def test_dask_cluster_and_local_pool_give_same_transitions(dask_cluster, spec_path, tmp_path):
    from high_layer import load_camdp
    from sims.episode.loop import default_spec_path

    cfg = sim_config(seed=5) if MUJOCO else small_config(spec_path, episodes=4, seed=5)
    spec = load_camdp(default_spec_path() if MUJOCO else spec_path)
    tasks = _explore_tasks(cfg, spec)
    local, remote = ResultStore(tmp_path / "local"), ResultStore(tmp_path / "dask")
    import multiprocessing

    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        assert all(o.status == "ok" for o in run_tasks(ex, tasks, local, progress=False))
    with dask_cluster.get_executor(pure=False) as ex:
        assert all(o.status == "ok" for o in run_tasks(ex, tasks, remote, progress=False))
    a, b = _transitions(local, tasks), _transitions(remote, tasks)
    assert len(a) == cfg.episodes * cfg.blocks
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_campaign_end_to_end_on_dask(dask_cluster, spec_path, tmp_path):
    cfg = sim_config(record=True) if MUJOCO else small_config(spec_path, episodes=6)
    with dask_cluster.get_executor(pure=False) as ex:
        res = run_campaign(cfg, tmp_path, ex, progress=False, plots=False, compare=False)
    assert not res.failed
    report = json.loads((tmp_path / "campaign.json").read_text())
    assert all(c["verdict"] in ("beats", "loses", "inconclusive") for c in report["comparisons"].values())
    if MUJOCO:  # one recording per episode, and they read back to exactly the estimated transitions
        from sims.recording.reader import load_transitions

        recordings = sorted((tmp_path / "recordings").glob("explore_*.rrd"))
        assert len(recordings) == cfg.episodes
        back = load_transitions(recordings)
        pd.testing.assert_frame_equal(back, pd.read_parquet(tmp_path / "transitions.parquet"), check_exact=True)


def test_cli_campaign_local_pool(spec_path, tmp_path, capsys):
    out = tmp_path / "c"
    argv = ["campaign", "--episodes", "6", "--blocks", "8", "--out", str(out), "--workers", "1", "--seed", "2",
            "--simulator", "model", "--spec", spec_path, "--eval-patients", "4", "--etas", "0", "--eta", "0",
            "--no-progress", "--no-compare", "--no-plots"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert not list(out.rglob("*.png")) and "Plots: none" in text
    assert "# Campaign summary" in text and "learned - baseline" in text
    assert main(argv + ["--resume"]) == 0  # nothing to redo
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["finished"] is True
    assert main(argv) == 2 and "--resume" in capsys.readouterr().err


if sys.platform == "win32":  # pragma: no cover - process groups are POSIX
    pytest.skip("POSIX only", allow_module_level=True)


# -- campaign state that cannot be tampered with or silently mixed ----------------------------------
def _tiny(spec_path, **kw):
    return small_config(spec_path, **({"episodes": 4, "blocks": 6, "eval_patients": 2} | kw))


def _run(cfg, out, **kw):
    with ThreadPoolExecutor(2) as ex:  # figures are checked once, in test_end_to_end_model_campaign_report
        return run_campaign(cfg, out, ex, progress=False, compare=False, plots=False, **kw)


def test_tampered_copied_or_emptied_results_are_recomputed(spec_path, tmp_path):
    cfg = _tiny(spec_path)
    clean = _run(cfg, tmp_path / "clean")
    out = tmp_path / "c"
    _run(cfg, out)
    res_dir = out / "results" / "explore"
    edited = json.loads((res_dir / "0001.json").read_text())
    edited["transitions"]["r0"] = [100.0] * len(edited["transitions"]["r0"])
    (res_dir / "0001.json").write_text(json.dumps(edited))
    shutil.copy(res_dir / "0000.json", res_dir / "0002.json")  # a copied episode
    emptied = json.loads((res_dir / "0003.json").read_text()) | {"transitions": {}}
    (res_dir / "0003.json").write_text(json.dumps(emptied))
    events: list[str] = []
    res = _run(cfg, out, resume=True, on_event=events.append)
    redone = sorted(o.key for o in res.outcomes if o.status == "ok" and o.key.startswith("explore"))
    assert redone == ["explore/0001", "explore/0002", "explore/0003"]
    assert sum("does not match its digest" in e for e in events) == 3
    pd.testing.assert_frame_equal(res.transitions, clean.transitions)
    assert res.report["learned"]["pi0"] == clean.report["learned"]["pi0"]


def test_manifest_without_or_with_edited_config_is_refused(spec_path, tmp_path):
    cfg = _tiny(spec_path)
    out = tmp_path / "c"
    _run(cfg, out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["config_sha256"]) == 64 and len(manifest["inputs"]["--spec"]["sha256"]) == 64
    assert all(len(e["sha256"]) == 64 for e in manifest["tasks"].values() if e["status"] == "ok")
    edited = json.loads(json.dumps(manifest))
    edited["config"]["seed"] = 9
    (out / "manifest.json").write_text(json.dumps(edited))
    with pytest.raises(CampaignError, match="its config does not match its digest"):
        _run(_tiny(spec_path, seed=9), out, resume=True)
    del edited["config"]
    (out / "manifest.json").write_text(json.dumps(edited))
    with pytest.raises(CampaignError, match="manifest.json: has no config"):
        _run(_tiny(spec_path, seed=9), out, resume=True)
    # missing keys: one line naming the file, never a KeyError / TypeError
    broken = json.loads(json.dumps(manifest))
    del broken["tasks"]["explore/0000"]["status"]
    (out / "manifest.json").write_text(json.dumps(broken))
    with pytest.raises(CampaignError, match=r"manifest.json: malformed manifest: tasks\['explore/0000'\] lacks status"):
        _run(cfg, out, resume=True)
    (out / "manifest.json").write_text(json.dumps(manifest | {"tasks": []}))
    with pytest.raises(CampaignError, match="'tasks' must be an object"):
        _run(cfg, out, resume=True)


def test_symlinked_results_are_refused(spec_path, tmp_path):
    cfg = _tiny(spec_path)
    out = tmp_path / "c"
    _run(cfg, out)
    elsewhere = tmp_path / "elsewhere"
    shutil.move(out / "results", elsewhere)
    (out / "results").symlink_to(elsewhere)
    with pytest.raises(CampaignError, match=r"c/results: is a symlink \(to .*elsewhere\)"):
        _run(cfg, out, resume=True)


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"prior": -1.0}, "prior: expected a finite number >= 0"),
        ({"epsilon": 2.0}, "epsilon: expected a finite number >= 0"),
        ({"block_duration": float("inf")}, "block_duration: expected seconds > 0"),
        ({"seed": -1}, "seed: expected a non-negative integer"),
        ({"eta_learned": float("nan")}, "eta_learned: expected a finite number"),
        ({"presets": ("nobody",)}, "presets: unknown nobody"),
    ],
)
def test_bad_options_are_refused_before_anything_is_written(spec_path, tmp_path, kw, needle):
    with pytest.raises(CampaignError, match=needle):
        _tiny(spec_path, **kw)


def test_bad_spec_or_unfinished_campaign_writes_nothing_and_says_how_to_start_over(spec_path, tmp_path):
    from high_layer.spec import SpecError

    out = tmp_path / "c"
    bad = tmp_path / "bad.json"
    bad.write_text('{"gamma": "0.9"}')
    with pytest.raises(SpecError):
        _run(_tiny(str(bad)), out)
    assert not out.exists()

    def interrupted(task):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _run(_tiny(spec_path), out, episode_fn=interrupted)
    with pytest.raises(CampaignError, match="never finished an episode; to start over delete"):
        _run(_tiny(spec_path), out)


def test_a_billion_episodes_start_at_once_in_flat_memory(spec_path, tmp_path):
    """Bounded cost: tasks are derived lazily; the first episode runs before any per-episode list exists."""
    import tracemalloc

    calls = []

    def first_two(task):
        calls.append(task.config.episode)
        if len(calls) > 2:
            raise KeyboardInterrupt
        return simulate_episode(task)

    cfg = _tiny(spec_path, episodes=10**9)
    tracemalloc.start()
    t0 = time.perf_counter()
    with ThreadPoolExecutor(1) as ex, pytest.raises(KeyboardInterrupt):
        run_campaign(cfg, tmp_path / "big", ex, progress=False, plots=False, compare=False, episode_fn=first_two)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert time.perf_counter() - t0 < 60 and peak < 50e6, (time.perf_counter() - t0, peak)
    assert calls[:2] == [0, 1]
    assert sorted(p.name for p in (tmp_path / "big" / "results" / "explore").iterdir()) == ["0000.json", "0001.json"]


def test_run_tasks_pulls_lazily_with_bounded_in_flight(tmp_path):
    pulled = []

    def gen():
        for i in range(10**9):
            pulled.append(i)
            yield Task(f"t/{i}", _echo_or_stop, i)

    store = ResultStore(tmp_path)
    with ThreadPoolExecutor(2) as ex, pytest.raises(KeyboardInterrupt):
        run_tasks(ex, gen(), store, progress=False, max_in_flight=3, total=10**9)
    assert len(pulled) <= 20 + 3


def _echo_or_stop(i):
    if i >= 20:
        raise KeyboardInterrupt
    return {"i": i}


# -- no orphans, no hangs -------------------------------------------------------------------------
_ORPHAN_SCRIPT = """
import multiprocessing, os, sys, time
from concurrent.futures import ProcessPoolExecutor
from sims.runtime.tasks import exit_with_parent

def work(_):
    # one write of the whole line: print() writes the number and the newline apart, and two workers'
    # writes could interleave on the shared pipe ("2280422807\\n\\n")
    sys.stdout.write(f"{os.getpid()}\\n")
    sys.stdout.flush()
    time.sleep(120)

if __name__ == "__main__":
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(2, mp_context=ctx, initializer=exit_with_parent, initargs=(os.getpid(),)) as ex:
        futs = [ex.submit(work, i) for i in range(2)]
        time.sleep(120)
"""


def test_workers_exit_when_the_parent_is_killed(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(_ORPHAN_SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(proc.stdout.readline()) for _ in range(2)]
        for pid in pids:
            os.kill(pid, 0)  # alive
        proc.kill()
        proc.wait()
        deadline = time.monotonic() + 15
        alive = set(pids)
        while alive and time.monotonic() < deadline:
            for pid in list(alive):
                try:
                    os.kill(pid, 0)
                except ProcessLookupError:
                    alive.discard(pid)
            time.sleep(0.2)
        assert not alive, f"workers {alive} still running 15 s after their parent was killed"
    finally:
        if proc.poll() is None:
            proc.kill()


def test_dask_without_workers_or_scheduler_times_out_keeping_results(tmp_path, dask_command, free_port):
    import distributed

    from sims.runtime.store import TaskOutcome
    from sims.runtime.tasks import TasksLostError

    dask = dask_command
    port = free_port
    env = os.environ | {"PYTHONWARNINGS": "ignore"}
    cmd = [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    sched = subprocess.Popen(cmd, start_new_session=True, env=env, **quiet)
    try:
        time.sleep(1.5)
        client = distributed.Client(f"tcp://127.0.0.1:{port}", timeout="30s")
        store = ResultStore(tmp_path)
        store.record("done/0", {"i": 0}, TaskOutcome("done/0", "ok", 1))
        t0 = time.perf_counter()
        with client.get_executor(pure=False) as ex, pytest.raises(TasksLostError, match="no worker .* --resume"):
            # time.sleep: importable by the scheduler; never runs here (no worker)
            tasks = [Task("done/0", time.sleep, 0), Task("w/1", time.sleep, 30)]
            run_tasks(ex, tasks, store, progress=False, lost_timeout=3)
        assert time.perf_counter() - t0 < 30
        assert store.done("done/0")
        # the scheduler killed: one line, not a CancelledError traceback
        os.killpg(sched.pid, signal.SIGKILL)
        sched.wait()
        t0 = time.perf_counter()
        with pytest.raises(TasksLostError), client.get_executor(pure=False) as ex:
            run_tasks(ex, [Task("w/2", time.sleep, 30)], store, progress=False, lost_timeout=3)
        assert time.perf_counter() - t0 < 60
        client.close(timeout=5)
    finally:
        if sched.poll() is None:
            os.killpg(sched.pid, signal.SIGKILL)
            sched.wait()


_HOLDER_SCRIPT = """
import sys, time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sims.campaign.config import CampaignConfig
from sims.campaign.episode import simulate_episode
from sims.campaign.runner import run_campaign

spec, out, gate = sys.argv[1], sys.argv[2], Path(sys.argv[3])


def held_episode(task):
    print("started", flush=True)
    while not gate.exists():  # the first episode waits until the test has tried a second campaign
        time.sleep(0.05)
    return simulate_episode(task)


cfg = CampaignConfig(episodes=4, blocks=6, eval_patients=2, etas=(0.0,), eta_learned=0.0, simulator="model", spec=spec,
                     abstraction="nihss")
with ThreadPoolExecutor(1) as ex:
    run_campaign(cfg, out, ex, progress=False, plots=False, compare=False, episode_fn=held_episode)
print("done", flush=True)
"""


def test_second_campaign_on_one_directory_is_refused_naming_the_first_pid(spec_path, tmp_path, capsys):
    out, gate = tmp_path / "c", tmp_path / "gate"
    script = tmp_path / "holder.py"
    script.write_text(_HOLDER_SCRIPT)
    env = os.environ | {"PYTHONWARNINGS": "ignore"}
    first = subprocess.Popen([sys.executable, str(script), spec_path, str(out), str(gate)], stdout=subprocess.PIPE,
                             text=True, env=env)  # fmt: skip
    try:
        assert first.stdout.readline().strip() == "started"
        manifest_before = (out / "manifest.json").read_bytes()
        argv = ["campaign", "--episodes", "4", "--blocks", "6", "--out", str(out), "--workers", "1",
                "--simulator", "model", "--spec", spec_path, "--eval-patients", "2", "--etas", "0", "--eta", "0",
                "--abstraction", "nihss", "--no-progress", "--no-compare"]  # fmt: skip
        for extra in ([], ["--resume"]):
            assert main(argv + extra) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1, err
            assert f"another campaign (pid {first.pid}) is running in this directory" in err[0]
            assert str(out) in err[0]
        assert (out / "manifest.json").read_bytes() == manifest_before  # the refused run wrote nothing
        gate.touch()
        rest, _ = first.communicate(timeout=120)
        assert first.returncode == 0 and rest.split()[-1] == "done"
    finally:
        gate.touch()
        if first.poll() is None:
            first.kill()
            first.wait()
    assert not (out / "campaign.lock").exists()  # released at the end
    assert json.loads((out / "manifest.json").read_text())["finished"] is True
    assert main(argv + ["--resume"]) == 0  # the lock is free again
