"""Running a virtual trial: one executor task per (patient, policy) course, resumable, then the report.

:func:`run_trial` checks everything first (the config, every policy, the spec and the policy files,
the directory), then derives its tasks lazily (patient ``k`` is drawn only when its first course is
submitted: :func:`trial_patient`, on the trial's own seed stream), writes the analysis plan
(:mod:`sims.trial.plan`, ``DIR/analysis_plan.json``, its digest in the manifest) before any course
runs, runs them on any
:class:`concurrent.futures.Executor` through :func:`sims.runtime.tasks.run_tasks` (retry, progress
bar, one atomically written result file per course in ``DIR/results/course/<policy>/<k>.json``,
the manifest ``DIR/manifest.json``), and writes the report (:mod:`sims.trial.report`) and the
recording (:mod:`sims.trial.recording`), each published atomically
(:func:`sims.runtime.files.staged_outputs`): a kill at any point leaves every figure, ``trial.json``
and ``trial.rrd`` as it was or complete.

One trial per directory, under the lock ``DIR/trial.lock`` (:mod:`sims.runtime.directory`). A trial
interrupted at any point resumes (``resume=True``) by skipping every course whose result is there
and matches its digest; resuming requires the same configuration, the same ``batch`` and input
files (spec, policy files) of the same content.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from high_layer.files import atomic_write_json
from high_layer.spec import load_camdp
from low_layer.patient.recovery.params import population_patient, sample_recovery_params
from low_layer.patient.recovery.population import physiology_draw
from sims.abstraction import Abstraction
from sims.designs import DEFAULT_DESIGN, DESIGNS
from sims.designs.clinical import PARTICIPATION_LABELS
from sims.options import BATCH
from sims.runtime.cohort import cohort_patient
from sims.runtime.directory import input_digests
from sims.runtime.files import staged_outputs
from sims.runtime.store import ResultStore, TaskOutcome
from sims.runtime.study import run_study
from sims.runtime.tasks import Task
from sims.trial.config import TrialConfig, TrialError
from sims.trial.course import CourseTask, run_course, run_course_group
from sims.trial.endpoints import endpoint
from sims.trial.plan import PLAN_FILE, analysis_plan, plan_digest
from sims.trial.policies import (
    TrialPolicy,
    course_key,
    name_rater,
    parse_policy,
    policy_file,
    policy_key,
    policy_rater,
)
from sims.trial.recording import write_trial_recording
from sims.trial.report import write_report
from sims.trial.results import CourseGroupResult, CourseResult

__all__ = ["TrialResult", "course_key", "iter_tasks", "make_tasks", "run_trial", "trial_cohort", "trial_patient"]


def trial_patient(config: TrialConfig, k: int) -> tuple[Any, Any]:
    """Patient (course index) ``k`` of the trial: ``(PatientParams, RecoveryParams)``.

    Patient ``k`` depends only on ``(seed, k)`` (not on the cohort size or the policies): body and
    impairment from :func:`sims.runtime.cohort.cohort_patient` on ``config.cohort_seed``, and the
    recovery parameters

    - without ``config.uncertainty``: :func:`low_layer.patient.recovery.params.sample_recovery_params`
      with the generator ``default_rng([cohort_seed, k, 1])`` (the card's distributions);
    - in a robust trial (``uncertainty`` K): index ``k = d * patients + i`` is patient ``i`` of physiology
      draw ``d`` (``0 <= d < K``), :func:`~low_layer.patient.recovery.params.population_patient`
      ``(cohort_seed, d, i, physiology_draw(cohort_seed, d))``: every draw has new patients (bodies,
      recovery quantiles and block seeds, all keyed by ``k``), so the trial's patients are a sample of
      the two-level model, draws outside and patients nested inside.

    ``config.days_since_stroke``, when given, replaces the card's range of the time since stroke, the
    other draws unchanged.
    """
    patient = cohort_patient(k, seed=config.cohort_seed, presets=config.presets, spread=config.spread)
    days = config.days_since_stroke
    overrides = None if days is None else {"days_since_stroke": days}
    if config.uncertainty:
        draw, i = divmod(k, config.patients)
        population = physiology_draw(config.cohort_seed, draw)
        return patient, population_patient(config.cohort_seed, draw, i, population, overrides=overrides)
    return patient, sample_recovery_params(np.random.default_rng([config.cohort_seed, k, 1]), 1, overrides=overrides)[0]


def trial_cohort(config: TrialConfig) -> list[tuple[Any, Any]]:
    """The trial's patients, :func:`trial_patient` for ``k = 0 .. cohort_size - 1`` (a list: small trials only)."""
    return [trial_patient(config, k) for k in range(config.cohort_size)]


def default_spec_path() -> Path:
    """The spec of a trial without ``spec``: the default design's (:data:`~.DEFAULT_DESIGN`)."""
    return DESIGNS[DEFAULT_DESIGN].spec_path


def _spec_file(config: TrialConfig) -> Path:
    return Path(config.spec) if config.spec else default_spec_path()


def _policies(config: TrialConfig, given: Mapping[str, TrialPolicy] | None = None) -> dict[str, TrialPolicy]:
    """Every policy of the config: parsed from its name, or taken from ``given`` (by name)."""
    spec = load_camdp(_spec_file(config))
    shape = Abstraction().state_shape
    if spec.state_shape != shape and tuple(spec.labels.S0) != PARTICIPATION_LABELS:  # a clinical spec also fits
        raise TrialError(f"--spec: state shape {spec.state_shape} differs from the abstraction's {shape}")
    keys: dict[str, str] = {}
    out: dict[str, TrialPolicy] = {}
    for name in config.policies:
        key = policy_key(name)
        if key in keys:
            raise TrialError(f"--policies: {keys[key]!r} and {name!r} map to the same key {key!r}")
        keys[key] = name
        out[name] = given[name] if given is not None and name in given else parse_policy(name, spec)
    return out


def _inputs(config: TrialConfig, given: Mapping[str, TrialPolicy] | None) -> dict[str, Path]:
    """The files the trial reads, by label: the spec and every policy file (not those ``given``)."""
    inputs = {"--spec": _spec_file(config)}
    for name in config.policies:
        path = policy_file(name)
        if path is not None and not (given is not None and name in given):
            inputs[f"--policies {name}"] = path
    return inputs


def _layout(config: TrialConfig, batch: int) -> Iterator[tuple[str, list[tuple[str, int]]]]:
    """Every task's key and its courses ``(policy, k)``, patient-major, without drawing a patient."""
    names = list(config.policies)
    total = config.cohort_size * len(names)
    if batch == 1:
        for j in range(total):
            name, k = names[j % len(names)], j // len(names)
            yield course_key(name, k), [(name, k)]
        return
    for i in range(0, total, batch):
        courses = [(names[j % len(names)], j // len(names)) for j in range(i, min(i + batch, total))]
        yield f"group/{i:06d}-{len(courses):04d}", courses


def task_count(config: TrialConfig, batch: int = 1) -> int:
    """How many tasks :func:`iter_tasks` yields."""
    total = config.cohort_size * len(config.policies)
    return -(-total // batch)


def iter_tasks(
    config: TrialConfig,
    batch: int = 1,
    policies: Mapping[str, TrialPolicy] | None = None,
    course_fn: Callable[[CourseTask], CourseResult] = run_course,
) -> Iterator[Task]:
    """One task per (patient, policy) course, patient-major (so that early results are paired), lazily.

    ``policies`` gives the policy of some names of ``config.policies`` directly (see :func:`run_trial`).
    Patient ``k`` is drawn when its first task is pulled, so a trial of any size starts at once.

    With ``batch > 1``, one task per ``batch`` consecutive courses, run in lockstep
    (:func:`~sims.trial.course.run_course_group`: their blocks go to ``low_layer.run_blocks`` together),
    keyed ``group/<first course>-<courses>``.
    """
    BATCH.check(batch, "--batch", TrialError)
    chosen = _policies(config, policies)
    drawn: dict[int, tuple[Any, Any]] = {}  # the patients of the last few tasks (courses are patient-major)
    given = policies or {}
    raters = {name: name_rater(name) if name in given else policy_rater(name) for name in chosen}

    def payload(name: str, k: int) -> CourseTask:
        if k not in drawn:
            if len(drawn) >= max(2, batch):
                drawn.clear()
            drawn[k] = trial_patient(config, k)
        patient, recovery = drawn[k]
        return CourseTask(config, name, chosen[name], k, patient, recovery, rater=raters[name])

    for key, courses in _layout(config, batch):
        if batch == 1:
            ((name, k),) = courses
            yield Task(key, course_fn, payload(name, k))
        else:
            yield Task(key, run_course_group, [payload(name, k) for name, k in courses])


def make_tasks(config: TrialConfig, batch: int = 1, policies: Mapping[str, TrialPolicy] | None = None) -> list[Task]:
    """:func:`iter_tasks` as a list (small trials, tests)."""
    return list(iter_tasks(config, batch, policies))


def _collect(store: ResultStore, config: TrialConfig, batch: int) -> dict[str, list[CourseResult | None]]:
    """Per policy, the course results in patient order (None where a course or its group failed)."""
    found: dict[tuple[str, int], CourseResult] = {}
    for key, courses in _layout(config, batch):
        if not store.done(key):
            continue
        results = store.load(key, CourseGroupResult).courses if batch > 1 else (store.load(key, CourseResult),)
        for course, res in zip(courses, results, strict=True):
            found[course] = res
    return {name: [found.get((name, k)) for k in range(config.cohort_size)] for name in config.policies}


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
    courses : dict of str to list of (CourseResult or None)
        Per policy, the course results in patient order (None for a course that failed).
    report : dict
        The content of ``trial.json``.
    recording : Path or None
    """

    directory: Path
    config: TrialConfig
    outcomes: list[TaskOutcome]
    courses: dict[str, list[CourseResult | None]]
    report: dict[str, Any]
    recording: Path | None

    @property
    def failed(self) -> list[TaskOutcome]:
        """The courses that failed for good."""
        return [o for o in self.outcomes if o.status == "failed"]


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
    course_fn: Callable[[CourseTask], CourseResult] = run_course,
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
        Courses per task, run in lockstep with batched blocks (:func:`iter_tasks`); the results are
        the same for every ``batch``. It is stored in the manifest: a resumed trial must use the same
        one (its finished tasks are groups of that many courses).
    policies : mapping of str to TrialPolicy, optional
        Policies given directly, by their name in ``config.policies`` (a label, e.g. the policy a
        campaign learned, :mod:`sims.campaign.closed_loop`); the other names are parsed
        (:func:`~sims.trial.policies.parse_policy`). The manifest stores only the names of given
        policies: the caller vouches that a resumed trial gets the same policy under the same name
        (the files of parsed ones are checked by their content digest).

    Raises
    ------
    TrialError
        Before anything is created: bad policy names or ``batch``, an input that is not a regular
        file, a directory holding another trial, or a resume with another config, batch or input
        content.
    """
    note = on_event or (lambda msg: None)
    out = Path(directory)
    # everything is checked before anything is created
    BATCH.check(batch, "--batch", TrialError)
    _policies(config, policies)
    digests = input_digests(_inputs(config, policies), error=TrialError)
    primary = endpoint(config.endpoint)
    plan = analysis_plan(config, endpoint=primary.name, endpoint_description=primary.description)
    plan_sha = plan_digest(plan)

    def check(store: ResultStore) -> None:
        planned = store.manifest.get("analysis_plan_sha256")
        if planned is not None and planned != plan_sha:
            raise TrialError(
                f"{store.directory}: cannot resume: this version's analysis plan differs from the one written before "
                f"the first course ({PLAN_FILE}, sha256 {planned[:12]}); finish with the version that started the "
                "trial, or start a new trial in another --out"
            )
        ran = store.manifest.get("batch", batch)
        if ran != batch:
            raise TrialError(
                f"{store.directory}: cannot resume with --batch {batch}: the trial ran with --batch {ran} (its "
                f"finished tasks are groups of {ran} courses); resume with --batch {ran}"
            )

    written = ""

    def write_plan(store: ResultStore) -> dict[str, Any]:
        """The analysis plan, fixed before the first course runs, and when it was written."""
        nonlocal written
        recorded = store.manifest.get("analysis_plan_written")
        if recorded is None:  # a trial that started before its version wrote plans says so
            done = sum(e.get("status") == "ok" for e in store.manifest["tasks"].values())  # finished, not all tasks
            recorded = "before the first course" if not done else f"at a resume, after {done} tasks had finished"
        written = str(recorded)
        atomic_write_json(out / PLAN_FILE, plan, indent=2)
        return {"batch": batch, "analysis_plan_sha256": plan_sha, "analysis_plan_written": written}

    with run_study(out, study="trial", error=TrialError, config=config.as_dict(), inputs=digests, resume=resume,
                   unit="course", tasks=iter_tasks(config, batch, policies, course_fn), executor=executor,
                   check=check, on_start=write_plan, retries=config.retries, progress=progress, desc="courses",
                   on_event=note, total=task_count(config, batch)) as run:  # fmt: skip
        store, outcomes, wall = run.store, run.outcomes, run.wall_seconds
        courses = _collect(store, config, batch)
        if batch > 1:  # one outcome per course, as without batching (a group's courses share its outcome)
            outcomes = [
                TaskOutcome(course_key(name, k), o.status, o.attempts, o.error, o.seconds)
                for (_, group), o in zip(_layout(config, batch), outcomes, strict=True)
                for name, k in group
            ]
        ran = [o for o in outcomes if o.status == "ok"]
        with staged_outputs(out) as stage:
            report = write_report(stage, config, courses, outcomes, wall_seconds=wall, plots=plots,
                                  courses_run=len(ran), plan=plan, plan_written=written)  # fmt: skip
        recording = None
        if record:
            with staged_outputs(out) as stage:
                write_trial_recording(stage / "trial.rrd", config, courses, report)
            recording = out / "trial.rrd"
        store.set_meta(finished=not any(o.status == "failed" for o in outcomes))
    return TrialResult(out, config, outcomes, courses, report, recording)
