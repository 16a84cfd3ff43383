"""The study runtime: lock, content digests on resume, regular files only, atomic outputs, lazy tasks."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
import tracemalloc
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from sims.cli.main import main
from sims.runtime.directory import check_resume, input_digests, open_study, record_start
from sims.runtime.files import NotRegularFileError, sha256_file, staged_outputs
from sims.runtime.store import ResultStore, StateError, TaskOutcome
from sims.trial.config import TrialConfig, TrialError
from sims.trial.runner import run_trial

DATA = Path(__file__).resolve().parents[2] / "sims" / "data"


def _tiny(**kw):
    base = dict(patients=2, sessions=1, blocks=1, block_duration=1.0, rest_between_blocks=0.0, policies=("none",))
    return TrialConfig(**(base | kw))


def _stop(task):
    raise KeyboardInterrupt


def _within(seconds, fn):
    """Run ``fn`` in a thread; fail (instead of hanging the suite) when it does not return in time."""
    box: list = []

    def run():
        try:
            box.append(("ok", fn()))
        except BaseException as exc:  # handed back to the test
            box.append(("raised", exc))

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(seconds)
    assert box, f"still running after {seconds} s (blocked on a FIFO?)"
    kind, value = box[0]
    if kind == "raised":
        raise value
    return value


# -- nothing created before validation ----------------------------------------------------------
def test_a_bad_policy_creates_no_out_directory(tmp_path):
    out = tmp_path / "never"
    with pytest.raises(TrialError, match="'nonsense': unknown"):
        run_trial(_tiny(policies=("nonsense",)), out, progress=False)
    assert not out.exists()
    code = main(["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--policies", "nonsense",
                 "--out", str(out), "--no-progress"])  # fmt: skip
    assert code == 2 and not out.exists()


# -- one trial per directory ----------------------------------------------------------------------
def test_a_second_trial_on_one_out_is_refused_naming_the_first(tmp_path, capsys):
    out = tmp_path / "t"
    with open_study(out, study="trial", error=TrialError, check=lambda store: None):
        assert (out / "trial.lock").exists()
        code = main(["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--policies", "none",
                     "--out", str(out), "--no-progress"])  # fmt: skip
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1, err
        assert f"another trial (pid {os.getpid()}) is running in this directory" in err
        assert "campaign" not in err
    assert not (out / "trial.lock").exists()


# -- input content digests on resume ----------------------------------------------------------------
def test_a_resume_with_a_changed_policy_file_is_refused_naming_it(tmp_path, monkeypatch):
    policy = tmp_path / "p.json"
    shutil.copy(DATA / "clinical_policy.json", policy)
    monkeypatch.chdir(tmp_path)
    cfg = _tiny(policies=("none", "clinical:p.json"))
    out = tmp_path / "t"
    with pytest.raises(KeyboardInterrupt):  # started: the manifest holds the config and the digests
        run_trial(cfg, out, progress=False, course_fn=_stop)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["inputs"]["--policies clinical:p.json"]["sha256"] == sha256_file(policy)
    assert manifest["inputs"]["--spec"]["sha256"] == sha256_file(DATA / "clinical_camdp.json")
    # the same name, another content (edited, or another folder's p.json): refused, in one line naming it
    data = json.loads(policy.read_text())
    data["meta"] = {"edited": True}
    policy.write_text(json.dumps(data))
    with pytest.raises(TrialError, match=r"--policies clinical:p\.json .*p\.json: its content changed since the trial"):
        run_trial(cfg, out, resume=True, progress=False, course_fn=_stop)
    # the same content reached from elsewhere is the same input
    shutil.copy(DATA / "clinical_policy.json", policy)
    with pytest.raises(KeyboardInterrupt):
        run_trial(cfg, out, resume=True, progress=False, course_fn=_stop)


def test_a_changed_spec_is_refused_on_resume(tmp_path):
    spec = tmp_path / "spec.json"
    shutil.copy(DATA / "clinical_camdp.json", spec)
    cfg = _tiny(spec=str(spec))
    out = tmp_path / "t"
    with pytest.raises(KeyboardInterrupt):
        run_trial(cfg, out, progress=False, course_fn=_stop)
    spec.write_text(spec.read_text() + "\n")
    with pytest.raises(TrialError, match=r"^--spec .*spec\.json: its content changed"):
        run_trial(cfg, out, resume=True, progress=False, course_fn=_stop)


def test_check_resume_refuses_an_input_added_or_dropped(tmp_path):
    (tmp_path / "a").write_text("a")
    store = ResultStore(tmp_path, study="trial")
    digests = input_digests({"--spec": tmp_path / "a"}, error=TrialError)
    record_start(store, config={"x": 1}, inputs=digests)
    check_resume(store, config={"x": 1}, inputs=digests, resume=True, error=TrialError)
    with pytest.raises(TrialError, match="--policies b was not an input when the trial started"):
        check_resume(store, config={"x": 1}, inputs=digests | {"--policies b": digests["--spec"]}, resume=True,
                     error=TrialError)  # fmt: skip
    with pytest.raises(TrialError, match=r"differs in x"):
        check_resume(store, config={"x": 2}, inputs=digests, resume=True, error=TrialError)


# -- regular files only ---------------------------------------------------------------------------
def test_a_fifo_or_directory_where_a_result_should_be_is_refused_not_waited_on(tmp_path):
    store = ResultStore(tmp_path, study="trial")
    store.record("course/none/0000", {"i": 0}, TaskOutcome("course/none/0000", "ok", 1))
    path = store.result_path("course/none/0000")
    path.unlink()
    os.mkfifo(path)
    with pytest.raises(StateError, match=r"0000\.json: is a FIFO \(named pipe\), not a regular result file"):
        _within(20, lambda: store.status("course/none/0000"))
    with pytest.raises(StateError, match="FIFO"):
        _within(20, lambda: store.record("course/none/0000", {"i": 1}, TaskOutcome("course/none/0000", "ok", 1)))
    path.unlink()
    path.mkdir()
    with pytest.raises(StateError, match="is a directory, not a regular result file"):
        store.status("course/none/0000")


def test_a_fifo_as_manifest_or_input_is_refused(tmp_path):
    os.mkfifo(tmp_path / "manifest.json")
    with pytest.raises(StateError, match=r"manifest\.json: is a FIFO"):
        _within(20, lambda: ResultStore(tmp_path))
    os.mkfifo(tmp_path / "in.json")
    with pytest.raises(NotRegularFileError, match=r"in\.json: is a FIFO"):
        _within(20, lambda: sha256_file(tmp_path / "in.json"))
    (tmp_path / "in.d").mkdir()
    with pytest.raises(NotRegularFileError, match=r"in\.d: is a directory"):
        sha256_file(tmp_path / "in.d")


def test_cli_resume_with_a_fifo_in_results_ends_in_one_line(tmp_path, capsys):
    out = tmp_path / "t"
    with pytest.raises(KeyboardInterrupt):
        run_trial(_tiny(block_duration=4.0), out, progress=False, course_fn=_stop)
    fifo = out / "results" / "course" / "none" / "0000.json"
    fifo.parent.mkdir(parents=True)
    os.mkfifo(fifo)
    argv = ["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--block-duration", "4", "--rest", "0",
            "--policies", "none", "--out", str(out), "--resume", "--no-progress"]  # fmt: skip
    code = _within(120, lambda: main(argv))
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "0000.json: is a FIFO" in err, err


# -- atomic outputs ---------------------------------------------------------------------------------
def test_staged_outputs_replace_their_targets_only_when_complete(tmp_path):
    (tmp_path / "fig.png").write_bytes(b"old")
    with pytest.raises(RuntimeError), staged_outputs(tmp_path) as stage:
        (stage / "fig.png").write_bytes(b"half")
        raise RuntimeError("killed while writing")
    assert (tmp_path / "fig.png").read_bytes() == b"old"
    with staged_outputs(tmp_path) as stage:
        (stage / "fig.png").write_bytes(b"new")
        (stage / "sub").mkdir()
        (stage / "sub" / "a.json").write_text("{}")
    assert (tmp_path / "fig.png").read_bytes() == b"new" and (tmp_path / "sub" / "a.json").read_text() == "{}"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".staging-")]
    # a folder a killed process left (its pid gone) is removed; a live process's is kept
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / f".staging-{dead.pid}-abc").mkdir()
    (tmp_path / f".staging-{os.getppid()}-live").mkdir()
    with staged_outputs(tmp_path):
        pass
    assert sorted(p.name for p in tmp_path.glob(".staging-*")) == [f".staging-{os.getppid()}-live"]
    (tmp_path / f".staging-{os.getppid()}-live").rmdir()
    (tmp_path / "dir.png").mkdir()
    with pytest.raises(NotRegularFileError, match=r"dir\.png: is a directory"), staged_outputs(tmp_path) as stage:
        (stage / "dir.png").write_bytes(b"x")


def test_a_report_or_recording_that_fails_midway_leaves_the_previous_one_whole(tmp_path, monkeypatch):
    import sims.trial.runner as runner

    out = tmp_path / "t"
    cfg = _tiny(block_duration=1.0)
    first = run_trial(cfg, out, progress=False)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.suffix in (".png", ".rrd", ".json")}
    assert {"trial.json", "trial.rrd", "recovery_curves.png"} <= set(before)

    def half_recording(path, *args, **kwargs):
        Path(path).write_bytes(b"RRF2 half a recording")
        raise KeyboardInterrupt

    def half_report(out_dir, *args, **kwargs):
        (Path(out_dir) / "recovery_curves.png").write_bytes(b"")
        (Path(out_dir) / "trial.json").write_text("{")
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "write_trial_recording", half_recording)
    with pytest.raises(KeyboardInterrupt):
        run_trial(cfg, out, resume=True, progress=False)
    assert (out / "trial.rrd").read_bytes() == before["trial.rrd"]
    monkeypatch.setattr(runner, "write_report", half_report)
    now = {name: (out / name).read_bytes() for name in before}
    with pytest.raises(KeyboardInterrupt):
        run_trial(cfg, out, resume=True, progress=False)
    assert {name: (out / name).read_bytes() for name in before} == now
    assert json.loads(now["trial.json"])["config"] == cfg.as_dict()
    assert first.recording == out / "trial.rrd"
    assert not [p for p in out.iterdir() if p.name.startswith(".staging-")]


# -- lazy tasks ---------------------------------------------------------------------------------------
def test_a_billion_patients_start_at_once_in_flat_memory(tmp_path):
    calls: list[int] = []

    def first_two(task):
        calls.append(task.index)
        if len(calls) > 2:
            raise KeyboardInterrupt
        return {"k": task.index}

    tracemalloc.start()
    t0 = time.perf_counter()
    with ThreadPoolExecutor(1) as ex, pytest.raises(KeyboardInterrupt):
        run_trial(_tiny(patients=10**9), tmp_path / "big", ex, progress=False, course_fn=first_two)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert calls[:2] == [0, 1] and peak < 50e6, (time.perf_counter() - t0, peak)
    assert sorted(p.name for p in (tmp_path / "big" / "results" / "course" / "none").iterdir()) == [
        "0000.json",
        "0001.json",
    ]


# -- stop signals -------------------------------------------------------------------------------------
def test_sigterm_raises_interrupted_in_the_block_and_the_handlers_come_back():
    import signal

    from sims.runtime.signals import Interrupted, exit_status, stop_on_signals

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Interrupted) as info, stop_on_signals():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the signal arrives before this ends
    assert info.value.name == "SIGTERM" and exit_status(info.value) == 143
    assert signal.getsignal(signal.SIGTERM) is before
    with pytest.raises(Interrupted), stop_on_signals(ignore_after_stop=True):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    signal.signal(signal.SIGINT, signal.default_int_handler)
    assert exit_status(KeyboardInterrupt()) == 130
