"""Whether a replication's few simulated blocks per session give the endpoint of the trial's twelve.

A published trial at its published n is affordable only if each session is simulated with few
blocks (``camdp replicate --blocks``, default 2): each block then stands for half a session of
practice instead of a twelfth. This script checks that shortcut against the trial's path on a
held-out set of patients (seed 777, used nowhere else): the same protocol arms, the same patients
(screening does not depend on the blocks), once with ``--blocks B`` for every B given, and prints per
arm and week the mean error-free FM-UE change (no rater noise) for each B and the paired difference
of each B against the largest, with its Student-t 95 % interval. Tolerance: the difference is judged
against a quarter of the FM-UE's SEM (0.6 of 2.46 points) -- far below what a trial could see.

Usage::

    python benchmarks/replication_blocks.py [--protocol lo2010] [--n 12] [--blocks 2 12] [--workers 2]
        [--weeks 12]
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np
from scipy import stats

from sims.replication.protocol import load_protocol
from sims.replication.runner import ReplicationConfig, run_replication
from sims.runtime.executors import make_executor

TOLERANCE = 0.6  # FM-UE points: a quarter of the SEM of 2.46 (the card's)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--protocol", default="lo2010")
    ap.add_argument("--n", type=int, default=12, help="patients per arm")
    ap.add_argument("--blocks", type=int, nargs="+", default=[2, 12])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=777)
    args = ap.parse_args()
    protocol = load_protocol(args.protocol)
    arms = [a.name for a in protocol.arms if a.therapy != "none"]
    changes: dict[int, dict[tuple[str, float], list[float]]] = {}
    with tempfile.TemporaryDirectory() as tmp, ExitStack() as stack:
        ex = make_executor(stack, workers=args.workers, scheduler=None, on_event=print)
        for b in args.blocks:
            t0 = time.perf_counter()
            config = ReplicationConfig(protocols=(protocol,), n=args.n, seed=args.seed, blocks=b)
            result = run_replication(config, Path(tmp) / f"b{b}", ex, progress=False, plots=False)
            per: dict[tuple[str, float], list[float]] = {}
            for arm in arms:
                for c in sorted(result.courses[protocol.name][arm], key=lambda c: c.slot):
                    for a in c.assessments:
                        key = (arm, a.week)
                        per.setdefault(key, []).append(a.fm_ue_true - c.baseline.fm_ue_true)
            changes[b] = per
            print(f"blocks {b}: {len(result.outcomes)} patients in {time.perf_counter() - t0:.0f} s")
    ref = max(args.blocks)
    print(f"\n{protocol.name}, {args.n} patients per arm, seed {args.seed}: error-free FM-UE change (points)")
    print("| arm | week | " + " | ".join(f"{b} blocks" for b in args.blocks) + " | difference vs "
          f"{ref} blocks [95 % CI] | within {TOLERANCE} |")  # fmt: skip
    print("|---|---|" + "---|" * len(args.blocks) + "---|---|")
    for key in sorted(changes[ref]):
        means = [float(np.mean(changes[b][key])) for b in args.blocks]
        cells = []
        for b in args.blocks:
            if b == ref:
                continue
            d = np.asarray(changes[b][key]) - np.asarray(changes[ref][key])
            half = float(stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else math.nan
            ok = abs(d.mean()) + half <= TOLERANCE
            cells.append(
                f"{b}: {d.mean():+.2f} [{d.mean() - half:+.2f}, {d.mean() + half:+.2f}] | {'yes' if ok else 'no'}"
            )
        print(f"| {key[0]} | {key[1]:g} | " + " | ".join(f"{m:.2f}" for m in means) + " | " + "; ".join(cells) + " |")


if __name__ == "__main__":
    main()
