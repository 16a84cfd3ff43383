"""No process-wide side effects of the recording: the environment is left alone, Rerun's Rust log
lines stay off our stderr while we write or read, other output passes, a user's RUST_LOG is obeyed."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from sims.recording.native_log import NativeStderr, is_rerun_line

#: A line as Rerun's Rust logger prints it (ANSI colours and all).
RUST_LINE = (
    b"\x1b[2m2026-12-15T07:08:41.234509Z\x1b[0m \x1b[33m WARN\x1b[0m \x1b[2mre_log_encoding::rrd::decoder\x1b[0m"
    b"\x1b[2m:\x1b[0m Ignoring the incomplete last message of a truncated RRD\n"
)


def _python(code: str, *, rust_log: str | None = None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    if rust_log is not None:
        env["RUST_LOG"] = rust_log
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, env=env, timeout=300
    )


def test_importing_the_recording_leaves_the_environment_as_it_was():
    proc = _python(
        """
        import os
        before = dict(os.environ)
        import sims.recording, sims.recording.writer, sims.recording.recorder, sims.recording.reader
        import sims.trial.recording, sims.episode.loop, sims.cli.main
        assert dict(os.environ) == before, sorted(set(os.environ.items()) ^ set(before.items()))
        print("RUST_LOG" in os.environ)
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"


def test_is_rerun_line():
    from sims.recording.native_log import _ANSI

    assert is_rerun_line(_ANSI.sub(b"", RUST_LINE).decode().strip())
    assert is_rerun_line("2026-12-15T07:08:41Z ERROR re_sdk::recording_stream: Failed to flush")
    assert not is_rerun_line("WARN: my own program's line")
    assert not is_rerun_line("2026-12-15T07:08:41Z ERROR polars::io: not Rerun")


@pytest.mark.parametrize("rust_log", [None, "warn"])
def test_a_window_keeps_rerun_lines_and_passes_the_rest_on(rust_log):
    proc = _python(
        f"""
        import os, sys
        from sims.recording.native_log import NativeStderr
        w = NativeStderr()
        w.open()
        os.write(2, {RUST_LINE!r})
        os.write(2, b"another thread's line\\n")
        print("python's own line", file=sys.stderr)
        w.close()
        print(len(w.lines), w.lines[0])
        """,
        rust_log=rust_log,
    )
    assert proc.returncode == 0, proc.stderr
    assert "another thread's line" in proc.stderr and "python's own line" in proc.stderr
    assert proc.stdout.startswith("1 ") and "Ignoring the incomplete last message" in proc.stdout
    said = "Ignoring the incomplete" in proc.stderr
    assert said == (rust_log is not None)  # passed on only when the user asked for Rust's logs


def test_windows_nest_and_reopen():
    outer = NativeStderr()
    with outer:
        with NativeStderr() as inner:
            os.write(2, RUST_LINE)
        os.write(2, RUST_LINE)
        outer.open()  # already open: nothing happens
    assert len(inner.lines) == 1 and len(outer.lines) == 1 and not outer.is_open
    outer.close()  # already closed: nothing happens


def _cut_recording(tmp: str) -> str:
    return f"""
        import os, pathlib
        from sims.recording.writer import RrdWriter
        import rerun as rr
        path = pathlib.Path({tmp!r}) / "r.rrd"
        with RrdWriter(path, application_id="t", recording_id="t") as w:
            for k in range(50):
                w.stream.log("/x", rr.TextDocument("row %d " % k * 50))
                w.flush()
        cut = path.with_name("cut.rrd")
        cut.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])
    """


@pytest.mark.parametrize("rust_log", [None, "warn"])
def test_reading_a_cut_recording_keeps_rerun_lines_off_stderr_unless_asked(tmp_path, rust_log):
    proc = _python(
        _cut_recording(str(tmp_path))
        + """
        from sims.recording.reader import read_store
        sink = []
        read_store(cut, sink=sink)
        print(len(sink), sink[0] if sink else "")
        """,
        rust_log=rust_log,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Ignoring the incomplete last message" in proc.stdout  # Rerun did print it: it was caught
    assert ("re_log_encoding" in proc.stderr) == (rust_log is not None), proc.stderr


def test_rerun_prints_the_line_when_nobody_catches_it(tmp_path):
    """The control of the test above: without our window the same read prints Rerun's line (so the
    window, not a quiet logger, is what keeps it off the terminal)."""
    proc = _python(
        _cut_recording(str(tmp_path))
        + """
        from rerun.chunk import RrdReader
        import warnings
        warnings.simplefilter("ignore")
        RrdReader(cut).stream().collect()
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert "re_log_encoding" in proc.stderr and "Ignoring the incomplete last message" in proc.stderr
