"""``camdp calibrate``: choose a calibrated recovery parameter on the protocols marked calibration.

Example::

    camdp calibrate lo2010 --parameter session_gain --factors 0.5 1 2 --out runs/calibrate --workers 2
    camdp calibrate lo2010 --parameter session_gain --factors 0.5 1 2 --out runs/calibrate --resume

Every factor replicates the calibration protocols with each patient's draw of the parameter times the
factor (``DIR/factor-F``, a ``camdp replicate`` study each); the loss is the mean squared z-score of
the simulated rows against the published ones. Only protocols whose role is ``calibration`` and only
card entries whose origin is ``calibrated`` are accepted. The card is not edited: the value to write
is printed and kept in ``DIR/calibration.json`` and ``DIR/calibration.md``. Validation protocols are
then replicated with ``camdp replicate`` on other seeds and reported as they come out.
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
    factor,
    positive_int,
    say_if_compiling,
    seed,
)
from sims.replication.calibration import calibrate
from sims.replication.runner import ReplicationConfig, protocols_of
from sims.runtime.executors import make_executor

__all__ = ["add_arguments", "interrupted_hint", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``camdp calibrate``."""
    parser.add_argument("protocols", nargs="+", metavar="PROTOCOL", help="calibration protocol(s): file or name")
    parser.add_argument("--parameter", required=True, help="a recovery parameter marked calibrated in the card")
    parser.add_argument("--factors", nargs="+", type=factor, required=True, metavar="F",
                        help="factors on the parameter to try (> 0)")  # fmt: skip
    parser.add_argument("--out", required=True, metavar="DIR", help="calibration directory")
    parser.add_argument("--n", type=count(2), default=None, metavar="N", help="patients per arm (default: published)")
    parser.add_argument("--seed", type=seed, default=ReplicationConfig.seed, help="seed of every patient")
    parser.add_argument("--blocks", type=positive_int, default=ReplicationConfig.blocks, help="blocks per session")
    parser.add_argument("--block-duration", type=block_duration, default=ReplicationConfig.block_duration,
                        metavar="SECONDS", help="simulated seconds per block")  # fmt: skip
    add_engine_options(parser)
    parser.add_argument("--resume", action="store_true", help="continue, skipping finished patients")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def interrupted_hint(args: argparse.Namespace) -> str | None:
    """Where the finished replications of an interrupted calibration are kept."""
    if not Path(args.out).is_dir():
        return None
    return f"the finished patients are kept in {args.out}: run again with --resume to continue"


def run(args: argparse.Namespace) -> int:
    """Run the calibration grid and print the table; returns the exit status."""
    out = check_output_dir("--out", args.out)
    protocols = protocols_of(args.protocols)

    def event(msg: str) -> None:
        print(f"camdp calibrate: {msg}", file=sys.stderr)

    say_if_compiling("calibrate")
    with ExitStack() as stack:
        executor = make_executor(stack, workers=args.workers, scheduler=args.scheduler, on_event=event)
        calibrate(protocols, args.parameter, args.factors, out, executor, n=args.n, seed=args.seed,
                  blocks=args.blocks, block_duration=args.block_duration, resume=args.resume,
                  progress=not args.no_progress, on_event=event)  # fmt: skip
    print((out / "calibration.md").read_text(encoding="utf-8"))
    return 0
