"""``camdp campaign``: explore over a virtual cohort, estimate, solve, evaluate in the simulator.

Example::

    camdp campaign --episodes 24 --blocks 10 --out runs/campaign --workers 2
    camdp campaign --episodes 24 --out runs/campaign --scheduler tcp://127.0.0.1:8786
    camdp campaign --episodes 24 --out runs/campaign --resume      # after an interruption
    camdp campaign --episodes 36 --abstraction clinical --evaluate episodes trial --trial-patients 12 \
        --out runs/closed_loop --workers 2                             # the closed loop (one line)

Runs on a local process pool (``--workers K``, default 1) or a Dask cluster (``--scheduler``,
through ``distributed.Client(address).get_executor(pure=False)``). Writes ``summary.md``,
``campaign.json``, plots, ``estimate/`` and one recording per exploration episode to ``--out``; with
``--evaluate trial``, ``trial/`` (the held-out virtual trial of the learned policy,
:mod:`sims.campaign.closed_loop`).
"""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from pathlib import Path

from sims.campaign.config import ABSTRACTIONS, EVALUATIONS, CampaignConfig
from sims.campaign.runner import run_campaign
from sims.cli.options import (
    MAX_BLOCK_DURATION,
    MIN_BLOCK_DURATION,
    add_engine_options,
    block_duration,
    check_input_file,
    check_output_dir,
    count,
    finite_float,
    positive_int,
    seed,
)
from sims.runtime.executors import make_executor

__all__ = ["add_arguments", "interrupted_hint", "make_executor", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``camdp campaign``."""
    parser.add_argument(
        "--episodes", type=positive_int, required=True, help="exploration episodes (one cohort patient each)"
    )
    parser.add_argument("--blocks", type=positive_int, default=CampaignConfig.blocks, help="blocks per episode")
    parser.add_argument(
        "--block-duration",
        type=block_duration,
        default=CampaignConfig.block_duration,
        metavar="SECONDS",
        help=f"simulated seconds per block, {MIN_BLOCK_DURATION:g} to {MAX_BLOCK_DURATION:g}",
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="campaign directory")
    add_engine_options(parser, scheduler_help="address of a Dask scheduler (default: a local process pool)")
    parser.add_argument("--seed", type=seed, default=CampaignConfig.seed, help="seed of the cohorts and every episode")
    parser.add_argument(
        "--resume", action="store_true", help="continue the campaign in DIR, skipping finished episodes"
    )
    parser.add_argument(
        "--exploration",
        choices=("random", "epsilon"),
        default=CampaignConfig.exploration,
        help="exploration schedule: uniformly random pairs, or the spec's policy with random pairs at rate --epsilon",
    )
    parser.add_argument(
        "--epsilon",
        type=finite_float(0.0, 1.0),
        default=CampaignConfig.epsilon,
        help="exploration rate of --exploration epsilon",
    )
    parser.add_argument(
        "--eval-patients",
        type=count(2),
        default=CampaignConfig.eval_patients,
        help="size of the evaluation cohort",
    )
    parser.add_argument(
        "--etas",
        type=finite_float(0.0),
        nargs="+",
        default=list(CampaignConfig.etas),
        help="relative thresholds eta of the trade-off study (fractions of the value scale)",
    )
    parser.add_argument(
        "--eta",
        type=finite_float(0.0),
        default=CampaignConfig.eta_learned,
        help="relative eta of the learned policy",
    )
    parser.add_argument(
        "--prior", type=finite_float(0.0), default=CampaignConfig.prior, help="Dirichlet prior of the estimate, >= 0"
    )
    parser.add_argument("--spec", metavar="SPEC.json", help="CaMDP spec (default: the abstraction's shipped spec)")
    parser.add_argument(
        "--simulator",
        choices=("mujoco", "model"),
        default=CampaignConfig.simulator,
        help="mujoco (the real low layer) or model (sample the spec's own CaMDP: fast, known truth)",
    )
    parser.add_argument(
        "--abstraction",
        choices=ABSTRACTIONS,
        default=CampaignConfig.abstraction,
        help=f"how blocks are rated while learning (default: {CampaignConfig.abstraction}): clinical (the clinical "
        "abstraction, patient actions active/rest; its spec sims/data/clinical_camdp.json) or nihss (the NIHSS-like "
        "ratings; spec rehab_camdp.json)",
    )
    parser.add_argument(
        "--evaluate",
        choices=EVALUATIONS,
        nargs="+",
        default=list(CampaignConfig.evaluate),
        help="judge the learned policy by episodes in the simulator on its own reward, and/or by a held-out "
        "virtual trial on the probe endpoint (the closed loop)",
    )
    parser.add_argument(
        "--trial-patients", type=count(2), default=CampaignConfig.trial_patients, help="trial cohort size (>= 2)"
    )
    parser.add_argument(
        "--trial-sessions", type=positive_int, default=CampaignConfig.trial_sessions, help="trial sessions per patient"
    )
    parser.add_argument(
        "--trial-blocks", type=positive_int, default=CampaignConfig.trial_blocks, help="trial blocks per session"
    )
    parser.add_argument(
        "--trial-seed",
        type=seed,
        default=CampaignConfig.trial_seed,
        help="seed of the held-out trial (default: --seed; its stream is checked to be disjoint from every estimate's)",
    )
    parser.add_argument(
        "--trial-batch",
        type=positive_int,
        default=1,
        metavar="G",
        help="trial courses per task, run in lockstep with batched blocks (same results; keep it on --resume)",
    )
    parser.add_argument("--no-record", action="store_true", help="do not write per-episode recordings")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    parser.add_argument("--no-compare", action="store_true", help="skip the factored-vs-joint study of the estimate")
    parser.add_argument("--no-plots", action="store_true", help="do not write the figures (campaign, estimate, trial)")


def interrupted_hint(args: argparse.Namespace) -> str | None:
    """What the one line of an interrupted campaign adds: where the finished tasks are kept."""
    if not Path(args.out, "manifest.json").exists():  # stopped before it started: nothing to keep
        return None
    return f"the finished episodes and courses are kept in {args.out}: run again with --resume to continue"


def run(args: argparse.Namespace) -> int:
    """Run the campaign and print the summary table; returns the exit status."""
    check_output_dir("--out", args.out)
    if args.spec is not None:
        check_input_file("--spec", args.spec)
    config = CampaignConfig(
        episodes=args.episodes,
        blocks=args.blocks,
        block_duration=args.block_duration,
        seed=args.seed,
        exploration=args.exploration,
        epsilon=args.epsilon,
        eval_patients=args.eval_patients,
        etas=tuple(args.etas),
        eta_learned=args.eta,
        prior=args.prior,
        simulator=args.simulator,
        spec=str(Path(args.spec).resolve()) if args.spec else None,
        record=not args.no_record,
        abstraction=args.abstraction,
        evaluate=tuple(args.evaluate),
        trial_patients=args.trial_patients,
        trial_sessions=args.trial_sessions,
        trial_blocks=args.trial_blocks,
        trial_seed=args.trial_seed,
    )

    def event(msg: str) -> None:
        print(f"camdp campaign: {msg}", file=sys.stderr)

    with ExitStack() as stack:
        executor = make_executor(stack, workers=args.workers, scheduler=args.scheduler, on_event=event)
        result = run_campaign(
            config,
            args.out,
            executor,
            resume=args.resume,
            progress=not args.no_progress,
            on_event=event,
            compare=not args.no_compare,
            trial_batch=args.trial_batch,
            plots=not args.no_plots,
        )
    print((Path(args.out) / "summary.md").read_text(encoding="utf-8"))
    return 1 if result.failed else 0
