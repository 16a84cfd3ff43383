"""One patient of a protocol arm: screening, baseline, the arm's sessions on its calendar, assessments.

Where a trial course (:mod:`sims.trial.course`) meets every policy with the same patient and probes
at every session, a replication is a parallel-group trial as the published ones are: each arm has
patients of its own, sessions fall on the protocol's calendar (``sessions_per_week``, ``start_week``)
and the FM-UE is assessed only at baseline and at the protocol's weeks. The sessions themselves are
the trial's (:func:`sims.trial.course.session_steps`): the same blocks, dose, recovery step and policy.

For slot ``j`` of arm ``a``:

1. **Screening**: candidates ``c = 0, 1, ...`` (:func:`sims.replication.population.candidate`) until one's
   rated baseline FM-UE lies in the protocol's ``fm_ue_baseline`` range (at most
   :data:`~sims.replication.population.MAX_CANDIDATES`); that probe is the baseline.
2. **Calendar**: session ``s`` on day ``7 start_week + s 168 / (24 sessions_per_week)``, assessments on
   day ``7 week``, in time order (an assessment before a session on the same day). Between two events
   the recovery model advances (:func:`~low_layer.patient.recovery.dynamics.between_sessions`: retention,
   non-use, spontaneous recovery, time since stroke) and fatigue recovers at rest
   (:func:`low_layer.rest <low_layer.block.rest>`).
3. **Sessions**: before each, the unassisted probe if the policy observes it (``TrialPolicy.observes``),
   else the last assessment stands for it (a fixed therapy ignores it).
4. **Assessments**: the probe, its error-free FM-UE and the FM-UE a rater records (the card's SEM).

Seeds: arm ``a`` of protocol ``P`` runs on its own :class:`~sims.trial.config.TrialConfig` whose seed is
drawn from ``SeedSequence([seed, crc32(P), a])`` (:func:`arm_seed`), so arms never share a patient or a
noise stream, and a replication is bit-for-bit reproducible.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Generator
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from low_layer import LowLevelState, rest, run_block
from low_layer.patient.recovery.dynamics import apply_recovery, between_sessions, initial_recovery_state
from low_layer.probe import fresh_probe, run_probe
from sims.episode.backends import run_jobs
from sims.errors import SimsError
from sims.replication.population import MAX_CANDIDATES, candidate
from sims.replication.protocol import Arm
from sims.replication.results import Assessment, PatientCourse, ReplicationSession
from sims.trial.config import TrialConfig
from sims.trial.course import CourseTask, course_seed, course_stepper, probe_summary, rated_fm_ue, session_steps

__all__ = ["ReplicationError", "ReplicationTask", "arm_seed", "replication_steps", "run_replication_course"]

#: Seed tags (:func:`sims.trial.course.course_seed`'s last word) of the replication's own probes.
_SCREEN, _ASSESS, _SESSION_PROBE = 21, 22, 23
_POLICY_STREAM: Final = 7


class ReplicationError(SimsError):
    """A replication cannot be configured, started or resumed; the message names what is wrong."""


def arm_seed(seed: int, protocol: str, arm_index: int) -> int:
    """The seed of arm ``arm_index`` of ``protocol`` (a 31-bit integer)."""
    seq = np.random.SeedSequence([int(seed), zlib.crc32(protocol.encode()), int(arm_index)])
    return int(seq.generate_state(1, dtype=np.uint32)[0] >> 2)


@dataclass(frozen=True)
class ReplicationTask:
    """The picklable payload of one patient of one arm.

    Attributes
    ----------
    protocol : str
        The protocol's name.
    arm : Arm
    config : TrialConfig
        The arm's: its seed (:func:`arm_seed`), blocks per session, block duration, session practice.
    policy_name : str
    policy : TrialPolicy
    slot : int
        The patient's index in the arm.
    weeks : tuple of float
        Assessment weeks after baseline.
    fm_ue_baseline : (float, float)
        Inclusion range of the rated baseline FM-UE.
    days_since_stroke : (float, float)
        The arm's range at baseline.
    recovery_scale : tuple of (str, float)
        Factors on recovery parameters (:class:`sims.replication.runner.ReplicationConfig`).
    population : low_layer.patient.recovery.population.Population or None
        The physiology the candidates' recovery parameters are drawn from
        (:func:`sims.replication.population.candidate`); None: the card's.
    """

    protocol: str
    arm: Arm
    config: TrialConfig
    policy_name: str
    policy: Any
    slot: int
    weeks: tuple[float, ...]
    fm_ue_baseline: tuple[float, float]
    days_since_stroke: tuple[float, float]
    recovery_scale: tuple[tuple[str, float], ...] = ()
    population: Any = None


def _screen(task: ReplicationTask, rater: int) -> tuple[Any, Any, Any, Any, int, int]:
    """The first candidate whose rated baseline FM-UE is in range: patient, recovery, state, probe, FM, tries."""
    cfg, j = task.config, int(task.slot)
    lo, hi = task.fm_ue_baseline
    name = f"{task.protocol}:{task.arm.name}#{j}"
    for c in range(MAX_CANDIDATES):
        patient, recovery = candidate([cfg.cohort_seed, j, c, _SCREEN], name, task.days_since_stroke,
                                       dict(task.recovery_scale), task.population)  # fmt: skip
        rec = initial_recovery_state(patient, recovery)
        seed = course_seed(cfg, j, c, 0, _SCREEN)
        probe = fresh_probe(apply_recovery(patient, rec), seed)  # the same for every policy's screening
        fm = rated_fm_ue(probe, (seed, rater))
        if lo <= fm <= hi:
            return patient, recovery, rec, probe, fm, c + 1
    raise ReplicationError(
        f"{task.protocol}: arm {task.arm.name!r}: none of {MAX_CANDIDATES} candidates had a baseline FM-UE in "
        f"[{lo:g}, {hi:g}] (days since stroke {task.days_since_stroke[0]:g}-{task.days_since_stroke[1]:g}); "
        "the model's population cannot meet this inclusion range"
    )


def _calendar(arm: Arm, weeks: tuple[float, ...]) -> list[tuple[float, int, int]]:
    """``(day, kind, i)`` in time order: kind 0 is assessment ``i``, kind 1 session ``i``."""
    events = [(7.0 * w, 0, i) for i, w in enumerate(weeks)]
    events += [(arm.session_day(s), 1, s) for s in range(arm.sessions)]
    return sorted(events)


def replication_steps(task: ReplicationTask) -> Generator[Any, Any, PatientCourse]:
    """One patient as a generator: it yields each block it needs, is sent its result, returns the course.

    Returns
    -------
    PatientCourse
        The screening, the baseline probe and rated FM-UE, every assessment and session, the timing.
    """
    t_start = time.perf_counter()
    cfg, j, arm = task.config, int(task.slot), task.arm
    rater = zlib.crc32(f"{task.protocol}/{arm.name}".encode())
    timing = dict.fromkeys(("blocks", "rests", "probes", "dose", "recovery", "abstraction"), 0.0)
    t0 = time.perf_counter()
    base, rparams, rec, probe, fm_base, tries = _screen(task, rater)
    timing["probes"] += time.perf_counter() - t0
    course = CourseTask(cfg, task.policy_name, task.policy, j, base, rparams)
    stepper = course_stepper(course) if task.policy.practises else None
    rng = np.random.default_rng(np.random.SeedSequence([cfg.cohort_seed, j, _POLICY_STREAM]))
    state = LowLevelState()
    pat = apply_recovery(base, rec)
    baseline = probe_summary(probe)
    days_at_baseline, nonfitter = float(rec.days), bool(rec.nonfitter)
    assessments: list[Assessment] = []
    sessions: list[ReplicationSession] = []
    now = 0.0
    for day, kind, i in _calendar(arm, task.weeks):
        hours = (day - now) * 24.0
        if hours > 0.0:
            t0 = time.perf_counter()
            rec = between_sessions(rec, hours, rparams)
            rested = rest(state, hours * 3600.0, pat)
            state = LowLevelState(patient=rested.patient, memory=rested.memory)  # arrives with the arm at home
            pat = apply_recovery(base, rec)
            timing["recovery"] += time.perf_counter() - t0
            now = day
        if kind == 0:
            seed = course_seed(cfg, j, i, 0, _ASSESS)
            t0 = time.perf_counter()
            probe = run_probe(pat, state, seed)
            timing["probes"] += time.perf_counter() - t0
            summary = probe_summary(probe)
            fm = rated_fm_ue(probe, (seed, rater))
            assessments.append(
                Assessment(
                    week=float(task.weeks[i]),
                    day=float(day),
                    fm_ue=fm,
                    fm_ue_true=summary.fm_ue_true,
                    fm_ue_change=fm - fm_base,
                    fm_proxy=summary.fm_proxy,
                    days_since_stroke=float(rec.days),
                )
            )
            continue
        if stepper is None:
            continue
        if task.policy.observes:
            t0 = time.perf_counter()
            probe = run_probe(pat, state, course_seed(cfg, j, i, 0, _SESSION_PROBE))
            timing["probes"] += time.perf_counter() - t0
        done = yield from session_steps(course, stepper, rng, i, rec=rec, state=state, probe=probe, timing=timing)
        rec, pat, state = done.recovery, done.patient, done.state
        sessions.append(ReplicationSession(i, float(day), done.counts))
    if stepper is not None:
        for what in ("rests", "abstraction"):
            timing[what] += stepper.timing[what]
    return PatientCourse(
        protocol=task.protocol,
        arm=arm.name,
        policy=task.policy_name,
        slot=j,
        patient=str(base.name),
        screened=tries,
        days_since_stroke=days_at_baseline,
        strength=tuple(float(x) for x in base.strength),
        nonfitter=nonfitter,
        baseline=baseline,
        fm_ue_baseline=fm_base,
        assessments=tuple(assessments),
        sessions=tuple(sessions),
        timing=timing,
        seconds=time.perf_counter() - t_start,
    )


def run_replication_course(task: ReplicationTask) -> PatientCourse:
    """Run one patient on a worker (each block by :func:`low_layer.run_block <low_layer.block.run_block>`)."""
    return run_jobs(replication_steps(task), run_block)
