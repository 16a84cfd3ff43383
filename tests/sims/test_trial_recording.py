"""The trial's recording goes through the one writer of ``.rrd`` files: its lock, its no-overwrite
rule, its one-line errors on a full or read-only disk, its check after the last flush; its reader
refuses a file that is not whole."""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys

import pytest

from sims.recording.framing import scan_rrd
from sims.recording.guard import RecordingError
from sims.recording.writer import RrdWriter
from sims.trial import TrialConfig, run_trial
from sims.trial.policies import policy_key
from sims.trial.recording import read_trial_recording, write_trial_recording

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore:.*(multi-threaded|fork).*:DeprecationWarning"),
]


@pytest.fixture(scope="module")
def trial(tmp_path_factory):
    cfg = TrialConfig(patients=2, sessions=1, blocks=2, block_duration=2.0, rest_between_blocks=5.0,
                      policies=("heuristic", "none"))  # fmt: skip
    out = tmp_path_factory.mktemp("trial")
    res = run_trial(cfg, out, progress=False, plots=False)
    return res


def _probes(res):
    """Every course's FM proxy at each probe (session starts and ends, post-course), from the results."""
    out = {}
    for name in res.config.policies:
        for k, c in enumerate(res.courses[name]):
            fm = [x for s in c.sessions for x in (s.probe_start.fm_proxy, s.probe_end.fm_proxy)]
            out[(policy_key(name), k)] = [*fm, c.post.fm_proxy]
    return out


def test_the_written_recording_is_whole_and_reads_back(trial):
    path = trial.recording
    assert path is not None and scan_rrd(path).state == "whole"
    assert not path.with_name(path.name + ".lock").exists()  # the writer's lock is gone after close
    back = read_trial_recording(path)
    got = {key: grp.sort_values("probe").fm_proxy.tolist() for key, grp in back.groupby(["policy", "patient"])}
    assert got == _probes(trial)
    proc = subprocess.run(["rerun", "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_a_recording_is_replaced_only_when_asked(trial, tmp_path):
    path = tmp_path / "trial.rrd"
    path.write_bytes(b"an older, broken recording")
    write_trial_recording(path, trial.config, trial.courses, trial.report)  # default: the run's own folder
    assert scan_rrd(path).state == "whole" and len(read_trial_recording(path)) == 2 * 2 * 3
    with pytest.raises(RecordingError, match=r"trial\.rrd: a recording is already there"):
        write_trial_recording(path, trial.config, trial.courses, trial.report, replace=False)


def test_a_second_writer_is_refused_naming_the_holder(trial, tmp_path):
    path = tmp_path / "trial.rrd"
    refused = rf"another process \(pid {os.getpid()}\) is writing this recording"
    with RrdWriter(path, application_id="other", recording_id="other"), pytest.raises(RecordingError, match=refused):
        write_trial_recording(path, trial.config, trial.courses, trial.report)


def test_cut_or_unclosed_recordings_are_refused_by_the_reader(trial, tmp_path):
    data = trial.recording.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2])
    boundary = scan_rrd(cut).complete_bytes  # the last whole message before the half-way byte
    # one byte past a message boundary is inside the next message's header, wherever half-way fell
    cut.write_bytes(data[: boundary + 1])
    assert scan_rrd(cut).state == "torn"
    with pytest.raises(OSError, match=r"cut\.rrd: cannot read the trial recording \(it cut inside a message"):
        read_trial_recording(cut)
    # cut exactly on that boundary: whole messages, no footer (a writer killed between two flushes)
    cut.write_bytes(data[:boundary])
    assert scan_rrd(cut).state == "no footer"
    with pytest.raises(OSError, match=r"cut\.rrd: cannot read the trial recording \(it has no footer"):
        read_trial_recording(cut)
    garbage = tmp_path / "g.rrd"
    garbage.write_bytes(b"nope" * 10)
    with pytest.raises(OSError, match=r"g\.rrd: cannot read the trial recording \(not an \.rrd file"):
        read_trial_recording(garbage)


def _tmpfs(where, size):
    """Mount a tiny tmpfs (root only); returns whether it worked."""
    where.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)]).returncode == 0


def test_full_and_read_only_disks_end_in_one_line_without_rust_lines(trial, tmp_path):
    tiny = tmp_path / "tiny"
    if not _tmpfs(tiny, "48k"):
        pytest.skip("needs root to mount a small tmpfs")
    saved = tmp_path / "trial.pkl"
    saved.write_bytes(pickle.dumps((trial.config, trial.courses, trial.report)))
    # in a child process: after a failed write Rerun's stopped writer can hang the interpreter's exit,
    # so the child ends at once after its message, as the console command does
    code = f"""
import os, pickle, sys
from sims.recording.guard import RecordingError
from sims.trial.recording import write_trial_recording
config, courses, report = pickle.loads(open({str(saved)!r}, "rb").read())
try:
    write_trial_recording(sys.argv[1], config, courses, report)
    print("written")
except RecordingError as exc:
    print(exc)
sys.stdout.flush()
os._exit(0)
"""
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    try:
        (tiny / "filler").write_bytes(b"\0" * (40 << 10))
        proc = subprocess.run([sys.executable, "-c", code, str(tiny / "trial.rrd")], capture_output=True, text=True,
                              env=env, timeout=300)  # fmt: skip
        msg = proc.stdout
        assert msg.count("\n") == 1 and "trial.rrd: cannot" in msg and "no space left on device" in msg.lower(), msg
        assert "re_log_encoding" not in proc.stderr and "\x1b[" not in proc.stderr, proc.stderr  # caught
        assert not (tiny / "trial.rrd.lock").exists()
        subprocess.run(["mount", "-o", "remount,ro", str(tiny)], check=True)
        proc = subprocess.run([sys.executable, "-c", code, str(tiny / "ro.rrd")], capture_output=True, text=True,
                              env=env, timeout=300)  # fmt: skip
        assert proc.stdout.count("\n") == 1, proc.stdout + proc.stderr
        assert "ro.rrd: cannot create the recording (Read-only file system)" in proc.stdout, proc.stdout
    finally:
        subprocess.run(["umount", str(tiny)])
