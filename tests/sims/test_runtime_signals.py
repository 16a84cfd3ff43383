"""Stopping a study: Ctrl-C and SIGTERM end it in one line, finished courses kept; a failed write stays quiet."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from notices import without_compile_notice

ROOT = Path(__file__).resolve().parents[2]


def _env():
    return os.environ | {"PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "PYTHONWARNINGS": "ignore"}


def _trial(out: Path, *extra: str, patients: int = 3) -> list[str]:
    return [sys.executable, "-m", "sims.cli.main", "trial", "--patients", str(patients), "--sessions", "1",
            "--blocks", "2",
            "--block-duration", "4", "--rest", "0", "--policies", "none", "fixed:assist_as_needed,active",
            "--out", str(out), "--no-progress", *extra]  # fmt: skip


def _finished(out: Path) -> dict[str, str]:
    manifest = out / "manifest.json"
    if not manifest.exists():
        return {}
    tasks = json.loads(manifest.read_text())["tasks"]
    return {k: e["sha256"] for k, e in tasks.items() if e["status"] == "ok"}


def test_ctrl_c_while_the_trial_starts_is_one_line_from_parent_and_workers(tmp_path):
    """The terminal's Ctrl-C goes to the whole process group: the parent and the spawned workers."""
    out = tmp_path / "t"
    proc = subprocess.Popen(_trial(out, "--workers", "2"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=_env(), start_new_session=True, cwd=ROOT)  # fmt: skip
    try:
        time.sleep(0.5)  # while the command and its modules load
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert err.count("\n") == 1 and err.startswith("camdp trial: interrupted (SIGINT)"), err


def _interrupted_import(*args, **kw):
    """What a Ctrl-C inside ``import mujoco`` gives: the extension's init fails, caused by the signal."""
    from sims.runtime.signals import Interrupted

    try:
        raise Interrupted(signal.SIGINT)
    except Interrupted as stop:
        raise ImportError("initialization failed") from stop


def test_the_cause_chain_names_the_stop_signal():
    from sims.runtime.signals import Interrupted, interruption_of

    with pytest.raises(ImportError) as err:
        _interrupted_import()
    stop = interruption_of(err.value)
    assert isinstance(stop, Interrupted) and stop.name == "SIGINT"
    assert interruption_of(ValueError("bad")) is None
    looped = RuntimeError("a")
    looped.__context__ = RuntimeError("b")
    looped.__context__.__context__ = looped  # a cycle ends the walk
    assert interruption_of(looped) is None


@pytest.mark.parametrize("where", ["loading the command", "running it"])
def test_a_stop_signal_inside_an_extension_import_is_one_line(monkeypatch, capsys, tmp_path, where):
    """Ctrl-C in the first second can land in ``import mujoco``: exit 130 and one line, never a traceback."""
    import sims.cli.main as cli

    if where == "loading the command":
        monkeypatch.setattr(cli, "_build_parser", _interrupted_import)
    else:
        import sims.cli.trial as trial_cli

        monkeypatch.setattr(trial_cli, "run", _interrupted_import)
    status = cli.main(_trial(tmp_path / "t")[3:])
    err = capsys.readouterr().err
    assert status == 130 and err.count("\n") == 1 and err.startswith("camdp trial: interrupted (SIGINT)"), err
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # a caller in this process keeps Ctrl-C


def _stop_after_a_new_course(cmd: list[str], out: Path, sig: signal.Signals) -> tuple[int, str, dict[str, str]]:
    """Run ``cmd``, send ``sig`` once a course beyond those already in ``out`` is finished; (exit, stderr, kept)."""
    before = _finished(out)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_env(),
                            start_new_session=True, cwd=ROOT)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while len(_finished(out)) <= len(before) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert len(_finished(out)) > len(before), "no course finished"
        # SIGTERM from a supervisor goes to the command; Ctrl-C from the terminal to its whole group
        os.kill(proc.pid, sig) if sig == signal.SIGTERM else os.killpg(proc.pid, sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc.returncode, err, _finished(out)


def test_a_stop_signal_mid_trial_is_one_line_and_keeps_every_finished_course(tmp_path):
    """SIGTERM stops the trial, Ctrl-C stops its resume; each keeps what it finished, and a last resume ends it."""
    from sims.runtime.files import sha256_file

    out = tmp_path / "t"
    kept: dict[str, str] = {}
    for sig in (signal.SIGTERM, signal.SIGINT):
        resume = ("--resume",) if kept else ()
        status, err, done = _stop_after_a_new_course(_trial(out, *resume, "--workers", "2", patients=4), out, sig)
        if status == 0:  # the trial ended on its own before the signal arrived
            pytest.skip("the trial finished before the signal")
        assert status == 128 + sig, err
        err = without_compile_notice(err)  # a cold numba cache: the trial said it compiles before its first course
        assert err.count("\n") == 1, err
        assert err.startswith(f"camdp trial: interrupted ({sig.name}); the finished courses are kept in {out}"), err
        assert kept.items() <= done.items()  # what the first run finished, the resume kept as it was
        for key, digest in done.items():  # every finished course is in the store, whole
            assert sha256_file(out / "results" / f"{key}.json") == digest
        assert not (out / "trial.lock").exists()
        kept = done
    # and the last resume finishes the rest, reusing them
    resumed = subprocess.run(_trial(out, "--resume", "--workers", "2", patients=4), capture_output=True, text=True,
                             env=_env(), timeout=900, cwd=ROOT)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert f"8 of 8 courses finished ({8 - len(kept)} in this run)" in resumed.stdout, resumed.stdout


_HOLD_SCRIPT = textwrap.dedent(
    """
    import os, sys, threading, time
    from sims.recording.guard import RecordingError
    from sims.recording.writer import RrdWriter

    LINE = b"2026-12-15T07:08:41.23Z WARN re_sdk::log_sink: Failed to write: No space left on device\\n"

    class Stream:  # Rerun's stream whose writer thread fails, and logs on, at its own moment
        def __init__(self, rec):
            self.rec = rec

        def flush(self, timeout_sec=None):
            def later():
                for _ in range(3):
                    time.sleep(0.2)
                    os.write(2, LINE)
            threading.Thread(target=later, daemon=True).start()
            os.write(2, LINE)
            raise RuntimeError("the file writer failed")

        def __getattr__(self, name):
            return getattr(self.rec, name)

    writer = RrdWriter(sys.argv[1], application_id="t", recording_id="t")
    writer._rec = Stream(writer._rec)
    writer.stream
    try:
        writer.flush()
    except RecordingError as exc:
        time.sleep(1.0)  # the writer thread logs meanwhile
        print(f"camdp test: error: {exc}", file=sys.stderr)
    writer.close()
    time.sleep(0.3)
    os.write(2, LINE)  # even a line at the very end
    """
)


def test_a_failed_write_keeps_rerun_lines_off_the_terminal_until_exit(tmp_path):
    script = tmp_path / "hold.py"
    script.write_text(_HOLD_SCRIPT)
    proc = subprocess.run([sys.executable, str(script), str(tmp_path / "x.rrd")], capture_output=True, text=True,
                          env=_env(), timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("camdp test: error: ") and "cannot write the recording" in proc.stderr
    assert "re_sdk" not in proc.stderr


def test_an_atomic_recording_appears_only_when_whole(tmp_path):
    import rerun as rr

    from sims.recording.framing import scan_rrd
    from sims.recording.writer import RrdWriter

    path = tmp_path / "trial.rrd"
    path.write_bytes(b"previous")
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / f".trial.rrd.{dead.pid}.writing").write_bytes(b"left by a killed writer")
    with pytest.raises(KeyboardInterrupt), RrdWriter(path, application_id="t", recording_id="t", atomic=True,
                                                     replace=True) as writer:  # fmt: skip
        writer.stream.log("x", rr.Scalars([1.0]))
        writer.flush()
        assert path.read_bytes() == b"previous"
        raise KeyboardInterrupt
    assert path.read_bytes() == b"previous" and sorted(p.name for p in tmp_path.iterdir()) == ["trial.rrd"]
    with RrdWriter(path, application_id="t", recording_id="t", atomic=True, replace=True) as writer:
        writer.stream.log("x", rr.Scalars([1.0]))
    assert scan_rrd(path).state == "whole" and sorted(p.name for p in tmp_path.iterdir()) == ["trial.rrd"]


def test_a_killed_dask_scheduler_ends_the_trial_in_one_line(tmp_path, dask_command, free_port):
    address = f"tcp://127.0.0.1:{free_port}"
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, env=_env())
    sched = subprocess.Popen([dask_command, "scheduler", "--host", "127.0.0.1", "--port", str(free_port),
                              "--no-dashboard"], **quiet)  # type: ignore[call-overload]  # fmt: skip
    worker = None
    out = tmp_path / "t"
    try:
        time.sleep(1.5)
        worker = subprocess.Popen([dask_command, "worker", address, "--nworkers", "1", "--nthreads", "1",
                                   "--no-dashboard"], **quiet)  # type: ignore[call-overload]  # fmt: skip
        proc = subprocess.Popen(_trial(out, "--scheduler", address), stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True, env=_env(), cwd=ROOT)  # fmt: skip
        deadline = time.monotonic() + 300
        while not _finished(out) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert _finished(out), "no course finished on the cluster"
        os.killpg(sched.pid, signal.SIGKILL)
        os.killpg(worker.pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=300)
    finally:
        for p in (sched, worker):
            if p is not None and p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
    lines = [line for line in err.splitlines() if line.strip()]
    assert proc.returncode == 2, err
    assert "Traceback" not in err and "distributed" not in err.replace(address, ""), err
    assert lines[0].startswith("camdp trial: connecting to the Dask scheduler")
    assert len(lines) == 2 and lines[1].startswith("camdp trial: error: courses:") and "--resume" in lines[1], err
