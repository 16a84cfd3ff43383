"""Exploration sessions on the episode stepper, and :func:`~.session.explore`, the table of a design's sessions.

A session of preset ``p``, patient ``k`` is an episode of :class:`~sims.episode.stepper.EpisodeStepper`
on the design's actions (labels ``A0`` = its strategies, the supported rest among them;
``A1`` = its controllers), rated by :class:`~sims.designs.clinical.ClinicalAbstraction`: the stepper runs
the session's unassisted probe (which rates the impairment), the blocks, the supported rests in
place of blocks and the supported rests between blocks; the driver here only picks the balanced
actions (:func:`~sims.exploration.design.session_actions`) and reads the outcomes. The warm-up,
when the design asks for one, is a first episode of unassisted blocks without rests; the rated
episode starts where it left the patient and the rating.

Seeds (:class:`SessionSeeds`): everything of a session derives from ``SeedSequence([seed, preset,
session])``: its action generator and a base seed ``B``; the probe uses ``B``, slot ``b``'s block
or rest in its place ``B + 4 + 2b``, the rest before slot ``b`` ``B + 3 + 2b``, warm-up block ``w``
``B + 4 + 2 * blocks + w``. The same design gives the same table bit for bit, whatever the
number of workers.

Each row of :func:`explore`'s table is one non-diverged block: the transition in the clinical
abstraction (``s0, ss, s1, a0, a1, *_next, r0, rs, r1``), the same block in the old
:class:`~sims.abstraction.Abstraction` (``old_*`` columns; ``-1`` / NaN for a rest, which it cannot
rate), and the raw block quantities (fatigue before and after, participation, error, assistance,
effort level, status, the patient's preset and FM proxy), so that causal-structure measurements and
independence tests can use any of them.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from high_layer.model import Labels
from low_layer import PATIENTS
from low_layer.patient.params import sample_cohort
from sims.abstraction import Abstraction
from sims.designs import ClinicalAbstraction
from sims.episode.config import EpisodeConfig
from sims.episode.stepper import EpisodeStepper
from sims.exploration.design import WARM_KEYS, WARMUP_PAIR, ExplorationDesign, ExplorationError, session_actions

__all__ = ["SessionSeeds", "explore", "run_session"]


@dataclass(frozen=True)
class SessionSeeds:
    """The seeds of one exploration session from its base seed (a :class:`~sims.episode.seeds.SeedSource`).

    Parameters
    ----------
    base : int
        The session's base seed ``B``.
    blocks : int
        Rated blocks of the session (the warm-up's seeds follow theirs).
    warmup : bool
        The seeds of the warm-up episode instead of the rated one.
    """

    base: int
    blocks: int
    warmup: bool = False

    def schedule_rng(self) -> np.random.Generator:
        """Unused: the session's actions come from its own generator."""
        return np.random.default_rng(self.base)

    def block_seed(self, block: int) -> int:
        """``B + 4 + 2b``; in the warm-up ``(B + 4 + 2 * blocks + w) mod 2**31``."""
        if self.warmup:
            return (self.base + 4 + 2 * self.blocks + block) % 2**31
        return self.base + 4 + 2 * block

    def slot_rest_seed(self, block: int) -> int:
        """A rest in slot ``b`` uses the slot's seed, ``B + 4 + 2b``."""
        return self.block_seed(block)

    def rest_seed(self, block: int) -> int:
        """The rest before slot ``b``: ``B + 3 + 2b`` (the one after slot ``b - 1``, ``B + 5 + 2(b - 1)``)."""
        return self.base + 3 + 2 * block

    def probe_seed(self) -> int:
        """The session's probe: ``B``."""
        return self.base


def _patients(design: ExplorationDesign, p: int) -> tuple[Any, ...]:
    if design.presets[p] not in PATIENTS:
        raise ExplorationError(
            f"ExplorationDesign.presets: unknown preset {design.presets[p]!r}; known: {sorted(PATIENTS)}"
        )
    rng = np.random.default_rng(np.random.SeedSequence([design.seed, p, 0]))
    return sample_cohort(PATIENTS[design.presets[p]], design.sessions, rng, design.spread)


def _stepper(design: ExplorationDesign, patient: Any, blocks: int, rest: float) -> EpisodeStepper:
    config = EpisodeConfig(
        blocks=blocks,
        patient=patient,
        block_duration=float(design.block_duration),
        rest_between_blocks=float(rest),
        abstraction=ClinicalAbstraction(),
        max_failures=blocks,  # a diverged block only loses its row
        arm=design.arm,
    )
    labels = Labels(**ClinicalAbstraction.state_labels(), A0=design.strategies, A1=design.controllers)
    return EpisodeStepper(config, labels=labels, start=False)


def _fatigue_effort(carry: Any) -> tuple[float, float]:
    if carry is None:
        return 0.0, 1.0
    return float(np.mean(carry.patient.fatigue[:, 2])), float(carry.patient.effort)


def run_session(design: ExplorationDesign, p: int, k: int) -> list[dict[str, Any]]:
    """One exploration session of preset ``p``, patient ``k``: its rows (see :func:`explore`)."""
    patient = _patients(design, p)[k]
    ss = np.random.SeedSequence([design.seed, p, k + 1])
    rng = np.random.default_rng(ss)
    base_seed = int(ss.generate_state(1)[0] % (2**31 - 4 * design.blocks - 8))
    seeds = SessionSeeds(base_seed, design.blocks)
    actions = session_actions(design.blocks, len(design.strategies), len(design.controllers), design.repeat, rng)
    stepper = _stepper(design, patient, design.blocks, design.rest_between_blocks)
    stepper.reset(seeds=seeds)  # runs the probe: it rates the impairment
    probe, clin = stepper.probe, stepper.rater
    old = Abstraction()
    old_state = old.initial_state({"mild": 1, "moderate": 2, "severe": 3}.get(design.presets[p], 2))
    warm_feats: dict[str, float] = {}
    if design.warmup and k % design.warmup_every == 0:
        warm = _stepper(design, patient, design.warmup, 0.0)
        warm.reset(probe=probe, seeds=SessionSeeds(base_seed, design.blocks, warmup=True))
        pair = warm.action_index(*WARMUP_PAIR)
        for _ in range(design.warmup):
            out = warm.step(*pair)
            if out.diverged:
                break
            old_state, warm_feats = old(out.result).state, out.summary.features
        stepper.reset(probe=probe, seeds=seeds, carry=warm.carry, state=warm.state)
    rows: list[dict[str, Any]] = []
    for b in range(design.blocks):
        a0, a1 = int(actions[b, 0]), int(actions[b, 1])
        stepper.rest_before_next()
        fatigue_before, effort_before = _fatigue_effort(stepper.carry)
        out = stepper.step(a0, a1)
        if out.diverged:  # a simulation failure, not patient behaviour: no transition
            continue
        s = out.summary
        old_out = None if out.result is None else old(out.result)  # the old abstraction cannot rate a rest
        row: dict[str, Any] = {
            "episode": design.first_episode + p * design.sessions + k,
            "block": b,
            "s0": s.state[0],
            "ss": s.state[1],
            "s1": s.state[2],
            "a0": a0,
            "a1": a1,
            "s0_next": s.next_state[0],
            "ss_next": s.next_state[1],
            "s1_next": s.next_state[2],
            "r0": s.rewards[0],
            "rs": s.rewards[1],
            "r1": s.rewards[2],
        }
        for i, name in enumerate(("s0", "ss", "s1")):
            row[f"old_{name}"] = old_state[i]
            row[f"old_{name}_next"] = -1 if old_out is None else old_out.state[i]
        for i, name in enumerate(("r0", "rs", "r1")):
            row[f"old_{name}"] = np.nan if old_out is None else old_out.rewards[i]
        row.update(
            preset=design.presets[p],
            patient=str(getattr(patient, "name", patient)),
            fm_proxy=float(probe.fm_proxy),
            impairment=int(clin.impairment or 0),
            status=out.status,
            fatigue_before=fatigue_before,
            effort_before=effort_before,
            **{f"f_{key}": float(v) for key, v in s.features.items() if key != "impairment"},
            **{f"warm_{key}": float(warm_feats.get(key, np.nan)) for key in WARM_KEYS},
            old_performance=np.nan if old_out is None else float(old_out.features["performance"]),
            old_share=np.nan if old_out is None else float(old_out.features["share"]),
        )
        rows.append(row)
        if old_out is not None:
            old_state = old_out.state
    return rows


def _task(args: tuple[ExplorationDesign, int, int]) -> list[dict[str, Any]]:
    return run_session(*args)


def explore(design: ExplorationDesign, *, workers: int = 1) -> pd.DataFrame:
    """Run the design's sessions and return their rows (columns in the module docstring).

    Parameters
    ----------
    design : ExplorationDesign
    workers : int
        Worker processes (1: in this process). The table does not depend on it.

    Returns
    -------
    pandas.DataFrame
        One row per non-diverged block, ordered by ``(episode, block)``.
    """
    if not isinstance(design, ExplorationDesign):
        raise ExplorationError(f"design: expected ExplorationDesign, got {type(design).__name__}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ExplorationError(f"workers: must be an int >= 1, got {workers!r}")
    tasks = [(design, p, k) for p in range(len(design.presets)) for k in range(design.sessions)]
    if workers == 1:
        chunks = [_task(t) for t in tasks]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            chunks = list(pool.map(_task, tasks))
    rows = [r for chunk in chunks for r in chunk]
    return pd.DataFrame(rows).sort_values(["episode", "block"], ignore_index=True)
