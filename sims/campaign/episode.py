"""One campaign episode as an executor task: the picklable payload and the worker function.

The virtual cohort (:func:`~sims.runtime.cohort.cohort`, :func:`~sims.runtime.cohort.cohort_patient`) is the runtime's
(:mod:`sims.runtime.cohort`), shared with the trial.

:func:`simulate_episode` runs on a worker (process pool or Dask) and returns a JSON-ready dict;
:func:`model_episode` is the fast stand-in that samples the spec's own CaMDP; :func:`episode_returns`
scores an evaluation episode.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from high_layer.model import CaMDP, RewardRule
from high_layer.transitions.load import TRANSITION_COLUMNS
from sims.episode.loop import drive, run_episode
from sims.episode.rows import transitions_frame
from sims.episode.stepper import EpisodeStepper
from sims.runtime.cohort import cohort, cohort_patient

__all__ = ["EpisodeTask", "cohort", "cohort_patient", "episode_returns", "model_episode", "simulate_episode"]


# -- the cohort and the episode task ---------------------------------------------------------------
@dataclass(frozen=True)
class EpisodeTask:
    """The picklable payload of one episode: its config, the spec, where to record, which simulator."""

    config: Any  # sims.episode.loop.EpisodeConfig
    spec: CaMDP
    recording: str | None = None
    simulator: str = "mujoco"
    meta: dict[str, Any] = field(default_factory=dict)


def _table_to_json(table: pd.DataFrame) -> dict[str, list[Any]]:
    return {c: table[c].tolist() for c in TRANSITION_COLUMNS}


def model_episode(task: EpisodeTask) -> pd.DataFrame:
    """An episode sampled from the spec's CaMDP itself (``simulator="model"``).

    The same :class:`~sims.episode.stepper.EpisodeStepper` as :func:`~sims.episode.loop.run_episode`
    with the :class:`~sims.episode.backends.ModelBackend`: the same seeds (the schedule's generator
    and one seed per block), the same start state (fresh, the patient's NIHSS-like score, low
    assistance, clipped to the spec's sizes) and the same rows; next states come from the factors
    and rewards from ``R0, Rs, R1``.
    """
    stepper = EpisodeStepper(task.config, task.spec, backend="model")
    return transitions_frame([out.row for out in drive(stepper) if out.row is not None])


def simulate_episode(task: EpisodeTask) -> dict[str, Any]:
    """Run one episode task on a worker; return a JSON-ready result (the default task function)."""
    t0, c0 = time.perf_counter(), time.process_time()
    if task.simulator == "model":
        table, ended, n_events = model_episode(task), "completed", 0
    else:
        res = run_episode(task.config, spec=task.spec, recording=task.recording, replace_recording=True)
        table, ended = res.transitions, res.ended
        n_events = sum(1 for e in res.events if e.level != "INFO")
    patient = task.config.patient
    return {
        "transitions": _table_to_json(table),
        "ended": ended,
        "warnings": n_events,
        "patient": patient if isinstance(patient, str) else str(getattr(patient, "name", "custom")),
        "recording": task.recording,
        "seconds": time.perf_counter() - t0,
        "cpu_seconds": time.process_time() - c0,
        "meta": task.meta,
    }


# -- returns of an evaluation episode --------------------------------------------------------------
def episode_returns(table: pd.DataFrame, gamma: float, reward: str) -> dict[str, float]:
    """Discounted return, mean reward and switch counts of one episode's transitions.

    The global reward of a block combines ``r0, rs, r1`` by the model's rule (``"product"`` or
    ``"sum"``); the return is ``sum_k gamma^k r_k``. ``a0_switches`` counts blocks whose patient
    strategy differs from the previous block's (changes of the therapy plan), ``a1_switches`` the
    robot's.
    """
    r0, rs, r1 = (table[c].to_numpy(dtype=float) for c in ("r0", "rs", "r1"))
    r = RewardRule.parse(reward).combine(r0, rs, r1)
    disc = gamma ** np.arange(r.size)
    a0, a1 = table["a0"].to_numpy(), table["a1"].to_numpy()
    return {
        "return": float(np.sum(disc * r)),
        "mean_reward": float(r.mean()) if r.size else float("nan"),
        "a0_switches": int(np.count_nonzero(np.diff(a0))),
        "a1_switches": int(np.count_nonzero(np.diff(a1))),
        "blocks": int(r.size),
    }
