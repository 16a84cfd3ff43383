"""Run a sensitivity study in one directory on the study runtime (resumable, parallel), then analyse it.

:func:`run_sensitivity` checks everything first (the config, both policies, the directory), draws
the design (:mod:`sims.sensitivity.sampling`), runs one task per parameter sample x patient x policy course
(:mod:`sims.sensitivity.tasks`) through :func:`sims.runtime.tasks.run_tasks` (one atomically written result per
course in ``DIR/results/sample/...``, the manifest ``DIR/manifest.json``, the lock
``DIR/sensitivity.lock``), and once every course is there computes the answer at every sample (the
mean over patients of A's error-free FM-UE change minus B's), the indices (:mod:`sims.sensitivity.analysis`) and
writes ``sensitivity.json`` and ``sensitivity.png`` (:mod:`sims.sensitivity.report`), published atomically. A study
interrupted at any point resumes (``resume=True``) with the same configuration, running only the
missing courses; its outputs are then the same bytes as an uninterrupted run's.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from high_layer.spec import load_camdp
from low_layer.patient.recovery.card import CARD_PATH
from sims.runtime.directory import input_digests
from sims.runtime.files import staged_outputs
from sims.runtime.store import ResultStore, TaskOutcome
from sims.runtime.study import run_study
from sims.sensitivity.analysis import CONFIDENCE, indices
from sims.sensitivity.config import SensitivityConfig, SensitivityError
from sims.sensitivity.report import write_report
from sims.sensitivity.sampling import design, sample_count
from sims.sensitivity.space import ParameterSpace
from sims.sensitivity.tasks import (
    iter_protocol_tasks,
    iter_tasks,
    layout,
    protocol_course_config,
    run_protocol_course,
    run_sensitivity_course,
)
from sims.trial.config import TrialConfig, TrialError
from sims.trial.policies import TrialPolicy, parse_policy, policy_file
from sims.trial.runner import default_spec_path

__all__ = ["SensitivityResult", "answers", "parse_policies", "run_sensitivity"]


def parse_policies(config: SensitivityConfig) -> dict[str, TrialPolicy]:
    """Policies A and B of ``config`` (a bad name is a :class:`~sims.sensitivity.config.SensitivityError` naming it)."""
    spec = load_camdp(default_spec_path())
    out = {}
    for name in config.policies:
        try:
            out[name] = parse_policy(name, spec)
        except TrialError as exc:
            raise SensitivityError(str(exc)) from None
    return out


def _inputs(config: SensitivityConfig) -> dict[str, Path]:
    inputs = {"parameter card": CARD_PATH, "--spec": default_spec_path()}
    if config.protocol is not None:
        inputs["--protocol"] = config.schedule()[0].path
    for name in config.policies:
        path = policy_file(name)
        if path is not None:
            inputs[f"--policies {name}"] = path
    return inputs


def answers(store: ResultStore, config: SensitivityConfig, samples: int) -> tuple[np.ndarray, int]:
    """The question's answer at every sample, shape (samples,), and how many courses are missing.

    The answer is the mean over patients of ``fm_ue_true_change`` under A minus under B (NaN at a
    sample with a missing course).
    """
    a, b = config.policies
    change = np.full((samples, config.patients, 2), np.nan)
    missing = 0
    for key, i, k, name in layout(samples, config.patients, config.policies):
        if store.done(key):
            change[i, k, 0 if name == a else 1] = store.load(key)["fm_ue_true_change"]
        else:
            missing += 1
    return np.mean(change[:, :, 0] - change[:, :, 1], axis=1), missing


@dataclass(frozen=True, eq=False)
class SensitivityResult:
    """What a study produced (also ``DIR/sensitivity.json`` and ``DIR/sensitivity.png``).

    Attributes
    ----------
    directory : Path
    config : SensitivityConfig
    outcomes : list of TaskOutcome
    report : dict or None
        The content of ``sensitivity.json``; None when a course failed (no indices without every answer).
    wall_seconds : float
    """

    directory: Path
    config: SensitivityConfig
    outcomes: list[TaskOutcome]
    report: dict[str, Any] | None
    wall_seconds: float

    @property
    def failed(self) -> list[TaskOutcome]:
        """The courses that failed for good."""
        return [o for o in self.outcomes if o.status == "failed"]


def _question(config: SensitivityConfig) -> dict[str, Any]:
    """What the study asks: the contrast and the cohort (or the protocol's population and calendar)."""
    a, b = config.policies
    head: dict[str, Any] = {"contrast": f"{a} minus {b}", "policies": [a, b]}
    if config.protocol is None:
        return head | {
            "endpoint": "mean over patients of the error-free FM-UE change (fm_ue_true of the post-course probe "
            "minus the baseline probe's), policy A minus policy B",
            "subgroup": config.subgroup,
            "presets": list(config.trial_config().presets),
            "patients": config.patients,
            "sessions": config.sessions,
            "blocks": config.blocks,
            "block_duration": config.block_duration,
            "seed": config.seed,
        }
    protocol, index = config.schedule()
    arm = protocol.arms[index]
    week = max(protocol.weeks)
    course = _course_config(config)
    return head | {
        "endpoint": f"mean over patients of the error-free FM-UE change from baseline to week {week:g} of "
        f"{protocol.name}, policy A minus policy B, both on the schedule of its arm {arm.name!r}",
        "protocol": protocol.name,
        "protocol_file": str(protocol.path),
        "citation": protocol.citation,
        "arm": arm.name,
        "assessment_week": week,
        "inclusion": {
            "fm_ue_baseline": list(protocol.fm_ue_baseline),
            "days_since_stroke": list(arm.days_since_stroke or protocol.days_since_stroke),
        },  # fmt: skip
        "patients": config.patients,
        "sessions": course.sessions,
        "sessions_per_week": arm.sessions_per_week,
        "start_week": arm.start_week,
        "session_practice": course.session_practice,
        "blocks": config.blocks,
        "block_duration": config.block_duration,
        "seed": config.seed,
    }


def _course_config(config: SensitivityConfig) -> TrialConfig:
    """The configuration every course runs with: the trial's, or the protocol arm's."""
    if config.protocol is None:
        return config.trial_config()
    protocol, index = config.schedule()
    return protocol_course_config(protocol, index, patients=config.patients, seed=config.seed, blocks=config.blocks,
                                  block_duration=config.block_duration, retries=config.retries)  # fmt: skip


def _report(config: SensitivityConfig, space: ParameterSpace, x: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    params = indices(space.problem(), config.method, x, y, seed=config.seed, resamples=config.resamples,
                     levels=config.levels)  # fmt: skip
    return {
        "question": _question(config)
        | {
            "answer_mean": float(np.mean(y)),
            "answer_sd": float(np.std(y, ddof=1)) if len(y) > 1 else 0.0,
            "answer_range": [float(np.min(y)), float(np.max(y))],
        },
        "method": config.method,
        "budget": config.budget,
        "levels": config.levels if config.method == "morris" else None,
        "confidence": CONFIDENCE,
        "bootstrap_resamples": config.resamples,
        "space": space.describe(),
        "parameters": params,
        "n_samples": len(x),
        "n_runs": len(x) * config.patients * 2,
        "answers": [float(v) for v in y],
    }


def run_sensitivity(
    config: SensitivityConfig,
    directory: str | Path,
    executor: Executor | None = None,
    *,
    resume: bool = False,
    progress: bool = True,
    plots: bool = True,
    on_event: Callable[[str], None] | None = None,
    course_fn: Callable[[Any], dict[str, Any]] | None = None,
) -> SensitivityResult:
    """Run (or resume) a sensitivity study in ``directory``.

    Parameters
    ----------
    config : SensitivityConfig
    directory : path-like
        Output: ``sensitivity.json``, ``sensitivity.png``, ``manifest.json``, ``results/``.
    executor : concurrent.futures.Executor, optional
        Process pool or Dask ``ClientExecutor``; default: one course after the other in this process.
    resume : bool
        Continue the study in ``directory``: finished courses are not run again.
    progress : bool
        tqdm progress bar.
    plots : bool
        Write ``sensitivity.png``.
    on_event : callable, optional
        Receives one-line messages (failures, retries).
    course_fn : callable, optional
        The task function (tests inject failures or a stand-in model through it); default
        :func:`~sims.sensitivity.tasks.run_sensitivity_course`, or
        :func:`~sims.sensitivity.tasks.run_protocol_course` on a protocol.

    Raises
    ------
    SensitivityError
        Before anything is created: a bad policy, a directory holding another study, or a resume with
        another configuration or a changed input (the card, the spec, a policy file, the protocol).
    """
    note = on_event or (lambda msg: None)
    out = Path(directory)
    policies = parse_policies(config)
    digests = input_digests(_inputs(config), error=SensitivityError)
    space = ParameterSpace(config.parameters)
    x = design(space.problem(), config.method, config.budget, seed=config.seed, levels=config.levels)
    assert len(x) == sample_count(config.method, config.budget, len(space.names))

    course = _course_config(config)
    if config.protocol is None:
        tasks = iter_tasks(course, space, x, policies, course_fn or run_sensitivity_course)
    else:
        protocol, index = config.schedule()
        tasks = iter_protocol_tasks(protocol, index, course, config.policies, space, x, policies,
                                    config.patients, course_fn or run_protocol_course)  # fmt: skip
    with run_study(out, study="sensitivity", error=SensitivityError, config=config.as_dict(), inputs=digests,
                   resume=resume, unit="course", tasks=tasks, executor=executor,
                   on_start=lambda store: {"samples": len(x)}, retries=config.retries, progress=progress,
                   desc="courses", on_event=note, total=len(x) * config.patients * 2) as run:  # fmt: skip
        store, outcomes, wall = run.store, run.outcomes, run.wall_seconds
        y, missing = answers(store, config, len(x))
        report = None
        if not missing:
            report = _report(config, space, x, y)
            with staged_outputs(out) as stage:
                write_report(stage, report, plots=plots)
        store.set_meta(finished=not missing, wall_seconds=wall)
    return SensitivityResult(out, config, outcomes, report, wall)
