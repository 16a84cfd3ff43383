"""Run virtual replications of published trials in one study directory (resumable, parallel).

Every patient of every arm of every protocol is one task of the study runtime (:mod:`sims.runtime`),
keyed ``<protocol>/<arm>/<slot>``: the directory is locked, its manifest records the configuration
and the content digest of every protocol file (a resume with a changed protocol is refused), results
are written atomically, and ``--resume`` runs only what is missing. The reports
(:mod:`sims.replication.report`) are written once all tasks have run.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from high_layer.spec import load_camdp
from low_layer.patient.recovery.params import RecoveryParams
from sims import options as rules
from sims.replication.course import ReplicationError, ReplicationTask, arm_seed, run_replication_course
from sims.replication.protocol import Arm, Protocol, load_protocol
from sims.replication.report import write_report
from sims.replication.results import PatientCourse
from sims.replication.therapy import policy_name, session_practice
from sims.runtime.directory import input_digests
from sims.runtime.files import staged_outputs
from sims.runtime.store import ResultStore, TaskOutcome
from sims.runtime.study import run_study
from sims.runtime.tasks import Task
from sims.trial.config import SESSION_PRACTICE, TrialConfig, TrialError
from sims.trial.policies import parse_policy
from sims.trial.runner import default_spec_path

__all__ = ["ReplicationConfig", "ReplicationResult", "arm_config", "iter_tasks", "run_replication", "task_key"]


@dataclass(frozen=True)
class ReplicationConfig:
    """What defines a replication study (stored in the manifest; ``resume`` requires the same).

    Parameters
    ----------
    protocols : tuple of Protocol, str or path-like
        The trials; a shipped name (``"lo2010"``) or a protocol file is loaded and checked
        (:func:`sims.replication.protocol.load_protocol`).
    n : int or None
        Patients simulated per arm; None: each arm's published ``n``. The intervals of
        ``replication.json`` are always at the published ``n`` (:mod:`sims.replication.analysis`).
    seed : int
        Seed of every patient and noise stream (:func:`sims.replication.course.arm_seed`).
    blocks : int
        Simulated blocks per session (each stands for ``session_practice / blocks`` s of practice).
    block_duration : float
        Simulated seconds per block.
    retries : int
        Extra attempts of a failed patient.
    recovery_scale : tuple of (str, float)
        ``(parameter, factor)``: every patient's draw of that recovery parameter times the factor
        (``camdp calibrate`` tries candidate values this way; empty for the card as it is).
    """

    protocols: tuple[Protocol, ...]
    n: int | None = None
    seed: int = 0
    blocks: int = 2
    block_duration: float = TrialConfig.block_duration
    retries: int = 1
    recovery_scale: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if isinstance(self.protocols, str | os.PathLike | Protocol):
            raise ReplicationError("protocols: expected a sequence of protocols, got one; wrap it in a tuple")
        given: tuple[Any, ...] = tuple(self.protocols)  # names and files are taken too
        loaded = tuple(load_protocol(os.fspath(p)) if isinstance(p, str | os.PathLike) else p for p in given)
        for p in loaded:
            if not isinstance(p, Protocol):
                kind = type(p).__name__
                raise ReplicationError(f"protocols: expected a Protocol, a shipped name or a file, got {kind}")
        object.__setattr__(self, "protocols", loaded)
        if not self.protocols:
            raise ReplicationError("at least one protocol is needed")
        names = [p.name for p in self.protocols]
        dupes = sorted({x for x in names if names.count(x) > 1})
        if dupes:
            raise ReplicationError(f"protocol {dupes[0]!r} given more than once")
        if self.n is not None:
            object.__setattr__(self, "n", rules.Count(2).check(self.n, "--n", ReplicationError))
        object.__setattr__(self, "seed", rules.SEED.check(self.seed, "--seed", ReplicationError))
        object.__setattr__(self, "blocks", rules.Count(1).check(self.blocks, "--blocks", ReplicationError))
        object.__setattr__(self, "retries", rules.Count(0).check(self.retries, "retries", ReplicationError))
        known = {f.name for f in fields(RecoveryParams)}
        scale = []
        for name, factor in self.recovery_scale:
            if name not in known:
                raise ReplicationError(f"recovery parameter {name!r}: unknown (one of {', '.join(sorted(known))})")
            scale.append((name, rules.FACTOR.check(factor, f"factor of {name}", ReplicationError)))
        object.__setattr__(self, "recovery_scale", tuple(scale))
        object.__setattr__(
            self,
            "block_duration",
            rules.BLOCK_DURATION_ANY.check(self.block_duration, "--block-duration", ReplicationError),  # fmt: skip
        )

    def arm_n(self, arm: Arm) -> int:
        """Patients simulated in ``arm``."""
        return arm.n if self.n is None else self.n

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (the manifest's config)."""
        return {
            "protocols": [p.as_dict() for p in self.protocols],
            "n": self.n,
            "seed": self.seed,
            "blocks": self.blocks,
            "block_duration": self.block_duration,
            "retries": self.retries,
            "recovery_scale": [list(x) for x in self.recovery_scale],
        }


def task_key(protocol: str, arm: str, slot: int) -> str:
    """Task key (and result path under ``DIR/results``) of one patient."""
    return f"{protocol}/{arm}/{slot:04d}"


def arm_config(config: ReplicationConfig, protocol: Protocol, index: int) -> TrialConfig:
    """The trial configuration arm ``index`` of ``protocol`` runs its sessions with."""
    arm = protocol.arms[index]
    practice = session_practice(arm)
    hours = arm.hours_between_sessions
    try:
        return TrialConfig(
            patients=max(2, config.arm_n(arm)),
            sessions=max(1, arm.sessions),
            blocks=config.blocks,
            policies=(policy_name(arm),),
            block_duration=config.block_duration,
            seed=arm_seed(config.seed, protocol.name, index),
            session_practice=practice if practice > 0 else SESSION_PRACTICE,
            hours_between_sessions=hours if math.isfinite(hours) else 24.0,
            retries=config.retries,
        )
    except TrialError as exc:
        raise ReplicationError(f"{protocol.path}: arm {arm.name!r}: {exc}") from None


def _policies(config: ReplicationConfig) -> dict[tuple[str, str], tuple[str, Any]]:
    """Every arm's policy name and policy, parsed once (an unknown therapy fails before anything runs)."""
    spec = load_camdp(default_spec_path())
    out = {}
    for protocol in config.protocols:
        for arm in protocol.arms:
            name = policy_name(arm)
            try:
                out[protocol.name, arm.name] = (name, parse_policy(name, spec))
            except TrialError as exc:
                msg = str(exc).replace("--policies", "therapy")
                raise ReplicationError(f"{protocol.path}: arm {arm.name!r}: {msg}") from None
    return out


def _layout(config: ReplicationConfig) -> Iterator[tuple[str, Protocol, int, int]]:
    """``(key, protocol, arm index, slot)`` of every task, slot-major across arms (early results balanced)."""
    for protocol in config.protocols:
        sizes = [config.arm_n(arm) for arm in protocol.arms]
        for slot in range(max(sizes)):
            for a, arm in enumerate(protocol.arms):
                if slot < sizes[a]:
                    yield task_key(protocol.name, arm.name, slot), protocol, a, slot


def iter_tasks(
    config: ReplicationConfig,
    course_fn: Callable[[ReplicationTask], PatientCourse] = run_replication_course,
) -> Iterator[Task]:
    """One task per patient of every arm (lazily; patients are drawn on the worker)."""
    policies = _policies(config)
    configs = {(p.name, a): arm_config(config, p, a) for p in config.protocols for a in range(len(p.arms))}
    for key, protocol, a, slot in _layout(config):
        arm = protocol.arms[a]
        name, policy = policies[protocol.name, arm.name]
        days = arm.days_since_stroke or protocol.days_since_stroke
        payload = ReplicationTask(protocol.name, arm, configs[protocol.name, a], name, policy, slot,
                                  protocol.weeks, protocol.fm_ue_baseline, days, config.recovery_scale)  # fmt: skip
        yield Task(key, course_fn, payload)


def task_count(config: ReplicationConfig) -> int:
    """How many tasks :func:`iter_tasks` yields."""
    return sum(config.arm_n(arm) for p in config.protocols for arm in p.arms)


def _collect(store: ResultStore, config: ReplicationConfig) -> dict[str, dict[str, list[PatientCourse]]]:
    """Per protocol and arm, the finished patients in slot order (failed ones left out)."""
    out: dict[str, dict[str, list[PatientCourse]]] = {
        p.name: {arm.name: [] for arm in p.arms} for p in config.protocols
    }
    for key, protocol, a, _slot in _layout(config):
        if store.done(key):
            out[protocol.name][protocol.arms[a].name].append(store.load(key, PatientCourse))
    return out


@dataclass(frozen=True, eq=False)
class ReplicationResult:
    """What a replication produced (also ``DIR/replication.json``, ``DIR/replication.md``, the figure).

    Attributes
    ----------
    directory : Path
    config : ReplicationConfig
    outcomes : list of TaskOutcome
    courses : dict
        ``courses[protocol][arm]``: the finished patients' results.
    report : dict
        The content of ``replication.json``.
    """

    directory: Path
    config: ReplicationConfig
    outcomes: list[TaskOutcome]
    courses: dict[str, dict[str, list[PatientCourse]]]
    report: dict[str, Any]

    @property
    def failed(self) -> list[TaskOutcome]:
        """The patients that failed for good."""
        return [o for o in self.outcomes if o.status == "failed"]


def run_replication(
    config: ReplicationConfig,
    directory: str | Path,
    executor: Executor | None = None,
    *,
    resume: bool = False,
    progress: bool = True,
    plots: bool = True,
    on_event: Callable[[str], None] | None = None,
    course_fn: Callable[[ReplicationTask], PatientCourse] = run_replication_course,
) -> ReplicationResult:
    """Run (or resume) the replications of ``config.protocols`` in ``directory``.

    Parameters
    ----------
    config : ReplicationConfig
    directory : path-like
        Output: ``replication.json``, ``replication.md``, ``replication.png``, ``manifest.json``,
        ``results/``.
    executor : concurrent.futures.Executor, optional
        Process pool or Dask ``ClientExecutor``; default: one patient after the other in this process.
    resume : bool
        Continue the study in ``directory``: finished patients are not run again.
    progress : bool
        tqdm progress bar.
    plots : bool
        Write ``replication.png``.
    on_event : callable, optional
        Receives one-line messages (failures, retries).
    course_fn : callable
        The task function (tests inject failures through it).

    Raises
    ------
    ReplicationError
        Before anything is created: an unknown therapy, a directory holding another study, or a
        resume with another configuration or a changed protocol file.
    """
    note = on_event or (lambda msg: None)
    out = Path(directory)
    _policies(config)
    digests = input_digests({f"protocol {p.name}": p.path for p in config.protocols}, error=ReplicationError)

    with run_study(out, study="replication", error=ReplicationError, config=config.as_dict(), inputs=digests,
                   resume=resume, unit="patient", tasks=iter_tasks(config, course_fn), executor=executor,
                   retries=config.retries, progress=progress, desc="patients", on_event=note,
                   total=task_count(config)) as run:  # fmt: skip
        store, outcomes, wall = run.store, run.outcomes, run.wall_seconds
        courses = _collect(store, config)
        with staged_outputs(out) as stage:
            report = write_report(stage, config, courses, outcomes, wall_seconds=wall, plots=plots)
        store.set_meta(finished=not any(o.status == "failed" for o in outcomes))
    return ReplicationResult(out, config, outcomes, courses, report)


def protocols_of(paths: Sequence[str | Path]) -> tuple[Protocol, ...]:
    """Load protocol files (or shipped names), each checked (:func:`sims.replication.protocol.load_protocol`)."""
    return tuple(load_protocol(p) for p in paths)
