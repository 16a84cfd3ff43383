"""A campaign's exploration phase, and reading its episodes' results back from the store.

``episodes`` episodes with random (or epsilon-greedy) switching of the (strategy, controller) pair,
over a seeded virtual cohort of patients drawn around the presets
(:func:`~sims.runtime.cohort.cohort_patient`, built on :func:`low_layer.patient.params.sample_cohort`,
patient ``k`` from ``default_rng([seed, k])``, episode ``k``'s blocks from ``EpisodeSeeds(seed, k)``);
one recording per episode in ``DIR/recordings``. Every episode is a task of :mod:`sims.runtime.tasks`:
run on any executor, retried on a transient failure, written atomically to ``DIR/results``, skipped
on resume.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import pandas as pd

from high_layer.model import CaMDP
from high_layer.transitions.schema import COLUMN_DTYPES, TRANSITION_COLUMNS
from sims.campaign.config import CampaignConfig, CampaignError
from sims.campaign.episode import EpisodeTask, cohort_patient
from sims.campaign.learn import campaign_abstraction
from sims.episode.config import EpisodeConfig
from sims.runtime.files import staged_outputs
from sims.runtime.store import ResultStore, TaskOutcome
from sims.runtime.tasks import Task, run_tasks

__all__ = ["explore", "explore_key", "result_field", "result_table"]


def explore_key(i: int) -> str:
    """Task key (and result path under ``DIR/results``) of exploration episode ``i``."""
    return f"explore/{i:04d}"


def result_field(store: ResultStore, key: str, name: str) -> Any:
    """A field of a finished task's result; a missing one is one line naming the file."""
    data = store.load(key)
    if name not in data:
        raise CampaignError(f"{store.result_path(key)}: result lacks {name!r}; delete it and run again with --resume")
    return data[name]


def result_table(store: ResultStore, key: str) -> pd.DataFrame:
    """The transitions of a finished episode's result, checked."""
    raw = result_field(store, key, "transitions")
    if not isinstance(raw, dict) or any(c not in raw or not isinstance(raw[c], list) for c in TRANSITION_COLUMNS):
        raise CampaignError(f"{store.result_path(key)}: result's transitions lack columns; delete it and resume")
    return pd.DataFrame({c: raw[c] for c in TRANSITION_COLUMNS})


def explore(
    config: CampaignConfig,
    out: Path,
    executor: Executor,
    store: ResultStore,
    spec: CaMDP,
    schedule: Any,
    *,
    episode_fn: Callable[[EpisodeTask], dict[str, Any]],
    note: Callable[[str], None],
    progress: bool,
    lost_timeout: float,
) -> tuple[list[TaskOutcome], pd.DataFrame]:
    """Run (or resume) the exploration episodes; return their outcomes and the pooled transitions.

    The table is also written to ``DIR/transitions.parquet``.

    Raises
    ------
    CampaignError
        If no exploration episode succeeded.
    """
    rec_dir = out / "recordings"
    store.check_inside(rec_dir)
    rec_dir.mkdir(exist_ok=True)
    abstraction = campaign_abstraction(config)

    def explore_task(i: int) -> Task:
        """Exploration episode ``i``, built when the runner pulls it (no per-episode list in memory)."""
        patient = cohort_patient(i, seed=config.seed, presets=config.presets, spread=config.spread)
        cfg = EpisodeConfig(
            blocks=config.blocks,
            seed=config.seed,
            patient=patient,
            block_duration=config.block_duration,
            episode=i,
            schedule=schedule,
            abstraction=abstraction,
        )
        rec = str(rec_dir / f"explore_{i:04d}.rrd") if config.record and config.simulator == "mujoco" else None
        return Task(explore_key(i), episode_fn, EpisodeTask(cfg, spec, rec, config.simulator))

    outcomes = run_tasks(
        executor,
        (explore_task(i) for i in range(config.episodes)),
        store,
        retries=config.retries,
        progress=progress,
        desc="explore",
        on_event=note,
        total=config.episodes,
        lost_timeout=lost_timeout,
    )
    tables = [result_table(store, k) for k in map(explore_key, range(config.episodes)) if store.done(k)]
    if not tables:
        raise CampaignError(f"{out}: no exploration episode succeeded; see manifest.json")
    table = pd.concat(tables, ignore_index=True).astype(dict(COLUMN_DTYPES))
    with staged_outputs(out) as stage:  # a kill leaves the previous table or the whole new one
        table.to_parquet(stage / "transitions.parquet")
    return outcomes, table
