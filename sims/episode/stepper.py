"""One episode stepper: ``reset(seed) -> state`` and ``step(a0, a1) -> StepOutcome``, for every driver.

:func:`sims.episode.loop.run_episode` (a loop with the recorder and the progress bar as observers),
:class:`sims.parallel_env.RehabParallelEnv` (the agents choose from outside), the campaign's
model simulator (:func:`sims.campaign.episode.model_episode`, the :class:`~sims.episode.backends.ModelBackend`), a
virtual trial's course (:func:`sims.trial.course.course_steps`) and an exploration session
(:mod:`sims.exploration.session`) all drive this one class, so that the block step, its seeds, the
rests, the probe, the divergence policy, the start state and the reward rule are defined once.

A session
---------
:meth:`EpisodeStepper.reset` starts it. For an abstraction that rates the impairment from the
unassisted probe (one with ``with_probe``: :class:`~sims.designs.clinical.ClinicalAbstraction`) the physics
backend first runs the probe (:func:`low_layer.probe.run_probe`, seed
:meth:`~sims.episode.seeds.SeedSource.probe_seed`) on the patient where the carried state left
it, unless the driver gives its own (``probe=``); the blocks are then rated by
``abstraction.with_probe(probe)``, and the start state is its ``initial_state`` (for the NIHSS-like
abstraction: the probe's NIHSS estimate, else the preset's score).

A step
------
1. The block slot ``b`` gets its own seed, :meth:`~sims.episode.seeds.SeedSource.block_seed`
   (``b`` counts every slot, diverged ones included: a retry never reuses a seed).
2. The backend simulates the slot from the current abstract state and the carried physical state:
   :class:`~sims.episode.backends.PhysicsBackend`: a :func:`low_layer.run_block <low_layer.block.run_block>` block rated
   by the abstraction, or, when ``a0`` is the supported rest (:data:`sims.episode.actions.REST`), a supported rest of
   the block's duration (:func:`low_layer.probe.supported_rest`, seed ``slot_rest_seed(b)``) rated by
   the abstraction's ``rate_rest``; :class:`~sims.episode.backends.ModelBackend`: the CaMDP's own factors (there the
   rest is an action like any other).
3. Divergence policy: a ``"diverged"`` slot is a simulation failure, not patient behaviour. It gives
   no transition row, leaves the abstract and the physical state as they were before it (the next
   slot starts from there, with its own seed) and counts as a failure; after more than
   ``config.max_failures`` failures the episode ends (``ended == "too_many_failures"``). A
   ``"safety_stop"`` block is a real outcome: rated, recorded, and logged as a ``WARN`` event.
4. The global reward combines ``(r0, rs, r1)`` by the spec's rule
   (:class:`high_layer.model.RewardRule`); a diverged block's reward is 0.
5. The episode is over after ``config.blocks`` slots or too many failures. If another slot
   follows, a supported rest between blocks is due (``rest_between_blocks`` s, seed
   ``rest_seed(b + 1)``; physics only), whatever the slot gave: it runs at the start of the next
   step, with that step's patient, or earlier by :meth:`EpisodeStepper.rest_before_next` (a driver
   that decides on the rested patient).

Drivers with their own policy, patient and seeds (a trial's course, an exploration session) use
``step(a0, a1, patient=params)`` (this slot and the following ones with ``params``, the carried
physical state going on), ``step_jobs`` (the step as a generator of
:class:`low_layer.BlockJob <low_layer.batch.runner.BlockJob>`, for
:func:`low_layer.run_blocks <low_layer.batch.runner.run_blocks>`), ``reset(carry=, patient=, probe=, seeds=, state=)``
(a session that starts where the previous one left the patient, with the driver's
:class:`~sims.episode.seeds.SeedSource`) and ``set_carry``. A stepper on ``labels=`` instead of a
spec (physics only) names its actions by the low layer's names; it combines rewards by the product
rule and has no schedule. :func:`sims.episode.loop.drive` is the loop with callbacks.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Generator
from pathlib import Path
from typing import Any, Literal, cast

import numpy as np

from high_layer.model import CaMDP, Labels, RewardRule
from low_layer import run_block
from sims.episode.actions import action_index, rest_index
from sims.episode.backends import BlockBackend, ModelBackend, PhysicsBackend, run_jobs
from sims.episode.config import EpisodeConfig, EpisodeError, EpisodeEvent
from sims.episode.outcome import Ended, StepOutcome, end_event, rate_slot
from sims.episode.rows import state_text
from sims.episode.seeds import EpisodeSeeds, SeedSource
from sims.episode.setup import (
    check_labels,
    checked_state,
    episode_metadata,
    patient_info,
    prepare,
    rates_from_probe,
    resolve_setting,
    resolve_spec,
    start_state,
)

__all__ = ["EpisodeStepper"]


class EpisodeStepper:
    """The block step of an episode, driven from outside (see the module docstring).

    Parameters
    ----------
    config : EpisodeConfig
        Blocks, seed, episode index, patient, block duration, rest between blocks, abstraction,
        schedule (used only by :meth:`scheduled_actions`), ``max_failures``.
    spec : CaMDP or path, optional
        The CaMDP naming the actions; default the shipped spec of the config's abstraction.
    backend : {"mujoco", "model"}
        ``"mujoco"``: the low layer (the spec's actions must be its strategies, the rest, and its
        controllers; its state shape the abstraction's); ``"model"``: sample the spec's own factors.
    labels : high_layer.model.Labels, optional
        Instead of a spec (``"mujoco"`` only): the action labels (``A0`` strategies or the rest,
        ``A1`` controllers) and state labels (of the abstraction's shape).
    start : bool
        Start the first episode now (:meth:`reset` with the config's seeds; for the clinical
        abstraction that runs the probe). ``False``: a driver that starts every session itself
        (with its own probe) calls :meth:`reset` before the first step.

    Attributes
    ----------
    model : CaMDP or None
        The resolved spec (``None`` for a stepper on labels).
    labels : Labels
    setting : sims.episode.setup.Setting
        The resolved abstraction, design, block duration and rest between blocks.
    backend : BlockBackend
    patient_info : (str, int or None, dict)
        The config's patient: name, NIHSS motor-arm score, parameters.
    seed, episode : int
        Of the current episode (:meth:`reset`); ``seeds`` is its seed source and ``rng`` the
        schedule's generator.
    probe : ProbeScore or None
        The session's probe (run at :meth:`reset` or given there).
    rater : object
        The abstraction that rates this session's slots (``abstraction.with_probe(probe)`` if it
        rates from the probe).
    state : (int, int, int)
        The abstract state the next block starts from.
    block : int
        The next block slot's index (slots run so far).
    failures, transitions : int
        Diverged slots and transition rows so far.
    t : float
        Episode time, s (blocks and rests).
    carry : object
        The physical state the next block starts from (``None``: a fresh patient at rest).
    ended : {"completed", "too_many_failures"} or None
        Why the episode is over (:attr:`done`). These are read-only for drivers: change them only
        through :meth:`reset`, :meth:`step` and :meth:`set_carry`.
    timing : dict of str to float
        Wall seconds spent, over the stepper's life, in ``"rests"``, ``"probes"`` and rating
        (``"abstraction"``).

    Raises
    ------
    EpisodeError
        If the spec does not fit the low layer, the abstraction or the schedule, or the backend is unknown.
    """

    def __init__(
        self,
        config: EpisodeConfig,
        spec: CaMDP | str | Path | None = None,
        *,
        backend: Literal["mujoco", "model"] = "mujoco",
        labels: Labels | None = None,
        start: bool = True,
    ) -> None:
        self.config = config
        self.model: CaMDP | None
        self.backend: BlockBackend
        if backend not in ("mujoco", "model"):
            raise EpisodeError(f"EpisodeStepper.backend: expected 'mujoco' or 'model', got {backend!r}")
        if labels is not None:
            if backend != "mujoco" or spec is not None:
                raise EpisodeError("EpisodeStepper: labels= replaces the spec, with the 'mujoco' backend only")
            self.model, self.labels = None, labels
            shape = (len(labels.S0), len(labels.Ss), len(labels.S1))
            self.setting = resolve_setting(config, shape)
            if shape != self.setting.abstraction.state_shape:
                raise EpisodeError(
                    f"labels: state shape {shape} differs from the abstraction's {self.setting.abstraction.state_shape}"
                )
            check_labels(labels, self.setting.abstraction)
            self.backend = PhysicsBackend(labels, arm=config.arm)
        elif backend == "mujoco":
            self.model, self.setting = prepare(config, spec)
            self.labels = self.model.labels
            self.backend = PhysicsBackend(self.labels, arm=config.arm)
        else:
            self.model = resolve_spec(spec, config.abstraction)
            self.labels = self.model.labels
            self.setting = resolve_setting(config, self.model.state_shape)
            config.schedule.check(self.model)
            self.backend = ModelBackend(self.model)
        self._run_block = run_block if isinstance(self.backend, PhysicsBackend) else None
        self.shape = (len(self.labels.S0), len(self.labels.Ss), len(self.labels.S1))
        self.rule = RewardRule.PRODUCT if self.model is None else self.model.reward
        self.rest_action = rest_index(self.labels.A0)
        self.patient_info = patient_info(config.patient)
        self.timing = dict.fromkeys(("rests", "probes", "abstraction"), 0.0)
        self.ended: Ended | None = None
        self._started, self._rest_due = False, False
        self._pending: list[EpisodeEvent] = []
        if start:
            self.reset()

    @property
    def abstraction(self) -> Any:
        """The configured abstraction (before a probe rated the impairment)."""
        return self.setting.abstraction

    # -- the episode ----------------------------------------------------------------------
    def reset(
        self,
        seed: int | None = None,
        episode: int | None = None,
        *,
        carry: Any = None,
        nihss_motor_arm: int | None = None,
        patient: Any = None,
        probe: Any = None,
        seeds: SeedSource | None = None,
        state: tuple[int, int, int] | None = None,
    ) -> tuple[int, int, int]:
        """Start an episode; returns the start state ``(s0, ss, s1)``.

        Parameters
        ----------
        seed, episode : int, optional
            The seed and episode index of the new episode (default: the config's). Together they
            define all of its randomness (:class:`~sims.episode.seeds.EpisodeSeeds`), unless ``seeds``.
        carry : LowLevelState, optional
            The physical state the first block starts from (default: a fresh patient at rest).
        nihss_motor_arm : int, optional
            The clinical score of the start state (default: the probe's estimate, else the preset's).
        patient : str or PatientParams, optional
            The patient of this session (default: the config's).
        probe : ProbeScore, optional
            The session's unassisted probe; default: run it if the abstraction rates from it (physics).
        seeds : SeedSource, optional
            The driver's seeds (a trial course's, an exploration session's).
        state : (int, int, int), optional
            The abstract start state (default: the rater's ``initial_state``, clipped to the spec).
        """
        self.seed = int(self.config.seed if seed is None else seed)
        self.episode = int(self.config.episode if episode is None else episode)
        self.seeds: SeedSource = EpisodeSeeds(self.seed, self.episode) if seeds is None else seeds
        self.rng = self.seeds.schedule_rng()
        self._patient: Any = self.config.patient if patient is None else patient
        self.carry: Any = None
        self.set_carry(carry)
        abstraction = self.setting.abstraction
        if probe is None and self.backend.takes_patient and rates_from_probe(abstraction):
            t0 = time.perf_counter()
            probe = self.backend.probe(self._patient, self.carry, self.seeds.probe_seed())  # type: ignore[attr-defined]
            self.timing["probes"] += time.perf_counter() - t0
        self.probe = probe
        self.rater = (
            abstraction.with_probe(probe) if probe is not None and rates_from_probe(abstraction) else abstraction
        )
        if nihss_motor_arm is None:
            nihss = patient_info(patient)[1] if patient is not None else self.patient_info[1]
            nihss_motor_arm = int(probe.nihss_motor_arm) if probe is not None else nihss
        self.state = start_state(self.rater, nihss_motor_arm, self.shape) if state is None else checked_state(state)
        self.block = 0
        self.failures = 0
        self.transitions = 0
        self.t = 0.0
        self.prev_actions: tuple[int, int] | None = None
        self._rest_due = False
        self._pending = []
        self.ended = "completed" if int(self.config.blocks) == 0 else None
        self._started = True
        return self.state

    def set_carry(self, carry: Any) -> None:
        """Replace the physical state the next block starts from (``None``: a fresh patient at rest).

        Raises ``EpisodeError`` for a backend without a physical state (the model backend).
        """
        if carry is not None and not self.backend.takes_patient:
            raise EpisodeError(f"set_carry: the {type(self.backend).__name__} has no physical state")
        self.carry = carry

    @property
    def done(self) -> bool:
        """The episode is over: :meth:`step` raises until :meth:`reset`."""
        return self.ended is not None

    @property
    def patient(self) -> Any:
        """The patient the next slot runs with."""
        return self._patient

    def action_index(self, strategy: str, controller: str | None = None) -> tuple[int, int]:
        """``(a0, a1)`` of a strategy (or the rest) and a controller, by label (see :mod:`sims.episode.actions`)."""
        return action_index(self.labels, strategy, controller)

    def scheduled_actions(self) -> tuple[int, int]:
        """The config's schedule's choice ``(a0, a1)`` for the current state and block (its generator)."""
        if self.model is None:
            raise EpisodeError("scheduled_actions: a stepper on labels has no spec to schedule on")
        a0, a1 = self.config.schedule.choose(self.state, self.block, self.rng, self.model)
        return int(a0), int(a1)

    def metadata(self) -> dict[str, Any]:
        """The JSON-able description of the episode (:func:`~sims.episode.setup.episode_metadata`)."""
        cfg = self.config
        if (self.seed, self.episode) != (cfg.seed, cfg.episode):
            cfg = dataclasses.replace(cfg, seed=self.seed, episode=self.episode)
        probe = None
        if self.probe is not None:
            probe = {"fm_proxy": float(self.probe.fm_proxy), "nihss_motor_arm": int(self.probe.nihss_motor_arm)}
        return episode_metadata(cfg, self.labels, self.patient_info, self.setting, probe)

    def end_event(self) -> EpisodeEvent:
        """The ``episode_end`` event (:func:`~sims.episode.outcome.end_event`)."""
        return end_event(self.t, self.block, self.episode, self.ended, self.transitions, self.failures)

    # -- one block ------------------------------------------------------------------------
    def _check_actions(self, a0: int, a1: int) -> tuple[int, int]:
        for name, a, n in (("a0", a0, len(self.labels.A0)), ("a1", a1, len(self.labels.A1))):
            if not (isinstance(a, int | np.integer) and 0 <= int(a) < n):
                raise EpisodeError(f"step: {name} = {a!r} is outside range({n})")
        return int(a0), int(a1)

    def step(self, a0: int, a1: int, *, patient: Any = None) -> StepOutcome:
        """Run the next block slot with the patient's strategy ``a0`` and the robot's controller ``a1``.

        Parameters
        ----------
        a0, a1 : int
            Indices into the ``A0`` and ``A1`` labels (:meth:`action_index` maps labels).
        patient : str or PatientParams, optional
            Patient parameters for this slot and the following ones (e.g. after a recovery
            update); the carried physical state goes on. Default: unchanged.

        Raises
        ------
        EpisodeError
            If the episode is over, an action is out of range, or ``patient`` is given to a backend
            without a patient.
        """
        return run_jobs(self.step_jobs(a0, a1, patient=patient), self._run_block)

    def step_jobs(self, a0: int, a1: int, *, patient: Any = None) -> Generator[Any, Any, StepOutcome]:
        """:meth:`step` as a generator: yields the slot's ``BlockJob`` (if any), is sent its ``BlockResult``."""
        if self.done or not self._started:
            raise EpisodeError(f"step: the episode {'is over' if self._started else 'has not started'}; call reset()")
        a0, a1 = self._check_actions(a0, a1)
        self.rest_before_next(patient=patient)
        b, t, state, labels = self.block, self.t, self.state, self.labels
        events, self._pending = self._pending, []
        if self.prev_actions != (a0, a1):
            prev = self.prev_actions
            before = "start" if prev is None else f"{labels.A0[prev[0]]}/{labels.A1[prev[1]]}"
            message = f"block {b}: switch {before} -> {labels.A0[a0]}/{labels.A1[a1]} in state {self._text(state)}"
            events.append(EpisodeEvent(t, b, "policy_switch", "INFO", message))
        where = {"carry": self.carry, "patient": self._patient, "duration": self.setting.block_duration}
        if a0 == self.rest_action and self.backend.takes_patient:
            t0, physics = time.perf_counter(), cast(PhysicsBackend, self.backend)
            run = physics.rest_slot(state, seed=self.seeds.slot_rest_seed(b), t_start=t, rater=self.rater, **where)
            self.timing["rests"] += time.perf_counter() - t0 - run.rate_seconds
        else:
            seed = self.seeds.block_seed(b)
            run = yield from self.backend.jobs((a0, a1), state, seed=seed, t_start=t, rater=self.rater, **where)
        self.timing["abstraction"] += run.rate_seconds
        for when, kind, message in run.events:
            level = "ERROR" if kind == "diverged" else "WARN"
            events.append(EpisodeEvent(t + when, b, kind, level, f"block {b}: {message}"))
        if run.status == "diverged":  # the divergence policy: the state before it goes on
            self.failures += 1
        elif run.rated:
            self.state, self.carry = run.next_state, run.carry
            self.transitions += 1
        else:  # a supported rest the abstraction cannot rate: rested, no transition
            self.carry = run.carry
        row, summary, reward, said = rate_slot(
            labels, self.rule, self.episode, b, (a0, a1), state, run, failures=self.failures, t_start=t
        )
        events.extend(said)
        self.prev_actions, self.t = (a0, a1), run.t_end
        self.block = b + 1
        if run.status == "diverged" and self.failures > int(self.config.max_failures):
            self.ended = "too_many_failures"
        elif self.block >= int(self.config.blocks):
            self.ended = "completed"
        else:
            rest = self.setting.rest_between_blocks
            self._rest_due = rest > 0 and self.backend.takes_patient
        return StepOutcome(summary, row, reward, self.failures, tuple(events), self.done, self.ended, run.result)

    def rest_before_next(self, *, patient: Any = None) -> None:
        """Run the supported rest between the last slot and the next one now, if one is due.

        :meth:`step` runs it first otherwise; a driver that decides on the rested patient (the
        trial's policies read its fatigue) calls this before deciding. ``patient`` as in
        :meth:`step` (the rest is the next slot's: it runs with that slot's patient). Its events are
        the next step's first.
        """
        if patient is not None:
            self._set_patient(patient)
        if not self._rest_due:
            return
        self._rest_due = False
        rest = self.setting.rest_between_blocks
        t0 = time.perf_counter()
        held = self.backend.supported_rest(self.carry, rest, self._patient, self.seeds.rest_seed(self.block))  # type: ignore[attr-defined]
        self.timing["rests"] += time.perf_counter() - t0
        self.carry = held.final_state
        level = "INFO" if held.status == "ok" else "WARN"
        message = f"supported rest of {rest:g} s before block {self.block}" + (
            "" if held.status == "ok" else f" (hold: {held.status})"
        )
        self._pending.append(EpisodeEvent(self.t, self.block, "rest", level, message))
        self.t += rest

    def _set_patient(self, patient: Any) -> None:
        if not self.backend.takes_patient:
            raise EpisodeError(f"step: patient given, but the {type(self.backend).__name__} has no patient")
        self._patient = patient

    def _text(self, state: tuple[int, int, int]) -> str:
        return state_text(self.labels, state)
