"""The one writer of ``.rrd`` files: a Rerun stream saved to a file under the project's guards.

Every recording the project writes goes through :class:`RrdWriter`: the episode recorder
(:mod:`sims.recording.recorder`) and the trial recording (:mod:`sims.trial.recording`). A writer

- holds an exclusive lock ``<file>.lock`` (:mod:`sims.recording.lock`) from creation to close, so a
  second process given the same file is refused in one line naming the holder's pid;
- replaces an existing recording (or its sidecar) only when asked
  (:func:`sims.recording.guard.check_recording_target`);
- bounds every flush by :data:`FLUSH_TIMEOUT`;
- keeps Rerun's Rust log lines off the terminal without touching the environment: fd 2 is captured
  (:class:`sims.recording.native_log.NativeStderr`) from the first use of :attr:`RrdWriter.stream`
  until the flush that writes what was sent, which covers Rerun's background file writer;
- turns a failed write (disk full, read-only file system, folder deleted) into one
  :class:`~sims.recording.guard.RecordingError` line naming the file and what stays readable, in
  the owner's words (``contents``: ``"3 blocks"``);
- checks in :meth:`RrdWriter.close`, after the last flush, that the file is still its own (same
  inode) and whole (:func:`sims.recording.framing.scan_rrd`), else raises naming what was lost.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any, Final, NoReturn

import rerun as rr

from sims.recording.framing import RrdFramingError, scan_rrd
from sims.recording.guard import RecordingError, check_recording_target, write_failure
from sims.recording.lock import acquire_lock, lock_path, release_lock
from sims.recording.native_log import NativeStderr, native_stderr_captured

__all__ = ["FLUSH_TIMEOUT", "RrdWriter"]

#: Longest wait, s, for Rerun's file writer to take what was sent (a normal flush takes
#: milliseconds). When the disk fills, rerun-sdk 0.46's writer thread can stop without answering,
#: and an unbounded flush (or the disconnect that follows, or the interpreter's exit) would then
#: wait forever.
FLUSH_TIMEOUT: Final = 10.0


def _within(seconds: float, call: Callable[[], object]) -> None:
    """Run ``call`` in a helper thread; raise what it raised, or :class:`TimeoutError` after ``seconds``.

    rerun-sdk 0.46's ``save`` writes the stream's start (and the default blueprint) and waits for
    its file writer without a timeout; when the disk fills during that write the writer can stop
    without answering, and ``save`` then never returns (seen about one time in four on an almost
    full tmpfs). Rerun releases the GIL while it waits, so the caller can give up: the helper
    thread is a daemon and stays blocked, and the process should end soon after (the console
    command ends it at once, see ``RecordingError.writer_stopped``).
    """
    done = threading.Event()
    raised: list[BaseException] = []

    def run() -> None:
        try:
            call()
        except BaseException as exc:  # handed to the caller's thread
            raised.append(exc)
        finally:
            done.set()

    threading.Thread(target=run, name="rrd-writer-open", daemon=True).start()
    if not done.wait(seconds):
        raise TimeoutError(f"Rerun's file writer did not answer within {seconds:g} s")
    if raised:
        raise raised[0]


class RrdWriter:
    """Writes one ``.rrd`` file through a Rerun recording stream; see the module docstring.

    Parameters
    ----------
    path : path-like
        The ``.rrd`` file; its folder is created.
    application_id, recording_id : str
        Rerun's ids of the recording (the recording id is deterministic, e.g. ``"trial-seed-3"``).
    blueprint : rerun.blueprint.Blueprint, optional
        The default viewer layout stored in the file.
    replace : bool
        Replace an existing recording (and its sidecar); by default they are an error.
    contents : callable, optional
        Returns what the file holds so far, counted, for messages (``"3 blocks"``); default
        ``"data"``.
    redo : str
        What to do when the file was lost, for that message.

    Raises
    ------
    RecordingError
        If another process writes the same file, a recording is there and ``replace`` is false, or
        the file cannot be created.

    Notes
    -----
    Use as a context manager, or call :meth:`close`. Not thread-safe. Library code: prints nothing.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        application_id: str,
        recording_id: str,
        blueprint: Any | None = None,
        replace: bool = False,
        contents: Callable[[], str] | None = None,
        redo: str = "write it again",
    ) -> None:
        self.path = Path(path)
        self._contents = contents or (lambda: "data")
        self._redo = redo
        self._failed: str | None = None
        self._closed = False
        self._stderr = NativeStderr()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._lock = acquire_lock(
                lock_path(self.path),
                error=RecordingError,
                refusal=f"{self.path}: another process (pid {{pid}}) is writing this recording; "
                "wait for it or choose another file",
            )
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot create the recording ({exc.strerror or exc})") from None
        try:
            check_recording_target(self.path, replace=replace)
            self._rec = rr.RecordingStream(application_id, recording_id=recording_id, send_properties=False)
            with native_stderr_captured():
                _within(FLUSH_TIMEOUT, lambda: self._rec.save(self.path, default_blueprint=blueprint))
            self._inode = os.stat(self.path).st_ino
        except RecordingError:
            release_lock(lock_path(self.path), self._lock)
            raise
        except (OSError, RuntimeError) as exc:
            release_lock(lock_path(self.path), self._lock)
            error = RecordingError(f"{self.path}: cannot create the recording ({write_failure(self.path, exc)})")
            error.writer_stopped = isinstance(exc, TimeoutError | RuntimeError)
            raise error from None

    @property
    def stream(self) -> rr.RecordingStream:
        """The Rerun stream to log to; fd 2 is captured from now until the next :meth:`flush`.

        Raises
        ------
        RecordingError
            If a write already failed (nothing more can be recorded).
        """
        if self._failed is not None:
            raise RecordingError(self._failed)
        self._stderr.open()
        return self._rec

    @property
    def failed(self) -> bool:
        """Whether a write failed (the error was raised; :meth:`close` then only releases the lock)."""
        return self._failed is not None

    def flush(self) -> None:
        """Write what was sent to the file (at most :data:`FLUSH_TIMEOUT` s) and give fd 2 back.

        Raises
        ------
        RecordingError
            If the write fails (disk full, read-only, folder deleted): what was flushed before stays
            readable.
        """
        if self._failed is not None:
            raise RecordingError(self._failed)
        try:
            with self._stderr:
                self._rec.flush(timeout_sec=FLUSH_TIMEOUT)
        except (RuntimeError, OSError) as exc:
            self.fail(self.path, exc)

    def fail(self, what: Path, exc: BaseException) -> NoReturn:
        """Record that writing ``what`` (the file, or a sidecar of its owner) failed, and raise that.

        Raises
        ------
        RecordingError
            Always: ``"<what>: cannot write the recording (<why>); the <contents> flushed before
            stay readable, the rest is not recorded"``. Its ``writer_stopped`` is true when Rerun's
            file writer itself failed.
        """
        self._failed = (
            f"{what}: cannot write the recording ({write_failure(what, exc)}); "
            f"the {self._contents()} flushed before stay readable, the rest is not recorded"
        )
        error = RecordingError(self._failed)
        # Rerun's writer thread is gone: its exit hook may then wait forever (see FLUSH_TIMEOUT); the
        # command line ends such a process at once after its one-line message.
        error.writer_stopped = isinstance(exc, RuntimeError)
        raise error from None

    def close(self) -> None:
        """Flush, write Rerun's footer, release the lock and check that the file is whole (idempotent).

        Raises
        ------
        RecordingError
            If the last flush fails, or afterwards the file is missing, not whole, or not this
            writer's (removed or replaced while written): the message names what was lost. Not
            raised again after a write already failed.
        """
        if self._closed:
            return
        self._closed = True
        failure: BaseException | None = None
        try:
            with self._stderr:
                if self._failed is None:  # after a failed write the writer is gone: disconnect would wait forever
                    self._rec.flush(timeout_sec=FLUSH_TIMEOUT)
                    self._rec.disconnect()
        except (RuntimeError, OSError) as exc:
            failure = exc
        finally:
            release_lock(lock_path(self.path), self._lock)
        if self._failed is not None:
            return
        if failure is not None:
            self.fail(self.path, failure)
        self._check_whole()

    def _check_whole(self) -> None:
        """After the last flush: the file is still this writer's, and whole."""
        try:
            st = os.stat(self.path)
        except OSError:
            raise RecordingError(
                f"{self.path}: the recording is gone after its last flush (file or folder removed while it was "
                f"written): its {self._contents()} are lost; {self._redo}"
            ) from None
        if st.st_ino != self._inode:
            raise RecordingError(
                f"{self.path}: the file was replaced by another while it was written: its {self._contents()} are lost"
            )
        try:
            state: str = scan_rrd(self.path).state
        except RrdFramingError:
            state = "not an .rrd file"
        if state != "whole":
            # Rerun's flush can report success although its writer thread failed: say why if the disk tells
            why = write_failure(self.path, RuntimeError(""))
            cause = f": {why}" if why in ("no space left on device", "read-only file system") else ""
            raise RecordingError(
                f"{self.path}: the recording is not whole after its last flush ({state}{cause}); "
                f"its {self._contents()} may not all read back"
            )

    def __enter__(self) -> RrdWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is None:
            self.close()
            return
        with contextlib.suppress(RecordingError):  # the exception in flight says what went wrong
            self.close()
