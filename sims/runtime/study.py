"""One study's run, start to end: the sequence the trial, the replication and the sensitivity study share.

:func:`run_study` opens (or resumes) the study's directory under its lock
(:func:`~sims.runtime.directory.open_study`), refuses one that cannot hold this study (another
study, another config, an input whose content changed: :func:`~sims.runtime.directory.check_resume`,
then the study's own check), lets the study fix what it must before its first task (``on_start``:
the trial's analysis plan), records the start in the manifest, and runs the tasks on the executor
(:func:`~sims.runtime.tasks.run_tasks`: lazily, resumed, retried; one thread in this process when no
executor is given). It yields a :class:`StudyRun` with the directory still locked, for the study to
collect its results and write its report; the lock is released when the block ends, however it
ends (a stop signal included, finished tasks kept).

A campaign runs phases (exploration, learning, evaluation), each its own task list, in one
directory: it uses :func:`~sims.runtime.directory.open_study` itself.

>>> with run_study("runs/x", study="trial", error=ValueError, config={"n": 2}, inputs={}, resume=False,
...                unit="course", tasks=[]) as run:  # doctest: +SKIP
...     print(len(run.outcomes), run.store.directory)
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

from sims.runtime.directory import check_resume, open_study, record_start
from sims.runtime.store import ResultStore, TaskOutcome
from sims.runtime.tasks import Task, run_tasks

__all__ = ["StudyRun", "run_study"]


@dataclass(frozen=True)
class StudyRun:
    """What :func:`run_study` ran.

    Attributes
    ----------
    store : ResultStore
        The directory's results and manifest (still locked inside the ``with`` block).
    outcomes : list of TaskOutcome
        One per task, in task order: ``ok``, ``skipped`` (finished in an earlier run) or ``failed``.
    wall_seconds : float
        Wall time of running the tasks, s.
    """

    store: ResultStore
    outcomes: list[TaskOutcome]
    wall_seconds: float


@contextlib.contextmanager
def run_study(
    out: str | os.PathLike[str],
    *,
    study: str,
    error: type[Exception],
    config: Mapping[str, Any],
    inputs: Mapping[str, Mapping[str, str]],
    resume: bool,
    unit: str,
    tasks: Iterable[Task],
    executor: Executor | None = None,
    check: Callable[[ResultStore], None] | None = None,
    on_start: Callable[[ResultStore], Mapping[str, Any]] | None = None,
    retries: int = 1,
    progress: bool = True,
    desc: str = "tasks",
    on_event: Callable[[str], None] | None = None,
    total: int | None = None,
) -> Iterator[StudyRun]:
    """Open or resume the study in ``out``, record its start, run its tasks; yield what ran, still locked.

    Parameters
    ----------
    out : path-like
        The study directory (created only once every check passed).
    study : str
        ``"trial"``, ``"replication"``, ``"sensitivity"``: the lock's name, the manifest's study and the
        word of the messages.
    error : type of Exception
        The study's error type, raised in one line naming the directory.
    config : mapping
        The study's configuration as recorded (JSON-ready); a resume must give the same.
    inputs : mapping
        The input files' digests (:func:`~sims.runtime.directory.input_digests`); a resume must find the
        same content.
    resume : bool
        Whether finished tasks of an earlier run may be reused (else a directory holding any is refused).
    unit : str
        What a task is, for the messages: ``"course"``, ``"patient"``.
    tasks : iterable of Task
        The study's tasks, pulled lazily.
    executor : Executor, optional
        Where the tasks run (a process pool, a Dask client's executor); default one thread here.
    check : callable, optional
        ``check(store)``: the study's own refusals, after the shared ones (under the lock, before
        anything is created).
    on_start : callable, optional
        ``on_start(store) -> mapping``: called under the lock once the checks passed, before the first
        task; what it returns is recorded in the manifest with the config (it may also write what the
        study fixes before any task runs, as the trial's analysis plan).
    retries, progress, desc, on_event, total
        As :func:`~sims.runtime.tasks.run_tasks`.

    Yields
    ------
    StudyRun
    """

    def checks(store: ResultStore) -> None:
        check_resume(store, config=config, inputs=inputs, resume=resume, error=error, unit=unit)
        if check is not None:
            check(store)

    with open_study(out, study=study, error=error, check=checks) as store:
        meta = dict(on_start(store)) if on_start is not None else {}
        record_start(store, config=config, inputs=inputs, **meta)
        t0 = time.perf_counter()
        with contextlib.ExitStack() as stack:
            ex = executor if executor is not None else stack.enter_context(ThreadPoolExecutor(1))
            outcomes = run_tasks(ex, tasks, store, retries=retries, progress=progress, desc=desc, on_event=on_event,
                                 total=total)  # fmt: skip
        yield StudyRun(store, outcomes, time.perf_counter() - t0)
