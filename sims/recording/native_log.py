"""Keeping Rerun's native log lines (Rust, ANSI-coloured, written to file descriptor 2) off the terminal.

Rerun reports through the Rust ``log`` crate straight to fd 2, past Python's ``sys.stderr``: a
truncated file read by 0.46 prints ``WARN re_log_encoding ... Ignoring the incomplete last
message``, a full disk ``ERROR re_log_encoding::rrd::file_sink: Failed to write``. The project says
what happened in its own words instead.

Rerun reads ``RUST_LOG`` once, when ``rerun_bindings`` is first imported, and has no Python call to
change its log filter afterwards (``re_log::setup_logging_with_filter`` in the module's init; the
default filter is ``warn``). Setting ``RUST_LOG`` would therefore change the whole process (and
every child it starts) for good, so nothing here touches the environment. Instead, fd 2 is sent to
a temporary file only while the project itself talks to Rerun: a :class:`NativeStderr` window (the
writer keeps one open from its first send of data until the flush that writes it, which covers
the file writer's background thread; the reader opens one per read). When a window closes:

- Rerun's lines (``<time> LEVEL re_...``) are kept for the caller's own message and not printed,
  unless the user set ``RUST_LOG``: then they asked for Rust's logs, and the lines are passed on;
- every other line (another thread's output, Python's own stderr) is passed on to fd 2 as it was.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from collections.abc import Iterator
from typing import IO, Final

__all__ = ["NativeStderr", "is_rerun_line", "native_stderr_captured"]

_ANSI: Final = re.compile(rb"\x1b\[[0-9;]*[A-Za-z]")
#: A line of Rerun's Rust logger once ANSI codes are stripped: ``2026-12-15T07:08:41.23Z ERROR re_sdk...: ...``.
_RERUN_LINE: Final = re.compile(r"^\S+\s+(ERROR|WARN|INFO|DEBUG|TRACE)\s+(re_|rerun)")


def is_rerun_line(line: str) -> bool:
    """Whether an (ANSI-stripped) line comes from Rerun's Rust logger."""
    return _RERUN_LINE.match(line) is not None


class NativeStderr:
    """A window during which file descriptor 2 goes to a temporary file; see the module docstring.

    Parameters
    ----------
    sink : list of str, optional
        Where Rerun's captured lines (ANSI stripped, blank lines dropped) are appended when the
        window closes; a new list by default (:class:`lines <sims.recording.native_log.NativeStderr>`).

    Notes
    -----
    :meth:`open` on an open window and :meth:`close` on a closed one do nothing. Windows nest (an
    inner one saves and restores what the outer one installed). Not thread-safe.
    """

    def __init__(self, sink: list[str] | None = None) -> None:
        self.lines: list[str] = [] if sink is None else sink
        self._saved: int | None = None
        self._tmp: IO[bytes] | None = None

    @property
    def is_open(self) -> bool:
        """Whether fd 2 is captured now."""
        return self._saved is not None

    def open(self) -> None:
        """Send fd 2 to a temporary file (nothing happens when there is no fd 2 to protect)."""
        if self._saved is not None:
            return
        _flush_python_stderr()
        try:
            saved = os.dup(2)
        except OSError:  # no fd 2 at all
            return
        try:
            tmp = tempfile.TemporaryFile()  # noqa: SIM115 (closed in close())
            os.dup2(tmp.fileno(), 2)
        except OSError:
            os.close(saved)
            return
        self._saved, self._tmp = saved, tmp

    def close(self) -> None:
        """Give fd 2 back, keep Rerun's lines in :class:`lines <.NativeStderr>` and pass every other line on."""
        if self._saved is None or self._tmp is None:
            return
        _flush_python_stderr()
        saved, tmp = self._saved, self._tmp
        self._saved = self._tmp = None
        try:
            os.dup2(saved, 2)
        finally:
            os.close(saved)
        with tmp:
            tmp.seek(0)
            raw = tmp.read()
        user_wants_rust_logs = "RUST_LOG" in os.environ
        passed: list[bytes] = []
        for line in raw.splitlines(keepends=True):
            text = _ANSI.sub(b"", line).decode("utf-8", "replace").strip()
            if text and is_rerun_line(text):
                self.lines.append(text)
                if not user_wants_rust_logs:
                    continue
            passed.append(line)
        if passed:
            with contextlib.suppress(OSError):
                os.write(2, b"".join(passed))

    def __enter__(self) -> NativeStderr:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@contextlib.contextmanager
def native_stderr_captured(sink: list[str] | None = None) -> Iterator[list[str]]:
    """One :class:`NativeStderr` window around a block; yields the list Rerun's lines go to.

    Parameters
    ----------
    sink : list of str, optional
        Where Rerun's lines are appended when the block ends; a new list by default.
    """
    window = NativeStderr(sink)
    with window:
        yield window.lines


def _flush_python_stderr() -> None:
    with contextlib.suppress(AttributeError, OSError, ValueError):
        sys.stderr.flush()
