"""The courses of a sensitivity study: one task per parameter sample x patient x policy, common random numbers.

At parameter sample ``i`` patient ``k`` under policy ``p`` runs the trial's course
(:func:`sims.trial.course.run_course`) with

- the body and impairment of trial patient ``k`` (:func:`sims.runtime.cohort.cohort_patient` on the
  cohort seed): the same at every sample;
- recovery parameters :func:`low_layer.patient.recovery.params.population_patient` ``(cohort seed,
  0, k, population_i)``: patient ``k``'s quantiles are the same at every sample, only the population
  (the sample's positions) moves;
- every block, rest and probe seed of the trial's course (:func:`sims.trial.course.course_seed`), which
  depends on the cohort seed, ``k``, the session and the slot only: the same motor and probe noise at
  every sample and under both policies.

So the answer's change from one sample to the next is the parameters' doing, not the luck of the
draw (common random numbers). A policy that does not observe the probe (fixed, random, none) runs its
course without the session probes (``CourseTask.session_probes``): the same blocks, recovery,
baseline and post-course probe to the bit, at about 0.6 of the CPU. A task returns only what the
question needs (the error-free FM-UE at baseline and post), so a study's result files stay small.

On a **protocol** (:meth:`~sims.sensitivity.config.SensitivityConfig.schedule`) patient ``k`` is
slot ``k`` of the protocol's arm (:func:`sims.replication.course.replication_steps`): candidates
screened to the protocol's inclusion from the arm's seed, their recovery parameters drawn from the
sample's population by quantiles, the arm's calendar and dose, and the error-free FM-UE at the last
assessment week as "post". Both policies follow the same arm, so they share its seeds and its rater
and screen the same patient (common random numbers within a sample). Across samples a candidate
keeps its body and quantiles, but the population can change whom the screening keeps: inclusion on
a baseline that depends on the physiology is part of the question, as in a real trial.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from low_layer.patient.recovery.params import population_patient
from sims.replication.course import ReplicationTask, run_replication_course
from sims.replication.protocol import Protocol
from sims.replication.runner import ReplicationConfig, arm_config
from sims.runtime.cohort import cohort_patient
from sims.runtime.tasks import Task
from sims.sensitivity.space import ParameterSpace
from sims.trial.config import TrialConfig
from sims.trial.course import CourseTask, run_course
from sims.trial.policies import TrialPolicy, policy_key, policy_rater

__all__ = [
    "PATIENT_DRAW",
    "ProtocolTask",
    "SensitivityTask",
    "iter_protocol_tasks",
    "iter_tasks",
    "layout",
    "protocol_course_config",
    "run_protocol_course",
    "run_sensitivity_course",
    "task_key",
]

#: The physiology-draw index of the patients' seed stream (the same patients at every sample).
PATIENT_DRAW = 0


@dataclass(frozen=True)
class SensitivityTask:
    """The picklable payload of one course: the trial's :class:`~sims.trial.course.CourseTask` and its sample."""

    sample: int
    course: CourseTask


def run_sensitivity_course(task: SensitivityTask) -> dict[str, Any]:
    """Run one course; return its sample, policy, patient and error-free FM-UE at baseline and post (JSON-ready)."""
    out = run_course(task.course)
    base, post = out.baseline.fm_ue_true, out.post.fm_ue_true
    return {
        "sample": task.sample,
        "policy": out.policy,
        "index": out.index,
        "fm_ue_true_baseline": base,
        "fm_ue_true_post": post,
        "fm_ue_true_change": post - base,
        "diverged": out.totals.counts.diverged,
        "practice_blocks": out.totals.counts.practice_blocks,
        "seconds": out.seconds,
        "cpu_seconds": out.cpu_seconds,
    }


@dataclass(frozen=True)
class ProtocolTask:
    """The picklable payload of one course on a protocol: the replication's task and its sample."""

    sample: int
    course: ReplicationTask


def run_protocol_course(task: ProtocolTask) -> dict[str, Any]:
    """Run one protocol patient; return what :func:`run_sensitivity_course` returns, "post" the last week's."""
    c0 = time.process_time()
    out = run_replication_course(task.course)
    last = out.assessments[-1]
    base, post = out.baseline.fm_ue_true, last.fm_ue_true
    return {
        "sample": task.sample,
        "policy": out.policy,
        "index": out.slot,
        "fm_ue_true_baseline": base,
        "fm_ue_true_post": post,
        "fm_ue_true_change": post - base,
        "week": last.week,
        "screened": out.screened,
        "diverged": sum(s.counts.diverged for s in out.sessions),
        "practice_blocks": sum(s.counts.practice_blocks for s in out.sessions),
        "seconds": out.seconds,
        "cpu_seconds": time.process_time() - c0,
    }


def protocol_course_config(
    protocol: Protocol, arm: int, *, patients: int, seed: int, blocks: int, block_duration: float, retries: int
) -> TrialConfig:
    """The course configuration on arm ``arm`` of ``protocol``: the replication's (its seed, dose, calendar)."""
    replication = ReplicationConfig((protocol,), n=patients, seed=seed, blocks=blocks, block_duration=block_duration,
                                    retries=retries)  # fmt: skip
    return arm_config(replication, protocol, arm)


def iter_protocol_tasks(
    protocol: Protocol,
    arm: int,
    course: TrialConfig,
    policy_names: Sequence[str],
    space: ParameterSpace,
    x: NDArray[np.float64],
    policies: dict[str, TrialPolicy],
    patients: int,
    course_fn: Callable[[ProtocolTask], dict[str, Any]] = run_protocol_course,
) -> Iterator[Task]:
    """Every course of the design ``x`` (shape (samples, D)) on arm ``arm`` of ``protocol``, lazily.

    ``course`` is :func:`protocol_course_config`'s; patient ``k`` is the arm's slot ``k``; only the
    protocol's last assessment week is assessed (the question's "post").
    """
    schedule = protocol.arms[arm]
    days = schedule.days_since_stroke or protocol.days_since_stroke
    weeks = (max(protocol.weeks),)
    for key, i, k, name in layout(len(x), patients, policy_names):
        payload = ReplicationTask(protocol.name, schedule, course, name, policies[name], k, weeks,
                                  protocol.fm_ue_baseline, days, (), space.population(x[i]))  # fmt: skip
        yield Task(key, course_fn, ProtocolTask(i, payload))


def task_key(sample: int, policy: str, k: int) -> str:
    """Task key (and result path under ``DIR/results``) of one course."""
    return f"sample/{sample:05d}/{policy_key(policy)}/{k:04d}"


def layout(samples: int, patients: int, policies: Sequence[str]) -> Iterator[tuple[str, int, int, str]]:
    """``(key, sample, k, policy)`` of every task: sample-major, then patient, then policy (pairs finish together)."""
    for i in range(samples):
        for k in range(patients):
            for name in policies:
                yield task_key(i, name, k), i, k, name


def iter_tasks(
    trial: TrialConfig,
    space: ParameterSpace,
    x: NDArray[np.float64],
    policies: dict[str, TrialPolicy],
    course_fn: Callable[[SensitivityTask], dict[str, Any]] = run_sensitivity_course,
) -> Iterator[Task]:
    """Every course of the design ``x`` (shape (samples, D)), lazily (one sample's patients drawn at a time)."""
    bodies = [cohort_patient(k, seed=trial.cohort_seed, presets=trial.presets, spread=trial.spread)
              for k in range(trial.patients)]  # fmt: skip
    raters = {name: policy_rater(name) for name in trial.policies}
    drawn: tuple[int, list[Any]] | None = None
    for key, i, k, name in layout(len(x), trial.patients, trial.policies):
        if drawn is None or drawn[0] != i:
            population = space.population(x[i])
            drawn = (i, [population_patient(trial.cohort_seed, PATIENT_DRAW, j, population)
                         for j in range(trial.patients)])  # fmt: skip
        # a policy that does not observe the probe skips the session probes: the same answer, cheaper
        course = CourseTask(trial, name, policies[name], k, bodies[k], drawn[1][k],
                            session_probes=bool(policies[name].observes), rater=raters[name])  # fmt: skip
        yield Task(key, course_fn, SensitivityTask(i, course))
