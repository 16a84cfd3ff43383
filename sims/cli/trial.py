"""``camdp trial``: a virtual clinical trial comparing therapy policies on the probe endpoint.

Example::

    camdp trial --patients 20 --sessions 10 --blocks 12 --out runs/trial --workers 2 --policies heuristic
        none random fixed:assist_as_needed,active sims/data/default_policy.json      # (one line)
    camdp trial ... --out runs/trial --scheduler tcp://127.0.0.1:8786
    camdp trial ... --out runs/trial --resume        # after an interruption
    camdp trial ... --out runs/trial --batch 8       # 8 courses per task, their blocks batched

Policies: a CaMDP policy JSON file, ``fixed:CONTROLLER,STRATEGY``, ``random``, ``none`` (probes
only) or ``heuristic`` (the clinician heuristic). Writes ``trial.json``, ``summary.md``, figures and
``trial.rrd`` to ``--out`` and prints the summary. ``--batch G`` runs ``G`` courses per task in lockstep,
their blocks stepped together by ``low_layer.run_blocks`` (:func:`sims.trial.course.run_course_group`):
the same ``trial.json`` as without it; a resumed trial must use the same ``G``.
"""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from pathlib import Path

from sims.cli.campaign import make_executor
from sims.cli.options import positive_int
from sims.trial.config import HOURS_BETWEEN_SESSIONS, REST_BETWEEN_BLOCKS, SESSION_PRACTICE, TrialConfig
from sims.trial.runner import run_trial

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``camdp trial``."""
    parser.add_argument("--patients", type=int, required=True, help="cohort size (>= 2)")
    parser.add_argument("--sessions", type=int, required=True, help="therapy sessions per patient")
    parser.add_argument("--blocks", type=int, required=True, help="blocks per session")
    parser.add_argument("--block-duration", type=float, default=10.0, help="simulated seconds per block")
    parser.add_argument(
        "--policies",
        nargs="+",
        required=True,
        metavar="P",
        help="policy JSON file, fixed:CONTROLLER,STRATEGY, random, none or heuristic",
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="trial directory")
    parser.add_argument("--seed", type=int, default=0, help="seed of the cohort and of every block and probe")
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=int, default=1, metavar="K", help="local worker processes")
    engine.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="address of a Dask scheduler")
    parser.add_argument("--resume", action="store_true", help="continue the trial in DIR, skipping finished courses")
    parser.add_argument(
        "--batch",
        type=positive_int,
        default=1,
        metavar="G",
        help="courses per task, run in lockstep with batched blocks (low_layer.run_blocks); same results; "
        "keep the same G on --resume",
    )
    parser.add_argument(
        "--session-practice", type=float, default=SESSION_PRACTICE, help="seconds of practice a session stands for"
    )
    parser.add_argument("--rest", type=float, default=REST_BETWEEN_BLOCKS, help="supported rest between blocks, s")
    parser.add_argument("--hours-between", type=float, default=HOURS_BETWEEN_SESSIONS, help="h between sessions")
    parser.add_argument("--spec", metavar="SPEC.json", help="CaMDP spec (default: the shipped rehabilitation spec)")
    parser.add_argument("--no-record", action="store_true", help="do not write trial.rrd")
    parser.add_argument("--no-plots", action="store_true", help="do not write the figures")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def run(args: argparse.Namespace) -> int:
    """Run the trial and print the summary; returns the exit status (1 if a course failed)."""
    config = TrialConfig(
        patients=args.patients,
        sessions=args.sessions,
        blocks=args.blocks,
        policies=tuple(args.policies),
        block_duration=args.block_duration,
        seed=args.seed,
        session_practice=args.session_practice,
        rest_between_blocks=args.rest,
        hours_between_sessions=args.hours_between,
        spec=str(Path(args.spec).resolve()) if args.spec else None,
    )

    def event(msg: str) -> None:
        print(f"camdp trial: {msg}", file=sys.stderr)

    with ExitStack() as stack:
        executor = make_executor(stack, workers=args.workers, scheduler=args.scheduler)
        result = run_trial(
            config,
            args.out,
            executor,
            resume=args.resume,
            progress=not args.no_progress,
            record=not args.no_record,
            plots=not args.no_plots,
            on_event=event,
            batch=args.batch,
        )
    print((Path(args.out) / "summary.md").read_text(encoding="utf-8"))
    return 1 if result.failed else 0
