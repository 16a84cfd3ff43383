"""Running a virtual trial: one executor task per (patient, policy) course, resumable, then the report.

:func:`run_trial` draws the cohort (:func:`sims.campaign.episode.cohort`, on the trial's own seed
stream, and :func:`low_layer.patient.recovery.params.sample_recovery_params` per patient), makes one
:class:`~sims.campaign.tasks.Task` per course (:func:`sims.trial.course.run_course`), runs them on
any :class:`concurrent.futures.Executor` (a process pool or a Dask ``ClientExecutor``) through
:func:`sims.campaign.tasks.run_tasks` (retry, progress bar, one atomically written result file per
course in ``DIR/results/course/<policy>/<k>.json``, the manifest ``DIR/manifest.json``), and writes
the report (:mod:`sims.trial.report`) and the recording (:mod:`sims.trial.recording`). A trial
interrupted at any point resumes (``resume=True``) by skipping every course whose result exists;
resuming requires the same configuration.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from concurrent.futures import Executor, ThreadPoolExecutor
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from high_layer.spec import load_camdp
from sims.abstraction import Abstraction
from sims.campaign.store import ResultStore, TaskOutcome
from sims.campaign.tasks import Task, run_tasks
from sims.trial.config import TrialConfig, TrialError
from sims.trial.course import CourseTask, run_course, run_course_group
from sims.trial.policies import TrialPolicy, parse_policy, policy_key

__all__ = ["TrialResult", "course_key", "make_tasks", "run_trial", "trial_cohort"]


def course_key(policy: str, index: int) -> str:
    """Task key (and result path under ``DIR/results``) of one course."""
    return f"course/{policy_key(policy)}/{index:04d}"


def trial_cohort(config: TrialConfig) -> list[tuple[Any, Any]]:
    """The trial's patients: ``(PatientParams, RecoveryParams)`` for ``k = 0 .. patients - 1``.

    Patient ``k`` depends only on ``(seed, k)`` (not on the cohort size or the policies): body and
    impairment from :func:`sims.campaign.episode.cohort` on ``config.cohort_seed``, recovery
    parameters from :func:`low_layer.patient.recovery.params.sample_recovery_params` with the generator
    ``default_rng([cohort_seed, k, 1])`` (its documented default spread; every patient follows
    proportional recovery).
    """
    from low_layer.patient.recovery.params import sample_recovery_params
    from sims.campaign.episode import cohort

    people = cohort(config.patients, seed=config.cohort_seed, presets=config.presets, spread=config.spread)
    return [
        (p, sample_recovery_params(np.random.default_rng([config.cohort_seed, k, 1]), 1)[0])
        for k, p in enumerate(people)
    ]


def _policies(config: TrialConfig, given: Mapping[str, TrialPolicy] | None = None) -> dict[str, TrialPolicy]:
    """Every policy of the config: parsed from its name, or taken from ``given`` (by name)."""
    from sims.episode.designs import DESIGNS

    spec = load_camdp(config.spec or DESIGNS["nihss"].spec_path)
    shape = Abstraction().state_shape
    from sims.clinical.abstraction import PARTICIPATION_LABELS  # a clinical spec (sims.clinical) also fits

    if spec.state_shape != shape and tuple(spec.labels.S0) != PARTICIPATION_LABELS:
        raise TrialError(f"spec: state shape {spec.state_shape} differs from the abstraction's {shape}")
    keys: dict[str, str] = {}
    out: dict[str, TrialPolicy] = {}
    for name in config.policies:
        key = policy_key(name)
        if key in keys:
            raise TrialError(f"policies {keys[key]!r} and {name!r} map to the same key {key!r}")
        keys[key] = name
        out[name] = given[name] if given is not None and name in given else parse_policy(name, spec)
    return out


def make_tasks(config: TrialConfig, batch: int = 1, policies: Mapping[str, TrialPolicy] | None = None) -> list[Task]:
    """One task per (patient, policy) course, patient-major (so that early results are paired).

    ``policies`` gives the policy of some names of ``config.policies`` directly (see :func:`run_trial`).

    With ``batch > 1``, one task per ``batch`` consecutive courses, run in lockstep
    (:func:`~sims.trial.course.run_course_group`: their blocks go to ``low_layer.run_blocks`` together),
    keyed ``group/<first course>-<courses>``.
    """
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise TrialError(f"batch: must be an int >= 1, got {batch!r}")
    chosen = _policies(config, policies)
    tasks = []
    for k, (patient, recovery) in enumerate(trial_cohort(config)):
        for name, policy in chosen.items():
            tasks.append(Task(course_key(name, k), run_course, CourseTask(config, name, policy, k, patient, recovery)))
    if batch == 1:
        return tasks
    return [
        Task(
            f"group/{i:06d}-{len(tasks[i : i + batch]):04d}",
            run_course_group,
            [t.payload for t in tasks[i : i + batch]],
        )
        for i in range(0, len(tasks), batch)
    ]


def _collect(store: ResultStore, config: TrialConfig, tasks: list[Task]) -> dict[str, list[dict[str, Any] | None]]:
    """Per policy, the course results in patient order (None where a course or its group failed)."""
    found: dict[tuple[str, int], dict[str, Any]] = {}
    for task in tasks:
        if not store.done(task.key):
            continue
        result = store.load(task.key)
        payloads = task.payload if isinstance(task.payload, list) else [task.payload]
        courses = result["courses"] if isinstance(task.payload, list) else [result]
        for p, course in zip(payloads, courses, strict=True):
            found[(p.policy_name, p.index)] = course
    return {name: [found.get((name, k)) for k in range(config.patients)] for name in config.policies}


@dataclass(frozen=True, eq=False)
class TrialResult:
    """What a trial produced (also in ``DIR/trial.json``, ``DIR/summary.md``, plots, ``DIR/trial.rrd``).

    Attributes
    ----------
    directory : Path
    config : TrialConfig
    outcomes : list of TaskOutcome
        One per course: ``ok``, ``skipped`` (finished in an earlier run) or ``failed`` (with
        ``batch > 1``, each course of a group has the group's outcome, keyed by the course).
    courses : dict of str to list of (dict or None)
        Per policy, the course results in patient order (None for a course that failed).
    report : dict
        The content of ``trial.json``.
    recording : Path or None
    """

    directory: Path
    config: TrialConfig
    outcomes: list[TaskOutcome]
    courses: dict[str, list[dict[str, Any] | None]]
    report: dict[str, Any]
    recording: Path | None

    @property
    def failed(self) -> list[TaskOutcome]:
        """The courses that failed for good."""
        return [o for o in self.outcomes if o.status == "failed"]


def _check_manifest(store: ResultStore, config: TrialConfig, resume: bool, batch: int) -> None:
    existing = store.manifest.get("trial_config")
    if existing is None:
        if store.manifest["tasks"] and not resume:
            raise TrialError(f"{store.directory}: holds results of another run; pass --resume or use a new --out")
        return
    if not resume:
        raise TrialError(f"{store.directory}: already holds a trial; pass --resume to continue it")
    mine = config.as_dict()
    diff = sorted(k for k in set(existing) | set(mine) if existing.get(k) != mine.get(k))
    if diff:
        raise TrialError(f"{store.directory}: cannot resume with a different config (differs in {', '.join(diff)})")
    ran = store.manifest.get("batch", 1)  # trials written before batching ran one course per task
    if ran != batch:
        raise TrialError(
            f"{store.directory}: cannot resume with batch {batch}: the trial ran with batch {ran} (its finished "
            f"tasks are groups of {ran} courses); resume with --batch {ran}"
        )


def run_trial(
    config: TrialConfig,
    directory: str | Path = "runs/trial",
    executor: Executor | None = None,
    *,
    resume: bool = False,
    progress: bool = True,
    record: bool = True,
    plots: bool = True,
    on_event: Callable[[str], None] | None = None,
    course_fn: Callable[[CourseTask], dict[str, Any]] = run_course,
    batch: int = 1,
    policies: Mapping[str, TrialPolicy] | None = None,
) -> TrialResult:
    """Run (or resume) a virtual trial in ``directory``.

    Parameters
    ----------
    config : TrialConfig
    directory : path-like
        Output: ``trial.json``, ``summary.md``, plots, ``trial.rrd``, ``manifest.json``, ``results/``.
    executor : concurrent.futures.Executor, optional
        Process pool or Dask ``ClientExecutor`` (``pure=False``); default: the courses run one after
        the other in this process.
    resume : bool
        Continue the trial in ``directory``: finished courses are not run again.
    progress : bool
        tqdm progress bar of the courses.
    record : bool
        Write the Rerun recording ``trial.rrd``.
    plots : bool
        Write the PNG figures.
    on_event : callable, optional
        Receives one-line messages (failures, retries).
    course_fn : callable
        The task function (tests inject failures through it; used when ``batch == 1``).
    batch : int
        Courses per task, run in lockstep with batched blocks (:func:`make_tasks`); the results are
        the same for every ``batch``. It is stored in the manifest: a resumed trial must use the same
        one (its finished tasks are groups of that many courses).
    policies : mapping of str to TrialPolicy, optional
        Policies given directly, by their name in ``config.policies`` (a label, e.g. the policy a
        campaign learned, :mod:`sims.campaign.closed_loop`); the other names are parsed
        (:func:`~sims.trial.policies.parse_policy`). The manifest stores only the names: the caller
        vouches that a resumed trial gets the same policy under the same name.

    Raises
    ------
    TrialError
        Bad policy names or ``batch``, a directory holding another trial, or a resume with another
        config or batch.
    """
    from sims.trial.report import write_report

    note = on_event or (lambda msg: None)
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    store = ResultStore(out)
    tasks = [t if batch > 1 else Task(t.key, course_fn, t.payload) for t in make_tasks(config, batch, policies)]
    _check_manifest(store, config, resume, batch)
    store.set_meta(trial_config=config.as_dict(), batch=batch)
    t0 = time.perf_counter()
    with ExitStack() as stack:
        ex = executor if executor is not None else stack.enter_context(ThreadPoolExecutor(1))
        outcomes = run_tasks(ex, tasks, store, retries=config.retries, progress=progress, desc="courses",
                             on_event=note)  # fmt: skip
    wall = time.perf_counter() - t0
    courses = _collect(store, config, tasks)
    if batch > 1:  # one outcome per course, as without batching (a group's courses share its outcome)
        outcomes = [
            TaskOutcome(course_key(p.policy_name, p.index), o.status, o.attempts, o.error, o.seconds)
            for task, o in zip(tasks, outcomes, strict=True)
            for p in task.payload
        ]
    ran = [o for o in outcomes if o.status == "ok"]
    report = write_report(out, config, courses, outcomes, wall_seconds=wall, plots=plots, courses_run=len(ran))
    recording = None
    if record:
        from sims.trial.recording import write_trial_recording

        recording = write_trial_recording(out / "trial.rrd", config, courses, report)
    store.set_meta(finished=not any(o.status == "failed" for o in outcomes))
    return TrialResult(out, config, outcomes, courses, report, recording)
