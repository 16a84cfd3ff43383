"""Running a study's tasks on any :class:`concurrent.futures.Executor`, with retry and resume.

A *task* is a picklable ``(key, fn, payload)``; ``fn(payload)`` runs on a worker and returns a
JSON-ready dict. The client (this process) records each result in the directory's
:class:`~sims.runtime.store.ResultStore` (one atomically written file per task, and a manifest
with each task's status, attempts, error and result digest). A study interrupted at any point
therefore resumes by skipping every task whose result is there and matches its digest; a result
that does not (edited, copied from another task, truncated) or that the manifest does not list is
computed again.

Bounded cost: tasks are pulled lazily from any iterable, at most ``max_in_flight`` at a time.

Failures: a task whose ``fn`` raises (or whose worker dies) is reported and resubmitted up to
``retries`` more times (unless the executor itself is broken, as a process pool is after a worker
was killed; Dask reschedules such tasks on its own), except for errors that the same
deterministic inputs would raise again (:class:`ValueError`, :class:`TypeError`), which fail at
once. Other tasks' results are kept either way; the failed ones are listed in the manifest and in
the returned outcomes.

Dask: pass ``distributed.Client(address).get_executor(pure=False)`` -- with Dask's default
``pure=True`` a resubmitted task would be deduplicated into the failed one. With every worker (or
the scheduler) gone for ``lost_timeout`` seconds, :class:`TasksLostError` ends the run in one line,
finished results kept. Local process pools: give the workers :func:`exit_with_parent` as
initializer so that they end with the parent, even after ``kill -9``.
"""

from __future__ import annotations

import os
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, Future, wait
from dataclasses import dataclass
from typing import Any, Final

from tqdm.auto import tqdm

from sims.errors import SimsError
from sims.runtime.store import JsonResult, ResultStore, TaskOutcome

__all__ = [
    "Task",
    "TaskOutcome",
    "TasksLostError",
    "exit_with_parent",
    "run_tasks",
]

#: Errors a deterministic task would raise again: never retried.
NON_RETRYABLE: Final = (ValueError, TypeError)


@dataclass(frozen=True)
class Task:
    """One unit of work.

    Attributes
    ----------
    key : str
        Unique, file-name safe (``/`` makes sub-folders), e.g. ``"explore/0003"``.
    fn : callable
        Module-level function ``fn(payload)`` returning a JSON-ready dict or a typed result with
        ``to_json()`` (:class:`~sims.runtime.store.JsonResult`); picklable for process pools and Dask.
    payload : object
        Its picklable argument.
    """

    key: str
    fn: Callable[[Any], dict[str, Any] | JsonResult]
    payload: Any


def _describe(exc: BaseException) -> str:
    last = traceback.format_exception_only(type(exc), exc)[-1].strip()
    return last.splitlines()[0] if last else type(exc).__name__


class TasksLostError(SimsError):
    """The executor lost its workers (or its scheduler): no task can finish; finished results are kept."""


def exit_with_parent(parent_pid: int, interval: float = 0.5) -> None:
    """Worker initializer: end this worker process as soon as its parent is gone.

    A watchdog thread compares :func:`os.getppid` with ``parent_pid`` every ``interval`` seconds
    and calls :func:`os._exit` when they differ (the parent died, even by ``kill -9``, and the
    worker was re-parented), so no worker computes on as an orphan. Pass it as
    ``ProcessPoolExecutor(..., initializer=exit_with_parent, initargs=(os.getpid(),))``.
    """

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(interval)
        os._exit(1)

    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _live_workers(executor: Executor) -> int | None:
    """Workers a Dask executor's client last heard of (None when not Dask); 0 when the scheduler is gone.

    Reads the client's own state, refreshed in the background every few seconds: no call that could
    block on a lost scheduler.
    """
    client = getattr(executor, "_client", None)
    if client is None:
        return None
    if getattr(client, "status", "running") != "running":  # "connecting" (scheduler lost), "closed"
        return 0
    identity = getattr(client, "_scheduler_identity", None)
    workers = identity.get("workers") if isinstance(identity, dict) else None
    return len(workers) if isinstance(workers, dict) else None


def run_tasks(
    executor: Executor,
    tasks: Iterable[Task],
    store: ResultStore,
    *,
    retries: int = 1,
    progress: bool = True,
    desc: str = "episodes",
    on_event: Callable[[str], None] | None = None,
    total: int | None = None,
    max_in_flight: int = 64,
    lost_timeout: float = 60.0,
    poll: float = 1.0,
) -> list[TaskOutcome]:
    """Run the unfinished tasks on ``executor``; skip finished ones; retry failures.

    Tasks are pulled from ``tasks`` lazily and at most ``max_in_flight`` run at once, so memory and
    start-up time do not grow with the number of tasks (a generator of a billion tasks starts at
    once).

    Parameters
    ----------
    executor : concurrent.futures.Executor
        A process pool, a thread pool or a Dask ``ClientExecutor`` (``pure=False``).
    tasks : iterable of Task
        Keys must be unique.
    store : ResultStore
    retries : int
        Extra attempts for a task that raised a retryable error.
    progress : bool
        Show a tqdm progress bar (on stderr).
    desc : str
        Label of the progress bar.
    on_event : callable, optional
        Called with a one-line message for every failure, retry and recomputed result (the CLI
        prints them).
    total : int, optional
        Number of tasks, for the progress bar (default ``len(tasks)`` when it has one).
    max_in_flight : int
        Most tasks submitted and not finished at once.
    lost_timeout : float
        Seconds a Dask executor may have no worker (or no scheduler) while tasks wait before
        :class:`TasksLostError` is raised.
    poll : float
        Seconds between liveness checks while waiting.

    Returns
    -------
    list of TaskOutcome
        In the order of ``tasks``.

    Raises
    ------
    TasksLostError
        If the executor's workers or scheduler are gone (results finished before are kept: run again
        with resume). :class:`~sims.runtime.store.StateError` for a result path that leaves the directory.
    """
    if max_in_flight < 1:
        raise ValueError(f"max_in_flight: must be >= 1, got {max_in_flight}")
    if total is None and isinstance(tasks, Sequence):
        total = len(tasks)
    outcomes: dict[str, TaskOutcome] = {}
    order: list[str] = []
    source: Iterator[Task] = iter(tasks)
    bar = tqdm(total=total, desc=desc, disable=not progress, leave=False)
    running: dict[Future[dict[str, Any] | JsonResult], tuple[Task, int, float]] = {}

    def note(msg: str) -> None:
        if on_event is not None:
            on_event(msg)

    def submit(task: Task, attempt: int) -> None:
        running[executor.submit(task.fn, task.payload)] = (task, attempt, time.perf_counter())

    def refill() -> None:
        """Submit pulled tasks until ``max_in_flight`` run (finished ones are skipped)."""
        while len(running) < max_in_flight:
            task = next(source, None)
            if task is None:
                return
            if task.key in outcomes or any(t.key == task.key for t, _, _ in running.values()):
                raise ValueError(f"run_tasks: task keys must be unique ({task.key!r} twice)")
            order.append(task.key)
            state = store.status(task.key)
            if state == "done":
                outcomes[task.key] = TaskOutcome(task.key, "skipped", 0)
                bar.update(1)
                continue
            if state == "mismatch":
                changed = store.result_path(task.key)
                note(f"{task.key}: {changed} does not match its digest in the manifest; running it again")
            submit(task, 1)

    def harvest() -> None:
        """On an interruption, keep every result that already arrived."""
        for fut in [f for f in running if f.done() and not f.cancelled() and f.exception() is None]:
            task, attempt, t0 = running.pop(fut)
            store.record(task.key, fut.result(), TaskOutcome(task.key, "ok", attempt, None, time.perf_counter() - t0))

    def failure(fut: Future[dict[str, Any] | JsonResult]) -> BaseException | None:
        if fut.cancelled():
            return CancelledError()
        return fut.exception()

    no_workers_since: float | None = None
    try:
        refill()
        while running:
            finished, _ = wait(list(running), timeout=poll, return_when=FIRST_COMPLETED)
            if not finished:
                live = _live_workers(executor)
                if live == 0:
                    no_workers_since = no_workers_since or time.monotonic()
                    if time.monotonic() - no_workers_since >= lost_timeout:
                        raise TasksLostError(
                            f"{desc}: no worker (or no scheduler) for {lost_timeout:g} s with {len(running)} "
                            f"task(s) waiting; the finished results are kept in {store.directory}: start workers "
                            "and run again with --resume"
                        )
                else:
                    no_workers_since = None
                continue
            no_workers_since = None
            if all(f.cancelled() for f in finished) and _live_workers(executor) == 0:
                raise TasksLostError(
                    f"{desc}: the scheduler cancelled the running tasks (scheduler or workers gone); the finished "
                    f"results are kept in {store.directory}: run again with --resume"
                )
            # successes first, so that an interruption raised by another task loses none of them
            for fut in sorted(finished, key=lambda f: failure(f) is not None):
                task, attempt, t0 = running.pop(fut)
                seconds = time.perf_counter() - t0
                exc = failure(fut)
                if exc is not None and not isinstance(exc, Exception):  # KeyboardInterrupt in a worker thread
                    raise exc
                if exc is not None:  # a worker's error, or the worker itself died, or a lost task
                    msg = _describe(exc) if not isinstance(exc, CancelledError) else "cancelled by the executor"
                    if attempt <= retries and not isinstance(exc, NON_RETRYABLE):
                        try:
                            submit(task, attempt + 1)
                        except RuntimeError as broken:  # e.g. BrokenProcessPool: a worker died, no retry possible
                            msg = f"{msg}; retry impossible ({_describe(broken)})"
                        else:
                            note(f"{task.key}: failed ({msg}); retrying (attempt {attempt + 1})")
                            continue
                    note(f"{task.key}: failed after {attempt} attempt(s): {msg}")
                    outcome = TaskOutcome(task.key, "failed", attempt, msg, seconds)
                    store.record(task.key, None, outcome)
                else:
                    outcome = TaskOutcome(task.key, "ok", attempt, None, seconds)
                    store.record(task.key, fut.result(), outcome)
                outcomes[task.key] = outcome
                bar.update(1)
            refill()
    except BaseException:  # KeyboardInterrupt, SystemExit, lost workers: record what finished, then stop
        harvest()
        raise
    finally:
        for fut in running:
            fut.cancel()
        bar.close()
    return [outcomes[k] for k in order]
