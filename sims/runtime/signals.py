"""Stopping a study: Ctrl-C (SIGINT) and SIGTERM end it at once, in one line, finished tasks kept.

:func:`stop_on_signals` makes both signals raise :class:`Interrupted` (a :class:`KeyboardInterrupt`)
in the main thread. :func:`sims.runtime.tasks.run_tasks` records every result that has arrived
before the exception goes on, :func:`sims.runtime.executors.process_pool` stops its workers without
waiting for the tasks they run, and the ``camdp`` command prints one line and ends the process at
once (it does not wait for a Dask client or a pool to shut down). The worker processes of a local
pool never see the terminal's Ctrl-C (:func:`sims.runtime.executors.process_pool` starts them with
SIGINT blocked), so no worker prints a traceback of its own; they end with their parent.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType
from typing import Any, Final

__all__ = ["STOP_SIGNALS", "Interrupted", "exit_status", "interruption_of", "stop_on_signals"]

#: The signals that stop a study.
STOP_SIGNALS: Final = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """A stop signal arrived; ``signum`` says which (``signal.SIGINT`` or ``signal.SIGTERM``)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)

    @property
    def name(self) -> str:
        """``"SIGINT"`` or ``"SIGTERM"``."""
        return signal.Signals(self.signum).name


def exit_status(exc: KeyboardInterrupt) -> int:
    """The shell's status of a process ended by the signal behind ``exc``: ``128 + signum`` (130 for Ctrl-C)."""
    return 128 + (exc.signum if isinstance(exc, Interrupted) else int(signal.SIGINT))


def interruption_of(exc: BaseException) -> KeyboardInterrupt | None:
    """The stop signal behind ``exc``, if its chain of causes holds one; else None.

    A signal that arrives while a C extension initializes (``import mujoco`` in the first second of a
    command) raises :class:`Interrupted` inside the extension's init, and Python reports it as
    ``ImportError: initialization failed`` caused by it: an interruption all the same.
    """
    seen: set[int] = set()
    cur: BaseException | None = exc
    while cur is not None and id(cur) not in seen:
        if isinstance(cur, KeyboardInterrupt):
            return cur
        seen.add(id(cur))
        cur = cur.__cause__ or cur.__context__
    return None


def _raise(signum: int, frame: FrameType | None) -> None:
    raise Interrupted(signum)


@contextlib.contextmanager
def stop_on_signals(*, ignore_after_stop: bool = False) -> Iterator[None]:
    """While the block runs, SIGINT and SIGTERM raise :class:`Interrupted` in the main thread.

    A signal the process was started with ignored (``nohup``, a background job) stays ignored. Off
    the main thread (where Python cannot install handlers) the block runs unchanged. The previous
    handlers are restored at the end; with ``ignore_after_stop``, a block ended by a stop signal
    leaves both signals ignored instead (a second Ctrl-C while the process winds down then cannot
    interrupt the one line that reports the first; the caller ends the process or restores them).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved: dict[signal.Signals, Any] = {}
    stopped = False
    try:
        for sig in STOP_SIGNALS:
            old = signal.getsignal(sig)
            if old is signal.SIG_IGN:
                continue
            saved[sig] = old
            signal.signal(sig, _raise)
        yield
    except Interrupted:
        stopped = True
        raise
    finally:
        for sig, old in saved.items():
            signal.signal(sig, signal.SIG_IGN if stopped and ignore_after_stop else old)
