"""A rollout campaign: explore, estimate, solve, and judge the learned policy (in the simulator, in a trial).

1. **Explore** (:mod:`sims.campaign.explore`): ``episodes`` episodes with random (or epsilon-greedy)
   switching of the (strategy, controller) pair over a seeded virtual cohort, rated by the config's
   abstraction (``nihss`` or ``clinical``, :func:`sims.campaign.learn.campaign_abstraction`).
2. **Estimate** the CaMDP from the transitions (:func:`high_layer.estimation.estimator.estimate_camdp`), test
   Definition 1 (:func:`high_layer.estimation.factorization.factorization_test`), report to ``DIR/estimate``.
3. **Solve** on the estimate by co-adaptation over the eta grid (:func:`sims.campaign.learn.solve_grid`);
   the learned policy is the one at ``eta_learned``.
4. **Judge** it, as ``evaluate`` says: ``"episodes"``, every policy of the grid and the baselines back in
   the simulator on the model's own reward (:mod:`sims.campaign.evaluate`); ``"trial"``, the closed
   loop: a held-out virtual trial of the learned policy against the baselines on the probe endpoint
   (:mod:`sims.campaign.closed_loop`).

Every episode and course is a task of :mod:`sims.runtime.tasks`: run on any executor, retried on a
transient failure, written atomically with its digest in a manifest, skipped on ``resume``. One
campaign per directory, under a lock; the manifest holds the config and the content digest of the
spec, checked on ``resume`` (:mod:`sims.runtime.directory`). Reports and figures are published
atomically (:func:`sims.runtime.files.staged_outputs`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, Final

from high_layer.estimation.estimator import estimate_camdp
from high_layer.estimation.factorization import factorization_test
from high_layer.model import CaMDP
from high_layer.spec import load_camdp, save_camdp
from sims.campaign.closed_loop import check_held_out, run_closed_loop
from sims.campaign.config import CampaignConfig, CampaignError, CampaignResult
from sims.campaign.episode import EpisodeTask, simulate_episode
from sims.campaign.evaluate import evaluate_episodes
from sims.campaign.explore import explore, explore_key, result_field
from sims.campaign.learn import campaign_abstraction, exploration_schedule, solve_grid, spec_path
from sims.campaign.report import write_campaign_report
from sims.episode.config import EpisodeConfig
from sims.estimate_report import write_estimate_report
from sims.options import BATCH
from sims.runtime.directory import check_resume, input_digests, open_study, record_start
from sims.runtime.files import staged_outputs
from sims.runtime.store import ResultStore

#: The folders of a campaign's state; each must stay inside the directory (no symlink out of it).
STATE_FOLDERS: Final = ("results", "recordings", "estimate", "trial")

__all__ = ["run_campaign"]


def run_campaign(
    config: CampaignConfig,
    directory: str | Path,
    executor: Executor,
    *,
    resume: bool = False,
    progress: bool = True,
    on_event: Callable[[str], None] | None = None,
    episode_fn: Callable[[EpisodeTask], dict[str, Any]] = simulate_episode,
    compare: bool = True,
    lost_timeout: float = 60.0,
    trial_batch: int = 1,
    plots: bool = True,
) -> CampaignResult:
    """Run (or resume) a campaign in ``directory`` on ``executor``.

    Parameters
    ----------
    config : CampaignConfig
    directory : path-like
        Output directory: ``manifest.json``, ``results/``, ``recordings/``, ``estimate/``,
        ``campaign.json``, ``summary.md``, plots, and ``trial/`` (the closed-loop trial).
    executor : concurrent.futures.Executor
        Process pool, thread pool or Dask ``ClientExecutor`` (``pure=False``).
    resume : bool
        Continue a campaign in ``directory``: finished episodes and courses are not run again.
    progress : bool
        tqdm progress bars.
    on_event : callable, optional
        Receives one-line messages (failures, retries, phase ends).
    episode_fn : callable
        The task function (tests inject failures through it).
    compare : bool
        Include the factored-versus-joint study in the estimate's report.
    lost_timeout : float
        Seconds without any worker (Dask) before the run ends with
        :class:`~sims.runtime.tasks.TasksLostError`, finished results kept for ``resume``.
    trial_batch : int
        Courses of the closed-loop trial per task, run in lockstep (the same results for every value;
        a resumed campaign must use the same one).
    plots : bool
        Write the figures (the campaign's, the estimate's and the trial's); the numbers are the same
        without.

    Raises
    ------
    CampaignError
        Before anything is written, if the spec, the schedule, the trial's seed or the directory
        cannot work, the directory holds another campaign, or its manifest has no config or one
        that does not match its digest (or the spec changed since); later, if no exploration
        episode succeeded.
    """
    note = on_event or (lambda msg: None)
    out = Path(directory)
    # everything is checked before anything is written
    spec_file = spec_path(config)
    spec = load_camdp(spec_file)
    digests = input_digests({"--spec": spec_file}, error=CampaignError)
    schedule = exploration_schedule(config, spec)
    # the episode settings' own checks (block duration, seed, abstraction), before anything is written
    EpisodeConfig(blocks=config.blocks, seed=config.seed, block_duration=config.block_duration, schedule=schedule,
                  abstraction=campaign_abstraction(config))  # fmt: skip
    if hasattr(schedule, "check"):
        schedule.check(spec)
    if "trial" in config.evaluate:
        check_held_out(config)
        BATCH.check(trial_batch, "trial_batch", CampaignError)

    def check(store: ResultStore) -> None:
        check_resume(store, config=config.as_dict(), inputs=digests, resume=resume, error=CampaignError,
                     unit="episode")  # fmt: skip

    # one campaign per directory: an existing one is locked before its state is read
    with open_study(out, study="campaign", error=CampaignError, check=check, folders=STATE_FOLDERS) as store:
        record_start(store, config=config.as_dict(), inputs=digests)
        return _run_phases(config, out, executor, store, spec, spec_file, schedule, note=note, progress=progress,
                           episode_fn=episode_fn, compare=compare, lost_timeout=lost_timeout,
                           trial_batch=trial_batch, plots=plots)  # fmt: skip


def _run_phases(
    config: CampaignConfig,
    out: Path,
    executor: Executor,
    store: ResultStore,
    spec: CaMDP,
    spec_file: Path,
    schedule: Any,
    *,
    note: Callable[[str], None],
    progress: bool,
    episode_fn: Callable[[EpisodeTask], dict[str, Any]],
    compare: bool,
    lost_timeout: float,
    trial_batch: int,
    plots: bool,
) -> CampaignResult:
    """Explore, estimate, solve and judge in ``out`` (checked and locked by :func:`run_campaign`)."""
    timings: dict[str, float] = {}

    # 1. explore
    t0 = time.perf_counter()
    outcomes, table = explore(config, out, executor, store, spec, schedule, episode_fn=episode_fn, note=note,
                              progress=progress, lost_timeout=lost_timeout)  # fmt: skip
    timings["explore_s"] = time.perf_counter() - t0

    # 2. estimate
    t0 = time.perf_counter()
    est = estimate_camdp(table, spec=spec, alpha=config.prior, source=str(out / "transitions.parquet"))
    fact = factorization_test(table, est.sizes)
    estimate_path = out / "estimate" / "model.json"
    save_camdp(est.model, estimate_path)
    with staged_outputs(out / "estimate") as stage:
        write_estimate_report(stage, est, fact, inputs=[str(out / "transitions.parquet")],
                              model_path=str(estimate_path), compare=compare, seed=config.seed,
                              plots=plots)  # fmt: skip
    timings["estimate_s"] = time.perf_counter() - t0

    # 3. solve on the estimate, over the eta grid
    t0 = time.perf_counter()
    model = est.model
    solved = solve_grid(model, config.etas, config)
    learned = next(s for s in solved if s["eta"] == config.eta_learned)
    timings["solve_s"] = time.perf_counter() - t0

    # 4. judge: in the simulator on the model's reward, and/or on recovery in a held-out trial
    evaluation = None
    if "episodes" in config.evaluate:
        t0 = time.perf_counter()
        evaluation = evaluate_episodes(config, executor, store, spec, model, solved, episode_fn=episode_fn, note=note,
                                       progress=progress, lost_timeout=lost_timeout)  # fmt: skip
        outcomes += evaluation.outcomes
        timings["evaluate_s"] = time.perf_counter() - t0
    trial = None
    if "trial" in config.evaluate:
        t0 = time.perf_counter()
        courses, trial = run_closed_loop(config, out, executor, store, model, spec_file, learned, note=note,
                                         progress=progress, batch=trial_batch, plots=plots)  # fmt: skip
        outcomes += courses
        timings["trial_s"] = time.perf_counter() - t0

    explore_keys = (explore_key(i) for i in range(config.episodes))
    ended_early = sorted(k for k in explore_keys if store.done(k) and result_field(store, k, "ended") != "completed")
    with staged_outputs(out) as stage:
        report = write_campaign_report(
            stage,
            config=config,
            solved=solved,
            evaluation=evaluation,
            trial=trial,
            factorization=fact.as_dict(),
            n_transitions=len(table),
            ended_early=ended_early,
            outcomes=outcomes,
            timings=timings,
            model_labels=model.labels.as_dict(),
            plots=plots,
        )
    store.set_meta(finished=True, timings=timings)
    return CampaignResult(out, config, outcomes, table, estimate_path, report, trial)
