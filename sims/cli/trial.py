"""``camdp trial``: a virtual clinical trial comparing therapy policies on the probe endpoint.

Example::

    camdp trial --patients 20 --sessions 10 --blocks 12 --out runs/trial --workers 2 --policies heuristic
        none random fixed:assist_as_needed,active clinical:sims/data/clinical_policy.json  # (one line)
    camdp trial ... --out runs/trial --scheduler tcp://127.0.0.1:8786
    camdp trial ... --out runs/trial --resume        # after an interruption
    camdp trial ... --out runs/trial --batch 8       # 8 courses per task, their blocks batched
    camdp trial ... --out runs/robust --uncertainty 10   # over 10 physiology draws: p_better, p_mcid

Policies: a clinical CaMDP policy file (``clinical:FILE``), a CaMDP policy JSON file of ``--spec``,
``fixed:CONTROLLER,STRATEGY``, ``random``, ``none`` (probes only) or ``heuristic`` (the clinician
heuristic). The spec is the clinical design's unless ``--spec`` names another (e.g.
``sims/data/rehab_camdp.json`` for ``sims/data/default_policy.json`` and the ``passive`` strategy).
Everything is checked before ``--out`` is created; one trial runs per ``--out`` at a time; a resume
is refused if the spec or a policy file changed since the start. Ctrl-C or SIGTERM stop at once,
keeping every finished course. Writes ``trial.json``, ``summary.md``, figures and ``trial.rrd`` to
``--out`` (each replaced whole, never half written) and prints the summary. ``--batch G`` runs ``G``
courses per task in lockstep, their blocks stepped together by ``low_layer.run_blocks``
(:func:`sims.trial.course.run_course_group`): the same ``trial.json`` as without it; a resumed trial
must use the same ``G``. ``--uncertainty K`` runs the trial over K physiology draws of the card's
uncertain population parameters, ``--patients`` new patients in each (:mod:`sims.trial.robust`):
every comparison gains ``p_better``, ``p_mcid`` and ``sign_flips``, by severity and time since
stroke, and ``summary.md`` states each conclusion in words with its probability. Every trial writes
its analysis plan (``analysis_plan.json``) before the first course runs.
"""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from pathlib import Path

from low_layer.model import ARMS
from sims.cli.options import (
    MAX_BLOCK_DURATION,
    MIN_BLOCK_DURATION,
    add_engine_options,
    block_duration,
    check_input_file,
    check_output_dir,
    count,
    finite_float,
    hours_between,
    positive_int,
    rest,
    say_if_compiling,
    seed,
    session_practice,
    uncertainty,
)
from sims.runtime.executors import make_executor
from sims.trial.config import HOURS_BETWEEN_SESSIONS, REST_BETWEEN_BLOCKS, SESSION_PRACTICE, TrialConfig
from sims.trial.endpoints import ENDPOINTS
from sims.trial.runner import run_trial

__all__ = ["add_arguments", "interrupted_hint", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``camdp trial``."""
    parser.add_argument("--patients", type=count(2), required=True, help="cohort size (>= 2)")
    parser.add_argument("--sessions", type=positive_int, required=True, help="therapy sessions per patient")
    parser.add_argument("--blocks", type=positive_int, required=True, help="blocks per session")
    parser.add_argument(
        "--arm",
        default=TrialConfig.arm,
        choices=tuple(ARMS),
        help="arm-exo model: arm_exo (planar, 2 joints) or arm4 (3D: shoulder flexion, abduction, rotation, elbow)",
    )
    parser.add_argument(
        "--endpoint",
        default=TrialConfig.endpoint,
        choices=tuple(ENDPOINTS),
        metavar="NAME",
        help="primary endpoint: fm_proxy_change (the probe's continuous proxy, default), fm_ue_true_change (FM-UE "
        "without rater error), fm_ue_change (FM-UE as rated), or the change of another probe measure (positive is "
        f"better): {', '.join(n for n, e in ENDPOINTS.items() if not e.fm_scale)}",
    )
    parser.add_argument(
        "--block-duration",
        type=block_duration,
        default=TrialConfig.block_duration,
        metavar="SECONDS",
        help=f"simulated seconds per block, {MIN_BLOCK_DURATION:g} to {MAX_BLOCK_DURATION:g}",
    )
    parser.add_argument(
        "--policies",
        nargs="+",
        required=True,
        metavar="P",
        help="policy JSON file, clinical:FILE, fixed:CONTROLLER,STRATEGY, random, none or heuristic",
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="trial directory")
    parser.add_argument(
        "--seed", type=seed, default=TrialConfig.seed, help="seed of the cohort and of every block and probe"
    )
    add_engine_options(parser)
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
        "--session-practice",
        type=session_practice,
        default=SESSION_PRACTICE,
        metavar="SECONDS",
        help="seconds of practice a session stands for",
    )
    parser.add_argument(
        "--rest", type=rest, default=REST_BETWEEN_BLOCKS, metavar="SECONDS", help="supported rest between blocks, s"
    )
    parser.add_argument(
        "--hours-between", type=hours_between, default=HOURS_BETWEEN_SESSIONS, metavar="H", help="h between sessions"
    )
    parser.add_argument(
        "--days-since-stroke",
        type=finite_float(0.0, 36500.0, what="days"),
        nargs=2,
        metavar=("LOW", "HIGH"),
        help="time since stroke at entry, days (default: the card's chronic 180-3650; e.g. 14 30: subacute)",
    )
    parser.add_argument(
        "--uncertainty",
        type=uncertainty,
        default=0,
        metavar="K",
        help="repeat the trial over K physiology draws of the card's uncertain population parameters, --patients "
        "new patients in each; trial.json's comparisons gain p_better, p_mcid and sign_flips (2 to 1000)",
    )
    parser.add_argument("--spec", metavar="SPEC.json", help="CaMDP spec (default: the clinical design's spec)")
    parser.add_argument("--no-record", action="store_true", help="do not write trial.rrd")
    parser.add_argument("--no-plots", action="store_true", help="do not write the figures")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def interrupted_hint(args: argparse.Namespace) -> str | None:
    """What the one line of an interrupted trial adds: where the finished courses are kept."""
    if not Path(args.out, "manifest.json").exists():  # stopped before it started: nothing to keep
        return None
    return f"the finished courses are kept in {args.out}: run again with --resume to continue"


def run(args: argparse.Namespace) -> int:
    """Run the trial and print the summary; returns the exit status (1 if a course failed)."""
    out = check_output_dir("--out", args.out)
    if args.spec is not None:
        check_input_file("--spec", args.spec)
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
        days_since_stroke=tuple(args.days_since_stroke) if args.days_since_stroke else None,
        uncertainty=args.uncertainty,
        arm=args.arm,
        endpoint=args.endpoint,
    )

    def event(msg: str) -> None:
        print(f"camdp trial: {msg}", file=sys.stderr)

    say_if_compiling("trial")
    with ExitStack() as stack:
        executor = make_executor(stack, workers=args.workers, scheduler=args.scheduler, on_event=event)
        result = run_trial(
            config,
            out,
            executor,
            resume=args.resume,
            progress=not args.no_progress,
            record=not args.no_record,
            plots=not args.no_plots,
            on_event=event,
            batch=args.batch,
        )
    print((out / "summary.md").read_text(encoding="utf-8"))
    return 1 if result.failed else 0
