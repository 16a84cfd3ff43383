"""``camdp sensitivity``: which uncertain physiology drives a trial question (Morris screening, Sobol' indices).

Example::

    camdp sensitivity --policies fixed:assist_as_needed,active fixed:transparent,active --patients 8
        --sessions 2 --blocks 4 --method morris --budget 4 --out runs/sens --workers 2   # (one line)
    camdp sensitivity ... --method sobol --budget 16 --parameters session_gain error_scale slacking_rate
    camdp sensitivity ... --out runs/sens --resume        # after an interruption
    camdp sensitivity --policies fixed:assist_as_needed,active fixed:transparent,active --protocol lo2010
        --patients 8 --method morris --budget 4 --out runs/sens_lo2010   # on Lo 2010's patients and calendar

The question: the mean over a small virtual cohort of the change of the error-free FM-UE (post-course
probe minus baseline) under policy A minus policy B, each course run by the trial's machinery
(``camdp trial``'s policies, sessions, blocks, probes and seeds). The parameters: the population
centres of the parameter card's distributed recovery entries (``--parameters``, default all of them;
a log-normal's median moves by up to one geometric SD, a beta's mean by one SD, a uniform's
half-range window slides inside its range: :mod:`low_layer.patient.recovery.population`). Common
random numbers: every parameter sample meets the same patients (the same body, the same quantiles of
every recovery parameter) with the same block and probe noise. ``--budget`` is SALib's N: Morris
trajectories (``N (D + 1)`` parameter samples) or Sobol' base points, a power of 2 (``N (D + 2)``
samples); each sample costs ``2 x --patients`` courses. Every course is one task of the study runtime:
one study per ``--out``, ``--resume`` continues it and gives the same output. With ``--protocol``
(instead of ``--sessions``) the patients are screened to a replication protocol's inclusion and both
policies follow one of its arms' calendar and dose; the answer is the change to its last assessment
week (:mod:`sims.sensitivity.config`). Writes
``sensitivity.json`` (the question, the space, the indices with 95 % bootstrap intervals, ``n_runs``)
and ``sensitivity.png``.
"""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from pathlib import Path

from sims.cli.options import (
    add_engine_options,
    block_duration,
    check_output_dir,
    count,
    positive_int,
    say_if_compiling,
    seed,
)
from sims.replication.protocol import shipped_protocols
from sims.replication.runner import ReplicationConfig
from sims.runtime.executors import make_executor
from sims.sensitivity.config import METHODS, SUBGROUPS, SensitivityConfig, SensitivityError
from sims.sensitivity.runner import run_sensitivity
from sims.sensitivity.screening import screened_parameters

__all__ = ["add_arguments", "interrupted_hint", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``camdp sensitivity``."""
    parser.add_argument("--policies", nargs=2, required=True, metavar=("A", "B"),
                        help="the two policies compared (A minus B), as camdp trial names them")  # fmt: skip
    parser.add_argument("--subgroup", choices=SUBGROUPS, default=None,
                        help="every patient of one severity preset (default: the three in turn)")  # fmt: skip
    parser.add_argument("--patients", type=count(2), default=SensitivityConfig.patients, help="cohort size (>= 2)")
    parser.add_argument("--sessions", type=positive_int, default=None,
                        help="therapy sessions per course (required without --protocol; not with it)")  # fmt: skip
    parser.add_argument("--blocks", type=positive_int, default=None,
                        help="blocks per session (required without --protocol; with it: the simulated blocks each "
                             f"session is split into, default {ReplicationConfig.blocks})")  # fmt: skip
    shipped = ", ".join(p.stem for p in shipped_protocols())
    parser.add_argument("--protocol", default=None, metavar="FILE",
                        help="ask the question on a replication protocol's population and calendar (a TOML "
                             f"file or a shipped name: {shipped})")  # fmt: skip
    parser.add_argument("--protocol-arm", default=None, metavar="ARM",
                        help="with --protocol: the arm whose schedule both policies follow (default: the first "
                             "arm with therapy sessions)")  # fmt: skip
    parser.add_argument("--block-duration", type=block_duration, default=SensitivityConfig.block_duration,
                        metavar="SECONDS", help="simulated seconds per block")  # fmt: skip
    parser.add_argument("--method", choices=METHODS, required=True, help="morris (screening) or sobol")
    parser.add_argument("--budget", type=count(2), required=True, metavar="N",
                        help="Morris trajectories, or Sobol' base points (a power of 2)")  # fmt: skip
    parser.add_argument("--parameters", nargs="+", default=None, metavar="NAME",
                        help="recovery entries to vary (default: every physiology entry of the card)")  # fmt: skip
    parser.add_argument("--screened", default=None, metavar="FILE",
                        help="vary what a Morris screen kept: its sensitivity.json (or folder); parameters "
                             "with mu_star >= 0.1 x the largest, most influential first")  # fmt: skip
    parser.add_argument("--screened-top", type=count(1), default=None, metavar="K",
                        help="with --screened: at most the K most influential")  # fmt: skip
    parser.add_argument("--levels", type=count(2, 20), default=SensitivityConfig.levels,
                        help="Morris grid levels (even)")  # fmt: skip
    parser.add_argument("--resamples", type=count(10), default=SensitivityConfig.resamples,
                        help="bootstrap resamples of the intervals")  # fmt: skip
    parser.add_argument("--out", required=True, metavar="DIR", help="study directory")
    parser.add_argument("--seed", type=seed, default=SensitivityConfig.seed,
                        help="seed of the cohort, every block and probe, the design and the bootstrap")  # fmt: skip
    add_engine_options(parser)
    parser.add_argument("--resume", action="store_true", help="continue the study in DIR, skipping finished courses")
    parser.add_argument("--no-plots", action="store_true", help="do not write sensitivity.png")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def interrupted_hint(args: argparse.Namespace) -> str | None:
    """Where the finished courses of an interrupted study are kept."""
    if not Path(args.out, "manifest.json").exists():
        return None
    return f"the finished courses are kept in {args.out}: run again with --resume to continue"


def _table(report: dict) -> str:
    params = report["parameters"]
    if report["method"] == "morris":
        rows = sorted(params.items(), key=lambda kv: -(kv[1]["mu_star"] or 0.0))
        head = f"{'parameter':<36} {'mu*':>9} {'95 % interval':>21} {'sigma':>9}"
        lines = [f"{n:<36} {p['mu_star']:9.4f} [{p['mu_star_ci'][0]:8.4f}, {p['mu_star_ci'][1]:8.4f}] "
                 f"{p['sigma']:9.4f}" for n, p in rows]  # fmt: skip
    else:
        rows = sorted(params.items(), key=lambda kv: -(kv[1]["ST"] or 0.0))
        head = f"{'parameter':<36} {'S1':>7} {'95 % interval':>17} {'ST':>7} {'95 % interval':>17}"
        lines = [f"{n:<36} {p['S1']:7.3f} [{p['S1_ci'][0]:6.3f}, {p['S1_ci'][1]:6.3f}] {p['ST']:7.3f} "
                 f"[{p['ST_ci'][0]:6.3f}, {p['ST_ci'][1]:6.3f}]" for n, p in rows]  # fmt: skip
    q = report["question"]
    top = (f"{q['contrast']}: mean FM-UE change difference {q['answer_mean']:+.4f} points over the design "
           f"(SD {q['answer_sd']:.4f}, range {q['answer_range'][0]:+.4f} to {q['answer_range'][1]:+.4f}); "
           f"{report['method']}, {report['n_samples']} samples, {report['n_runs']} courses")  # fmt: skip
    return "\n".join([top, "", head, *lines])


def run(args: argparse.Namespace) -> int:
    """Run the study and print its indices; returns the exit status (1 if a course failed)."""
    out = check_output_dir("--out", args.out)
    if args.screened is not None and args.parameters:
        raise SensitivityError("--screened, --parameters: give one or the other")
    parameters = tuple(args.parameters or ())
    if args.screened is not None:
        parameters = screened_parameters(args.screened, top=args.screened_top)
        print(f"camdp sensitivity: the screen kept {len(parameters)}: {' '.join(parameters)}", file=sys.stderr)
    elif args.screened_top is not None:
        raise SensitivityError("--screened-top: only with --screened")
    if args.protocol is not None:
        if args.sessions is not None:
            raise SensitivityError("--sessions: not with --protocol (the protocol's arm sets the sessions)")
        sessions, blocks = SensitivityConfig.sessions, ReplicationConfig.blocks if args.blocks is None else args.blocks
    else:
        missing = [o for o, v in (("--sessions", args.sessions), ("--blocks", args.blocks)) if v is None]
        if missing:
            raise SensitivityError(f"{', '.join(missing)}: required (or --protocol FILE)")
        sessions, blocks = args.sessions, args.blocks
    config = SensitivityConfig(
        policies=tuple(args.policies),
        method=args.method,
        budget=args.budget,
        patients=args.patients,
        sessions=sessions,
        blocks=blocks,
        block_duration=args.block_duration,
        subgroup=args.subgroup,
        parameters=parameters,
        seed=args.seed,
        levels=args.levels,
        resamples=args.resamples,
        protocol=args.protocol,
        protocol_arm=args.protocol_arm,
    )

    def event(msg: str) -> None:
        print(f"camdp sensitivity: {msg}", file=sys.stderr)

    say_if_compiling("sensitivity")
    with ExitStack() as stack:
        executor = make_executor(stack, workers=args.workers, scheduler=args.scheduler, on_event=event)
        result = run_sensitivity(config, out, executor, resume=args.resume, progress=not args.no_progress,
                                 plots=not args.no_plots, on_event=event)  # fmt: skip
    if result.report is None:
        event(f"{len(result.failed)} course(s) failed, so no indices were computed; run again with --resume")
        return 1
    print(_table(result.report))
    print(f"\nwall time {result.wall_seconds:.1f} s; wrote {out / 'sensitivity.json'}")
    return 0
