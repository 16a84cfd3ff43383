"""One patient's course under one policy: sessions of blocks, real rests, recovery, probes.

This module is the trial's only contact with the low layer (blocks, rests, probes, the recovery
model); everything else in :mod:`sims.trial` works on the :class:`~sims.trial.results.CourseResult`
:func:`run_course` returns. A course is sequential (each block's patient is the previous block's
recovered patient), so it is one executor task. Each session is an episode of the one episode stepper
(:class:`sims.episode.stepper.EpisodeStepper`, :func:`course_stepper`): it runs the blocks, the
supported rests and rates them; the course chooses the actions (the policy), changes the patient
(the recovery model) and reads the outcomes.

A course, for patient ``k`` under policy ``p``:

- before session 1, and at the start of every session, the **unassisted probe**
  (:func:`low_layer.probe.run_probe`) on the patient as recovered so far; its NIHSS estimate sets the
  CaMDP's starting abstract state (``Abstraction.initial_state``). The first, the baseline, meets the
  patient fresh and is the same under every policy (:func:`low_layer.probe.fresh_probe`: run once per
  worker process for each patient and seed);
- ``blocks`` slots per session; before each slot but the first a **supported rest** of
  ``rest_between_blocks`` s (:func:`low_layer.probe.supported_rest`: the exo holds the arm, the
  patient relaxes, fatigue recovers by the 3CC-r closed form); in each slot the policy's action:
  a block (:func:`low_layer.run_block <low_layer.block.run_block>`) or a supported rest of ``block_duration`` s;
- after each block, the practice dose (:func:`~low_layer.patient.recovery.dose.practice_from_block`,
  each block standing for ``session_practice / blocks`` s of the same practice), the recovery step
  (:func:`~low_layer.patient.recovery.dynamics.recovery_step`) and the next block's patient parameters
  (:func:`~low_layer.patient.recovery.dynamics.apply_recovery`); a diverged block (a simulation failure)
  gives no dose and the next block starts from the state before it, as in the episode;
- at the end of every session the probe again (fatigue of the session carried in); then
  ``hours_between_sessions`` h: fatigue recovers fully (:func:`low_layer.rest <low_layer.block.rest>`, closed form),
  retention, non-use, spontaneous recovery and the time since stroke advance
  (:func:`~low_layer.patient.recovery.dynamics.between_sessions`), and the patient
  arrives at the next session with the arm at rest at home (slacking effort and the controllers'
  learned assistance carry over);
- after the last session and one more interval, the **post-course probe** (rested: the trial's
  post-treatment assessment).

Seeds: every block, rest and probe seed is drawn from ``SeedSequence([cohort_seed, k, session,
slot, tag])`` and the policy's own generator (only ``random`` uses it) from
``SeedSequence([cohort_seed, k, 7])``: nothing depends on the policy, so every policy meets the same
patient with the same noise (paired), and a course is bit-for-bit reproducible. The probe summaries
(with the error-free FM-UE ``fm_ue_true``) are therefore the same in every arm. The one exception is the
FM-UE as a rater records it (``fm_ue_baseline``, each session's ``fm_ue_start`` / ``fm_ue_end``,
``fm_ue_post``, ``fm_ue_change``), whose rater error is drawn from ``[probe seed, rater, 66]``,
the rater's stream ``crc32`` of the policy's name (of a policy file's content digest, not its path:
:func:`~sims.trial.policies.policy_rater`): measurement error is new at every assessment and
does not cancel between arms, as in a real trial.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Generator, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

import low_layer as low
from high_layer.model import Labels
from low_layer import LowLevelState, rest, run_block, run_blocks
from low_layer.outcomes.fugl_meyer import fugl_meyer_ue
from low_layer.outcomes.probe_score import ProbeScore
from low_layer.patient.recovery.dose import practice_from_block
from low_layer.patient.recovery.dynamics import apply_recovery, between_sessions, initial_recovery_state, recovery_step
from low_layer.probe import fresh_probe, fresh_state, run_probe
from sims.abstraction import Abstraction
from sims.episode.actions import REST
from sims.episode.backends import run_jobs
from sims.episode.config import EpisodeConfig
from sims.episode.decisions import Practice, Rest
from sims.episode.stepper import EpisodeStepper
from sims.trial.config import TrialConfig, TrialError
from sims.trial.endpoints import endpoint
from sims.trial.policies import LastBlock, Observation, ProbeView, TrialPolicy, name_rater
from sims.trial.results import (
    BlockDetail,
    BlockRow,
    CourseGroupResult,
    CourseResult,
    CourseTotals,
    ProbeSummary,
    SessionCounts,
    SessionResult,
)

__all__ = [
    "CourseSeeds",
    "CourseTask",
    "course_seed",
    "course_stepper",
    "course_steps",
    "probe_summary",
    "rated_fm_ue",
    "run_course",
    "run_course_group",
]

#: Seed tags of :func:`course_seed`.
_BLOCK, _REST, _PROBE_START, _PROBE_END, _POST, _SLOT_REST = 0, 1, 2, 3, 4, 5
_POLICY_STREAM: Final = 7


@dataclass(frozen=True)
class CourseTask:
    """The picklable payload of one course.

    Attributes
    ----------
    config : TrialConfig
    policy_name : str
        As given on the command line.
    policy : TrialPolicy
    index : int
        Patient index ``k`` in the cohort.
    patient : low_layer.patient.PatientParams
    recovery : low_layer.patient.recovery.params.RecoveryParams
    session_probes : bool
        Probe the patient at the start and end of every session (a trial's recovery curves). False:
        only the baseline (session 1's start) and the post-course probe; each later session starts
        from the baseline's view, as a replication's fixed therapy does. Allowed only for a policy that
        does not observe the probe (``TrialPolicy.observes`` False); its blocks, recovery, baseline
        and post-course probe are then the same to the bit (probes change nothing), at about a
        third of the probes' cost (a sensitivity study's question reads only those two).
    rater : int, optional
        The rater's stream of the arm (:func:`~sims.trial.policies.policy_rater`: from a policy file's
        content, not its path). None: ``crc32`` of ``policy_name``.
    """

    config: TrialConfig
    policy_name: str
    policy: Any
    index: int
    patient: Any
    recovery: Any
    session_probes: bool = True
    rater: int | None = None


def course_seed(config: TrialConfig, index: int, session: int, slot: int, tag: int) -> int:
    """A 31-bit seed for one block, rest or probe (independent of the policy)."""
    seq = np.random.SeedSequence([config.cohort_seed, int(index), int(session), int(slot), int(tag)])
    return int(seq.generate_state(1, dtype=np.uint32)[0] >> 2)


def _finite(x: Any) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def rated_fm_ue(score: Any, rater_seed: Sequence[int]) -> int:
    """The FM-UE (0-66) a rater records for a probe: the error-free score plus the card's SEM error.

    The error is drawn from ``default_rng([*rater_seed, 66])``
    (:func:`low_layer.outcomes.fugl_meyer.fugl_meyer_ue`).
    """
    return int(fugl_meyer_ue(score, np.random.default_rng([*(int(x) for x in rater_seed), 66])).score)


def probe_summary(score: Any) -> ProbeSummary:
    """The part of a probe's score a trial reports.

    ``fm_ue_true`` is the Fugl-Meyer upper-extremity score (0-66) without rater error and
    ``fm_ue_items`` its measured items (:func:`low_layer.outcomes.fugl_meyer.fugl_meyer_ue`);
    ``fm_proxy`` is the probe's continuous composite (secondary).

    Parameters
    ----------
    score : low_layer.outcomes.probe_score.ProbeScore or low_layer.probe3d.Probe3D

    Returns
    -------
    ProbeSummary
    """
    fm = fugl_meyer_ue(score)
    items = {str(k): int(v) for k, v in fm.items}
    if not isinstance(score, ProbeScore):  # the 3D arm's probe (low_layer.probe3d.Probe3D)
        return ProbeSummary(
            "3d",
            fm_ue_true=float(fm.true_score),
            fm_ue_items=items,
            fm_proxy=float(score.fm_proxy),
            nihss_motor_arm=int(score.nihss_motor_arm),
            rom_fraction=(_rom_fraction(score),),
            statuses=tuple(str(status) for _, status in score.statuses),
            work_area_ratio=_finite(score.work_area_ratio),
        )
    return ProbeSummary(
        "planar",
        fm_ue_true=float(fm.true_score),
        fm_ue_items=items,
        fm_proxy=float(score.fm_proxy),
        nihss_motor_arm=int(score.nihss_motor_arm),
        rom_fraction=tuple(float(x) for x in score.rom_fraction),
        statuses=tuple(str(x) for x in score.statuses),
        peak_speed=_finite(score.peak_speed),
        speed_fraction=_finite(score.speed_fraction),
        sparc=_finite(score.sparc),
        ldj=_finite(score.ldj),
        hold_drift=_finite(score.hold_drift),
        subscores=tuple(float(x) for x in score.subscores),
    )


def _rom_fraction(score: Any) -> float:
    """The probe's range of motion as a share of the probe's: the planar ROM fractions' mean, the 3D items' reach."""
    if isinstance(score, ProbeScore):
        return float(np.mean(score.rom_fraction))
    reached = [float(v) for k, v in score.fractions if k.startswith("A.")]
    return float(np.clip(np.mean(reached), 0.0, 1.0)) if reached else 0.0


def _view(score: Any) -> ProbeView:
    return ProbeView(float(score.fm_proxy), int(score.nihss_motor_arm), _rom_fraction(score))


def _fatigue(state: Any) -> float:
    return float(np.mean(np.asarray(state.patient.fatigue)[:, 2]))


def run_course(task: CourseTask) -> CourseResult:
    """Run one course on a worker (see :func:`course_steps`).

    Each block the course asks for is run by :func:`low_layer.run_block <low_layer.block.run_block>`.
    """
    return run_jobs(course_steps(task), run_block)


def run_course_group(tasks: list[CourseTask]) -> CourseGroupResult:
    """Run independent courses in lockstep: their pending blocks go to :func:`~.run_blocks` together.

    A course's blocks are sequential, but courses (patients, policies) are independent: each round
    collects the next block of every course still running and runs them as one batch. Every course
    gives what :func:`run_course` gives for it (``run_blocks`` returns ``run_block``'s results), but
    its ``timing["blocks"]`` and ``seconds`` include the waits for the other courses.

    Returns
    -------
    CourseGroupResult
        The courses, in the order of ``tasks``.
    """
    out: list[CourseResult | None] = [None] * len(tasks)
    running: dict[int, Any] = {}
    jobs: dict[int, Any] = {}
    for i, task in enumerate(tasks):
        steps = course_steps(task)
        try:
            jobs[i] = next(steps)
            running[i] = steps
        except StopIteration as done:
            out[i] = done.value
    while jobs:
        order = list(jobs)
        results = run_blocks([jobs[i] for i in order])
        jobs = {}
        for i, result in zip(order, results, strict=True):
            try:
                jobs[i] = running[i].send(result)
            except StopIteration as done:
                out[i] = done.value
                del running[i]
    assert all(c is not None for c in out)
    return CourseGroupResult(tuple(c for c in out if c is not None))


@dataclass(frozen=True)
class CourseSeeds:
    """The seeds of one session of a course, as the episode stepper asks for them (:class:`~.SeedSource`).

    Every seed is :func:`course_seed` of ``(index, session, slot, tag)``: block ``_BLOCK``, a rest
    in the slot ``_SLOT_REST``, the rest before the slot ``_REST``, the start probe ``_PROBE_START``.
    """

    config: TrialConfig
    index: int
    session: int

    def schedule_rng(self) -> np.random.Generator:
        """The policy's generator is the course's own (:func:`course_steps`); the stepper's is unused."""
        return np.random.default_rng(np.random.SeedSequence([self.config.cohort_seed, self.index, _POLICY_STREAM]))

    def block_seed(self, block: int) -> int:
        """Seed of the block in slot ``block``."""
        return course_seed(self.config, self.index, self.session, block, _BLOCK)

    def slot_rest_seed(self, block: int) -> int:
        """Seed of a supported rest in slot ``block``."""
        return course_seed(self.config, self.index, self.session, block, _SLOT_REST)

    def rest_seed(self, block: int) -> int:
        """Seed of the supported rest before slot ``block``."""
        return course_seed(self.config, self.index, self.session, block, _REST)

    def probe_seed(self) -> int:
        """Seed of the session-start probe."""
        return course_seed(self.config, self.index, self.session, 0, _PROBE_START)


def _timed_call(timing: dict[str, float], what: str, fn: Any, *args: Any, **kw: Any) -> Any:
    """``fn(*args, **kw)``, adding the seconds it takes to ``timing[what]``."""
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    timing[what] += time.perf_counter() - t0
    return out


@dataclass(frozen=True, eq=False)
class SessionRun:
    """What one session of a course did (:func:`session_steps`).

    Attributes
    ----------
    recovery : RecoveryState
        After the session's last block.
    patient : low_layer.patient.PatientParams
        The patient after the session (:func:`~low_layer.patient.recovery.dynamics.apply_recovery`).
    state : low_layer.LowLevelState
        The low-level state at the end of the session (fatigue, slacking, learned assistance).
    counts : SessionCounts
        The session's practice blocks, rests, safety stops, diverged blocks and active dose.
    rows : list of BlockRow
        One row per slot.
    fatigue : list of float
        Mean fatigued fraction of each practice block.
    """

    recovery: Any
    patient: Any
    state: Any
    counts: SessionCounts
    rows: list[BlockRow]
    fatigue: list[float]


def session_steps(
    task: CourseTask,
    stepper: Any,
    rng: np.random.Generator,
    session: int,
    *,
    rec: Any,
    state: Any,
    probe: Any,
    timing: dict[str, float],
) -> Generator[Any, Any, SessionRun]:
    """One session of a course as a generator: the policy's slots, each block's dose and recovery step.

    It yields each block as a :class:`low_layer.BlockJob <low_layer.batch.runner.BlockJob>`, is sent its result, and
    returns the
    :class:`SessionRun`. ``probe`` is the session's start probe (the policy's view and the CaMDP's start
    state); ``state`` the low-level state the patient arrives with; ``timing`` gains the seconds
    spent in blocks, dose and recovery. Used by :func:`course_steps` and by the replication course
    (:mod:`sims.replication.course`), whose sessions are the same.
    """
    cfg, policy, base, rparams = task.config, task.policy, task.patient, task.recovery
    pat = apply_recovery(base, rec)
    view = _view(probe)
    stepper.reset(carry=state, patient=pat, probe=probe, seeds=CourseSeeds(cfg, int(task.index), session))
    last: LastBlock | None = None
    fat: list[float] = []
    rows: list[BlockRow] = []
    n_blocks = n_rests = n_stops = n_diverged = 0
    repetitions = active_seconds = 0.0
    s = session
    for b in range(cfg.blocks if policy.practises else 0):
        stepper.rest_before_next(patient=pat)  # the policy decides on the rested patient
        obs = Observation(s, b, stepper.state, view, last, _fatigue(stepper.carry))
        action = policy.decide(obs, rng)
        if isinstance(action, Rest):
            out = stepper.step(*stepper.action_index(REST))
            n_rests += 1
            rows.append(BlockRow(s, b, obs.fatigue, "rest", None, None, out.status, float(np.mean(rec.practice))))
            continue
        if not isinstance(action, Practice):
            raise TypeError(f"policy {task.policy_name!r}: decide() returned {action!r}, not Practice or Rest")
        a0, a1 = stepper.action_index(action.strategy, action.controller)
        out = yield from _timed(stepper.step_jobs(a0, a1), timing)
        status = out.status
        row = BlockRow(s, b, obs.fatigue, "practice", action.controller, action.strategy, status, math.nan)
        if out.diverged:
            n_diverged += 1
            rows.append(dataclasses.replace(row, recovered=float(np.mean(rec.practice))))
            continue
        result = out.result
        dose = _timed_call(timing, "dose", practice_from_block, result, represents=cfg.represents)
        rec = _timed_call(timing, "recovery", recovery_step, rec, dose, rparams)
        pat = _timed_call(timing, "recovery", apply_recovery, base, rec)
        err = float(np.mean(dose.tracking_error))
        last = LastBlock(action.controller, action.strategy, status, err)
        reps = float(np.mean(dose.active_repetitions))
        n_blocks += 1
        n_stops += status == "safety_stop"
        repetitions += reps
        active_seconds += dose.active_time
        fat.append(float(np.mean(dose.mean_fatigue)))
        detail = BlockDetail(
            active_repetitions=reps,
            active_seconds=float(dose.active_time),
            share=float(np.mean(dose.share)),
            progress=float(np.mean(dose.progress)),
            tracking_error=err,
            mean_fatigue=float(np.mean(dose.mean_fatigue)),
            fatigue_after=_fatigue(result.final_state),
            assistance=float(dose.assistance),
            effort_level=float(dose.effort_level),
            abstract_state=tuple(int(x) for x in stepper.state),
        )
        rows.append(dataclasses.replace(row, recovered=float(np.mean(rec.practice)), detail=detail))
    counts = SessionCounts(n_blocks, n_rests, n_stops, n_diverged, repetitions, float(active_seconds))
    return SessionRun(rec, pat, stepper.carry, counts, rows, fat)


def course_stepper(task: CourseTask) -> Any:
    """The episode stepper a course's sessions run on.

    A policy with a spec (a CaMDP policy file, ``fixed:``, ``random``) acts on the spec's labels and
    is rated by the abstraction of the spec's shape; any other (the heuristic, a clinical policy,
    ``none``) chooses among the low layer's strategies, the supported rest and its controllers, rated
    by its own ``abstraction`` (the clinical policies') or the NIHSS-like one.
    """
    cfg, policy = task.config, task.policy
    config = EpisodeConfig(
        blocks=cfg.blocks,
        patient=task.patient,
        block_duration=cfg.block_duration,
        rest_between_blocks=cfg.rest_between_blocks,
        abstraction=getattr(policy, "abstraction", None),
        max_failures=cfg.blocks,  # a course never ends early: a diverged block only uses up its slot
        arm=cfg.arm,
    )
    spec = getattr(policy, "spec", None)
    if spec is not None:
        return EpisodeStepper(config, spec, start=False)
    if config.abstraction is None:
        config = dataclasses.replace(config, abstraction=Abstraction())

    states = config.abstraction.state_labels()
    labels = Labels(A0=(*low.STRATEGIES, REST), A1=tuple(low.CONTROLLERS), **states)
    return EpisodeStepper(config, labels=labels, start=False)


def _timed(jobs: Generator[Any, Any, Any], timing: dict[str, float]) -> Generator[Any, Any, Any]:
    """Pass a stepper's block jobs through, adding the time each takes to answer to ``timing["blocks"]``."""
    try:
        job = next(jobs)
        while True:
            t0 = time.perf_counter()
            result = yield job
            timing["blocks"] += time.perf_counter() - t0
            job = jobs.send(result)
    except StopIteration as done:
        return done.value


def course_steps(task: CourseTask) -> Generator[Any, Any, CourseResult]:
    """One course as a generator: it yields each block it needs, is sent the block's result, returns the course.

    Each session is an episode of :func:`course_stepper` (its probe, rests and seeds the course's):
    each block is yielded as a :class:`low_layer.BlockJob <low_layer.batch.runner.BlockJob>` and answered with its
    :class:`~low_layer.results.BlockResult` (:func:`run_course` with ``run_block``, :func:`run_course_group` with
    ``run_blocks``); the return value is the course (see the module docstring).

    Returns
    -------
    CourseResult
        The probes (baseline, each session's start and end, post), the rated FM-UE, every session
        and block slot, the totals, the timing and the trial's endpoint.
    """
    t_start, c_start = time.perf_counter(), time.process_time()
    cfg, k = task.config, int(task.index)
    # the rater's error is new at every assessment, per arm too
    rater = name_rater(task.policy_name) if task.rater is None else int(task.rater)
    policy: TrialPolicy = task.policy
    base, rparams = task.patient, task.recovery
    stepper = course_stepper(task)
    rng = np.random.default_rng(np.random.SeedSequence([cfg.cohort_seed, k, _POLICY_STREAM]))
    timing = dict.fromkeys(("blocks", "rests", "probes", "dose", "recovery", "abstraction"), 0.0)

    def timed(what: str, fn: Any, *args: Any, **kw: Any) -> Any:
        return _timed_call(timing, what, fn, *args, **kw)

    if not task.session_probes and policy.observes:
        raise TrialError(f"policy {task.policy_name!r} observes the probe: it needs every session's (session_probes)")
    rec = initial_recovery_state(base, rparams)
    arm = cfg.arm
    state = fresh_state(arm)
    sessions: list[SessionResult] = []
    rows: list[BlockRow] = []
    baseline: ProbeSummary | None = None
    fm_baseline = 0  # set with the baseline
    start: Any = None
    for s in range(cfg.sessions):
        pat = timed("recovery", apply_recovery, base, rec)
        start_seed = course_seed(cfg, k, s, 0, _PROBE_START)
        probed = task.session_probes or s == 0
        if s == 0:  # the baseline, on the patient fresh: every policy of this patient meets the same one
            start = timed("probes", fresh_probe, pat, start_seed, arm=arm)
        elif probed:
            start = timed("probes", run_probe, pat, state, start_seed, arm=arm)
        if baseline is None:
            baseline = probe_summary(start)
            fm_baseline = rated_fm_ue(start, (start_seed, rater))
        done = yield from session_steps(task, stepper, rng, s, rec=rec, state=state, probe=start, timing=timing)
        rec, pat, state = done.recovery, done.patient, done.state
        rows.extend(done.rows)
        fat = done.fatigue
        end_seed = course_seed(cfg, k, s, 0, _PROBE_END)
        end = timed("probes", run_probe, pat, state, end_seed, arm=arm) if task.session_probes else None
        sessions.append(
            SessionResult(
                session=s,
                counts=done.counts,
                probe_start=probe_summary(start) if probed else None,
                probe_end=None if end is None else probe_summary(end),
                fm_ue_start=rated_fm_ue(start, (start_seed, rater)) if probed else None,
                fm_ue_end=None if end is None else rated_fm_ue(end, (end_seed, rater)),
                mean_fatigue=float(np.mean(fat)) if fat else 0.0,
                max_fatigue=float(np.max(fat)) if fat else 0.0,
                end_fatigue=_fatigue(state),
                strength=tuple(float(x) for x in pat.strength),
                recovered=tuple(float(x) for x in rec.practice),
                spontaneous=float(rec.spontaneous),
                days_since_stroke=float(rec.days),
            )
        )
        rec = timed("recovery", between_sessions, rec, cfg.hours_between_sessions, rparams)
        rested = timed("rests", rest, state, cfg.hours_between_sessions * 3600.0, pat, arm=arm)
        # arrives with the arm at home
        state = LowLevelState(patient=rested.patient, memory=rested.memory, tau_exo=np.zeros(len(rested.tau_exo)))
    pat = apply_recovery(base, rec)
    post_seed = course_seed(cfg, k, cfg.sessions, 0, _POST)
    post = timed("probes", run_probe, pat, state, post_seed, arm=arm)
    fm_post = rated_fm_ue(post, (post_seed, rater))
    assert baseline is not None
    fat = [r.detail.mean_fatigue for r in rows if r.detail is not None]
    counts = SessionCounts(
        practice_blocks=sum(x.counts.practice_blocks for x in sessions),
        rests=sum(x.counts.rests for x in sessions),
        safety_stops=sum(x.counts.safety_stops for x in sessions),
        diverged=sum(x.counts.diverged for x in sessions),
        active_repetitions=sum((x.counts.active_repetitions for x in sessions), 0.0),
        active_seconds=sum((x.counts.active_seconds for x in sessions), 0.0),
    )
    totals = CourseTotals(
        counts=counts,
        active_minutes=counts.active_seconds / 60.0,
        mean_fatigue=float(np.mean(fat)) if fat else 0.0,
        max_fatigue=float(np.max(fat)) if fat else 0.0,
        final_strength=tuple(float(x) for x in pat.strength),
        final_recovered=tuple(float(x) for x in rec.practice),
        final_spontaneous=float(rec.spontaneous),
    )
    for what in ("rests", "abstraction"):
        timing[what] += stepper.timing[what]
    course = CourseResult(
        policy=task.policy_name,
        describe=policy.describe(),
        index=k,
        patient=str(base.name),
        baseline=baseline,
        post=probe_summary(post),
        fm_ue_baseline=fm_baseline,
        fm_ue_post=fm_post,
        sessions=tuple(sessions),
        blocks=tuple(rows),
        totals=totals,
        timing=timing,
        seconds=time.perf_counter() - t_start,
        cpu_seconds=time.process_time() - c_start,
    )
    return course.with_endpoint(endpoint(cfg.endpoint).value(course))
