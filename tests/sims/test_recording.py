from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
from notices import without_compile_notice

from high_layer.transitions.load import IncompleteInputWarning, TransitionsError, TransitionsLoadError
from sims.episode.loop import EpisodeConfig, FixedSchedule, RandomSchedule, run_episode
from sims.recording.framing import scan_rrd
from sims.recording.geometry import geometry_archetypes
from sims.recording.layout import sidecar_path
from sims.recording.reader import load_transitions, salvage_recording

BLOCK_S = 4.0


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "episode.rrd"
    cfg = EpisodeConfig(blocks=3, seed=5, block_duration=BLOCK_S, schedule=RandomSchedule(), abstraction="nihss")
    result = run_episode(cfg, recording=path)
    return path, result


@pytest.fixture(scope="module")
def recorded_evenly(tmp_path_factory):
    """Three blocks of the same controller and strategy: about a third of the file each."""
    path = tmp_path_factory.mktemp("even") / "episode.rrd"
    cfg = EpisodeConfig(blocks=3, seed=5, block_duration=BLOCK_S, schedule=FixedSchedule("assist_as_needed", "active"))
    result = run_episode(cfg, recording=path)
    return path, result


def _store(path):
    from rerun.chunk import RrdReader

    return RrdReader(path).stream().collect()


def test_recording_reads_back_the_logged_transitions(recorded):
    path, result = recorded
    table = load_transitions(path, sizes=(3, 5, 3, 2, 4))
    assert len(table) == 3 and table.attrs["salvaged"] == []
    expected = result.transitions
    np.testing.assert_array_equal(table[["s0", "ss", "s1", "a0", "a1"]], expected[["s0", "ss", "s1", "a0", "a1"]])
    np.testing.assert_array_equal(table[["r0", "rs", "r1"]].to_numpy(), expected[["r0", "rs", "r1"]].to_numpy())
    side = [json.loads(line) for line in sidecar_path(path).read_text().splitlines()]
    assert [row["block"] for row in side] == [0, 1, 2]
    assert {"strategy", "controller", "status", "ss_label"} <= set(side[0])


def test_recording_layout_and_values(recorded):
    path, result = recorded
    store = _store(path)
    summary = store.summary()
    for entity in (
        "/world/forearm",
        "/world/upper_arm",
        "/plots/joints/q",
        "/plots/torque/interaction",
        "/plots/fatigue/elbow",
        "/camdp/state",
        "/camdp/reward",
        "/events",
        "/meta",
    ):
        assert entity in summary, entity
    # geometry is static, one transform per body per frame
    assert "Capsules3D" in summary and "Transform3D:quaternion" in summary
    df = store.reader(index="block", contents="/camdp/reward").to_pandas()
    rewards = np.stack([np.asarray(v) for v in df["/camdp/reward:Scalars:scalars"].dropna()])
    np.testing.assert_allclose(rewards, result.transitions[["r0", "rs", "r1"]].to_numpy())
    log = store.reader(index="sim_time", contents="/events").to_pandas()
    texts = [str(np.asarray(v)[0]) for v in log["/events:TextLog:text"].dropna()]
    assert any("switch" in t for t in texts) and any("episode 0 completed" in t for t in texts)
    meta = store.reader(index=None, contents="/meta").to_pandas()
    info = json.loads(np.asarray(meta["/meta:metadata_json"].iloc[0])[0])
    assert info["seed"] == 5 and info["patient"] == "moderate" and "rerun-sdk" in info["versions"]


def test_blueprint_is_in_the_file(recorded):
    from rerun.chunk import RrdReader

    reader = RrdReader(recorded[0])
    assert [b.application_id for b in reader.blueprints()] == ["camdp-rehab"]
    assert [r.recording_id for r in reader.recordings()] == ["episode-0-seed-5"]


def test_rerun_verify_accepts_finished_file(recorded):
    rerun = shutil.which("rerun")
    if rerun is None:
        pytest.skip("rerun CLI not on PATH")
    proc = subprocess.run([rerun, "rrd", "verify", str(recorded[0])], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


def _load_warned(paths, **kw):
    """load_transitions, returning the table and the IncompleteInputWarning messages it gave."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = load_transitions(paths, **kw)
    return table, [str(w.message) for w in caught if issubclass(w.category, IncompleteInputWarning)]


def test_truncated_and_garbage_recordings(recorded_evenly, tmp_path):
    path, _ = recorded_evenly  # (a random schedule's blocks can differ in size: half the file may hold none)
    full = load_transitions(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2])
    # one byte past the last message boundary before half-way: inside a message wherever half-way fell
    cut.write_bytes(data[: scan_rrd(cut).complete_bytes + 1])
    garbage = tmp_path / "garbage.rrd"
    garbage.write_bytes(os.urandom(2000))
    good = tmp_path / "good.rrd"
    shutil.copy(path, good)
    # the cut file's complete part is read and said so, the garbage one is an error naming it
    out, said = _load_warned([cut, good, garbage], errors="skip")
    failed = dict(out.attrs["load_errors"])
    assert set(failed) == {str(garbage)}
    assert "garbage.rrd: not an .rrd file" in failed[str(garbage)] and "no sidecar" in failed[str(garbage)]
    (msg,) = said
    assert (
        msg.startswith(f"{cut}: recording cut inside a message at byte ") and "no sidecar cut.rrd.blocks.jsonl" in msg
    )
    (note,) = out.attrs["incomplete"]
    assert note.path == str(cut) and note.rows_lost is None and out.attrs["salvaged"] == [str(cut)]
    part = out.iloc[: note.rows_read].reset_index(drop=True)
    assert 1 <= len(part) < 3
    pd.testing.assert_frame_equal(part, full.iloc[: len(part)], check_like=False)
    with pytest.raises(TransitionsLoadError, match="garbage.rrd"):
        load_transitions([good, garbage])
    # the prefix written to a file opens in Rerun
    fixed = tmp_path / "fixed.rrd"
    assert 0 < salvage_recording(cut, fixed) <= len(data) // 2
    assert scan_rrd(fixed).state == "no footer"
    with pytest.warns(Warning, match="no footer"):
        store = _store(fixed)
    assert len(store.reader(index="sim_time", contents="/plots/joints/q").to_pandas()) > 0
    with pytest.raises(TransitionsError, match="garbage.rrd: not an .rrd file"):
        salvage_recording(garbage, tmp_path / "g.rrd")
    # with its sidecar beside it, the cut recording's finished blocks come back, and that is said too
    shutil.copy(sidecar_path(path), sidecar_path(cut))
    salvaged, said = _load_warned(cut)
    pd.testing.assert_frame_equal(salvaged, full)
    assert len(said) == 1 and "3 blocks read from the sidecar cut.rrd.blocks.jsonl" in said[0]
    assert salvaged.attrs["incomplete"][0].rows_lost == 0
    # an unreadable file with a sidecar: the sidecar
    zeros = tmp_path / "zeros.rrd"
    zeros.write_bytes(b"\x00" * 64)
    shutil.copy(sidecar_path(path), sidecar_path(zeros))
    back, said = _load_warned(zeros)
    assert len(back) == 3 and "zeros.rrd: not an .rrd file" in said[0]


def _rerun_drops_torn_tail() -> bool:
    from importlib.metadata import version

    major, minor = (int(x) for x in version("rerun-sdk").split(".")[:2])
    return (major, minor) >= (0, 46)


def test_recording_cut_at_many_offsets(recorded, tmp_path):
    """Every cut either loads every finished block or warns naming the file; never a silent short table."""
    path, _ = recorded
    full = load_transitions(path)
    data = path.read_bytes()
    side_lines = sidecar_path(path).read_text().splitlines(keepends=True)
    rng = np.random.default_rng(0)
    offsets = sorted(
        {0, 5, 12, 13, 200, len(data) - 40, len(data) - 33, len(data) - 32, len(data) - 1}
        | {int(x) for x in rng.integers(12, len(data), 14)}
    )
    counts = []
    for k, n in enumerate(offsets):
        cut = tmp_path / f"cut{n}.rrd"
        cut.write_bytes(data[:n])
        if n < 12:  # not even a stream header: an error naming the file
            with pytest.raises(TransitionsLoadError, match=f"cut{n}.rrd: not an .rrd file"):
                load_transitions(cut)
            counts.append(0)
            continue
        whole = scan_rrd(cut).state == "whole"
        table, said = _load_warned(cut)
        assert whole or (len(said) == 1 and said[0].startswith(f"{cut}: recording ")), (n, said)
        assert not whole or (said == [] and n == len(data) - 32)  # only the footer's 32 trailing bytes cut
        pd.testing.assert_frame_equal(table, full.iloc[: len(table)])
        counts.append(len(table))
        if _rerun_drops_torn_tail() and n >= 250 and not whole:
            # rerun 0.46's own reader, an independent oracle for the complete prefix
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    oracle = len(_store(cut).reader(index="block", contents="/camdp/transitions").to_pandas())
                except (ValueError, RuntimeError):  # no recording store / no block timeline yet
                    oracle = 0
            assert oracle == len(table), n
        # with a sidecar holding the first m finished blocks: the larger of the two, and no loss
        m = k % (len(side_lines) + 1)
        sidecar_path(cut).write_text("".join(side_lines[:m]) + ('{"episode": 0, "blo' if k % 2 else ""))
        with_side, said = _load_warned(cut)
        assert len(with_side) == max(len(table), m)
        pd.testing.assert_frame_equal(with_side, full.iloc[: len(with_side)])
        assert whole or len(said) == 1
        if not whole:
            assert with_side.attrs["incomplete"][0].rows_lost == 0
    assert counts == sorted(counts) and counts[-1] == 3 and counts[1] == 0


def test_cli_estimate_on_a_cut_recording_says_so_in_one_line(recorded, tmp_path):
    path, _ = recorded
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    proc = subprocess.run(
        [sys.executable, "-m", "sims.cli.main", "estimate", str(cut), "--out", str(tmp_path / "est.json")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "\x1b[" not in proc.stderr and "re_log_encoding" not in proc.stderr  # no Rust log lines
    lines = [line for line in proc.stderr.splitlines() if "cut.rrd" in line]
    assert len(lines) == 1 and "cut inside a message" in lines[0] and "no sidecar" in lines[0], proc.stderr


def test_killed_episode_leaves_finished_blocks(tmp_path):
    path = tmp_path / "killed.rrd"
    cmd = [
        sys.executable,
        "-m",
        "sims.cli.main",
        "episode",
        "--blocks",
        "200",
        "--block-duration",
        "4",
        "--schedule",
        "fixed:assist_as_needed,active",
        "--out",
        str(path),
        "--no-progress",
    ]
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "wb") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
    side = sidecar_path(path)
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            if side.exists() and side.read_text().count("\n") >= 2:
                break
            if proc.poll() is not None:
                pytest.fail(f"episode ended early: {err_path.read_text()}")
            time.sleep(0.05)
        else:
            pytest.fail("no two finished blocks within 60 s")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    with pytest.warns(IncompleteInputWarning, match="killed.rrd: recording "):
        table = load_transitions(path)
    assert len(table) >= 2
    assert list(table.block[:2]) == [0, 1]
    assert (table.a1 == 1).all()  # assist_as_needed


def test_geometry_of_the_arm_model():
    from low_layer.model import load_model

    archs = geometry_archetypes(load_model())
    kinds = {type(a).__name__ for _, _, a in archs}
    assert {"Capsules3D", "Boxes3D"} <= kinds
    assert all(name != "floor" for _, name, _ in archs)


def test_fixed_schedule_recording_has_single_switch(tmp_path):
    path = tmp_path / "fixed.rrd"
    run_episode(
        EpisodeConfig(blocks=2, block_duration=4.0, schedule=FixedSchedule("transparent", "active")), recording=path
    )
    store = _store(path)
    log = store.reader(index="sim_time", contents="/events").to_pandas()
    texts = [str(np.asarray(v)[0]) for v in log["/events:TextLog:text"].dropna()]
    assert sum("switch" in t for t in texts) == 1


def test_installed_rerun_is_in_the_tested_range():
    """The recording reader is tested against the rerun-sdk minors that pyproject.toml allows."""
    import tomllib
    from importlib.metadata import version
    from pathlib import Path

    from packaging.requirements import Requirement

    pyproject = Path(__file__).resolve().parents[2] / "pyproject.toml"
    deps = [Requirement(d) for d in tomllib.loads(pyproject.read_text())["project"]["dependencies"]]
    (rerun_req,) = [d for d in deps if d.name == "rerun-sdk"]
    assert any(s.operator == "<" for s in rerun_req.specifier), "rerun-sdk needs an upper bound on the minor"
    installed = version("rerun-sdk")
    assert rerun_req.specifier.contains(installed), (
        f"rerun-sdk {installed} is installed, outside the tested range {rerun_req.specifier} of pyproject.toml: "
        "its .rrd reader is untested; install with `pip install -c constraints.txt -e '.[test]'`"
    )


# -- writers that cannot clobber or vanish ------------------------------------------------------


def _episode_cmd(out, *extra, blocks=1):
    return [
        sys.executable,
        "-m",
        "sims.cli.main",
        "episode",
        "--blocks",
        str(blocks),
        "--block-duration",
        "4",
        "--schedule",
        "fixed:assist_as_needed,active",
        "--out",
        str(out),
        *extra,
    ]


def _wait_for_blocks(proc, side, n, err_path, timeout=90.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if side.exists() and side.read_text().count("\n") >= n:
            return
        if proc.poll() is not None:
            pytest.fail(f"episode ended early: {err_path.read_text()}")
        time.sleep(0.05)
    pytest.fail(f"no {n} finished blocks within {timeout} s")


def test_a_recording_is_not_replaced_unless_asked(tmp_path):
    from sims.recording.guard import RecordingError

    path = tmp_path / "ep.rrd"
    cfg = EpisodeConfig(blocks=1, block_duration=BLOCK_S, schedule=FixedSchedule("transparent", "active"))
    run_episode(cfg, recording=path)
    before = path.read_bytes()
    with pytest.raises(RecordingError, match=r"ep\.rrd: a recording is already there .*replace=True"):
        run_episode(cfg, recording=path)
    assert path.read_bytes() == before and len(load_transitions(path)) == 1
    run_episode(cfg, recording=path, replace_recording=True)
    assert len(load_transitions(path)) == 1
    # the command line: refused without --force, replaced with it, saying so
    proc = subprocess.run(_episode_cmd(path), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "--out" in proc.stderr and "pass --force" in proc.stderr
    proc = subprocess.run(_episode_cmd(path, "--force"), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert f"replacing the recording {path}" in proc.stdout


def test_a_second_writer_of_the_same_file_is_refused(tmp_path):
    from sims.recording.guard import RecordingError
    from sims.recording.lock import lock_path
    from sims.recording.recorder import EpisodeRecorder

    path = tmp_path / "busy.rrd"
    with EpisodeRecorder(path, recording_id="a", metadata={}) as first:
        with pytest.raises(RecordingError, match=rf"busy\.rrd: another process \(pid {os.getpid()}\) is writing"):
            EpisodeRecorder(path, recording_id="b", metadata={}, replace=True)
        assert lock_path(path).exists() and first.blocks_written == 0
    assert not lock_path(path).exists()
    # two processes with the same --out: the second one is refused in one line, the first goes on
    err_path = tmp_path / "first.err"
    with open(err_path, "wb") as err:
        first_proc = subprocess.Popen(_episode_cmd(path, "--force", blocks=500), stdout=subprocess.DEVNULL, stderr=err)
    try:
        _wait_for_blocks(first_proc, sidecar_path(path), 1, err_path)
        second = subprocess.run(_episode_cmd(path, "--force"), capture_output=True, text=True, timeout=300)
        assert first_proc.poll() is None, "the first episode should still be running"
        assert second.returncode == 2, second.stderr
        assert second.stderr.count("\n") == 1, second.stderr
        assert f"another process (pid {first_proc.pid}) is writing" in second.stderr
    finally:
        first_proc.kill()
        first_proc.wait()
    with pytest.warns(IncompleteInputWarning):
        table = load_transitions(path)
    assert list(table.block) == list(range(len(table))) and len(table) >= 1
    assert (table.a1 == 1).all()  # the first episode's rows only (assist_as_needed)


def test_a_recording_deleted_mid_run_is_an_error(tmp_path):
    folder = tmp_path / "out"
    path = folder / "ep.rrd"
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "wb") as err:
        proc = subprocess.Popen(_episode_cmd(path, blocks=3), stdout=subprocess.PIPE, stderr=err)
    try:
        _wait_for_blocks(proc, sidecar_path(path), 1, err_path)
        shutil.rmtree(folder)
        out, _ = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = without_compile_notice(err_path.read_text())
    assert proc.returncode != 0, (out, err)
    assert b"recording: " not in out
    assert err.count("\n") == 1 and "ep.rrd: the recording is gone after its last flush" in err
    assert "3 blocks are lost" in err


def _tmpfs(where, size):
    """Mount a tiny tmpfs (root only); returns whether it worked."""
    where.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)]).returncode == 0


def test_disk_full_and_read_only_end_in_one_line(tmp_path):
    from sims.recording.guard import RecordingError
    from sims.recording.recorder import EpisodeRecorder

    tiny = tmp_path / "tiny"
    if not _tmpfs(tiny, "400k"):
        pytest.skip("needs root to mount a small tmpfs")
    try:
        path = tiny / "ep.rrd"
        proc = subprocess.run(_episode_cmd(path, blocks=3), capture_output=True, text=True, timeout=300)
        assert proc.returncode == 2, proc.stderr
        assert without_compile_notice(proc.stderr).count("\n") == 1, proc.stderr
        assert "no space left on device" in proc.stderr.lower() and "stay readable" in proc.stderr
        assert "RuntimeError" not in proc.stderr and "\x1b[" not in proc.stderr
        n = int(proc.stderr.split("; the ")[-1].split(" block")[0])
        table, said = _load_warned(path)
        assert len(table) == n and said and str(path) in said[0]  # the flushed blocks read back, said so
        subprocess.run(["mount", "-o", "remount,ro", str(tiny)], check=True)
        with pytest.raises(RecordingError, match=r"ro\.rrd: cannot create the recording \(Read-only file system\)"):
            EpisodeRecorder(tiny / "ro.rrd", recording_id="x", metadata={})
    finally:
        subprocess.run(["umount", str(tiny)])


def test_the_stored_spec_reads_back_even_from_a_cut_recording(recorded, tmp_path):
    from high_layer.spec import camdp_from_dict, load_camdp
    from sims.designs import DESIGNS
    from sims.recording.reader import recording_spec

    path, _ = recorded
    shipped = load_camdp(DESIGNS["nihss"].spec_path)
    assert camdp_from_dict(recording_spec(path)).sizes == shipped.sizes
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 3])
    assert camdp_from_dict(recording_spec(cut)).labels == shipped.labels
    garbage = tmp_path / "g.rrd"
    garbage.write_bytes(b"nope" * 10)
    assert recording_spec(garbage) is None
