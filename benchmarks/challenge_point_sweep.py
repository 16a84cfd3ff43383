"""Whether the robot-policy contrast still flips sign with the error constant of the learning signal.

The old recovery model learned through a peaked challenge-point function of the tracking error with
``e* = 0.2 rad``; on a 9-patient cohort (4 sessions x 12 blocks) assist-as-needed minus transparent
was +0.28 [0.08, 0.48] FM-proxy points at ``e* = 0.1``, +0.05 at 0.2 and -0.31 [-0.51, -0.11] at 0.4.
The model now learns through a saturating error term ``1 - exp(-e / e_s)`` whose scale has a
literature range on the parameter card (uniform 0.05-0.4 rad) and a session's plasticity saturates.

This script runs the same small trial (by default 9 patients, 4 sessions x 12 blocks of 10 s,
``fixed:assist_as_needed,active`` against ``fixed:transparent,active``, paired by seed, on a cohort
seed not used anywhere in calibration) once per value of ``error_scale`` (every patient's drawn value
replaced by it), and prints per value the paired difference with its Student-t 95 % interval of

- the FM-UE change (0-66, with rater noise: the primary endpoint),
- the error-free FM-UE change (no rater noise),
- the FM-proxy change (the old endpoint).

Usage::

    python benchmarks/challenge_point_sweep.py [--values 0.05 0.1 0.2 0.4] [--patients 9]
        [--sessions 4] [--blocks 12] [--seed 20] [--batch 6]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import Any

from sims.trial.config import TrialConfig
from sims.trial.course import run_course_group
from sims.trial.results import CourseResult
from sims.trial.runner import make_tasks
from sims.trial.stats import paired_difference

AAN, TRANSPARENT = "fixed:assist_as_needed,active", "fixed:transparent,active"


def run_value(config: TrialConfig, error_scale: float, batch: int) -> dict[str, list[CourseResult]]:
    """The courses of both policies with every patient's ``error_scale`` set to ``error_scale``."""
    payloads = [
        dataclasses.replace(t.payload, recovery=t.payload.recovery.replace(error_scale=error_scale))
        for t in make_tasks(config)
    ]
    courses: list[CourseResult] = []
    for i in range(0, len(payloads), batch):
        courses += run_course_group(payloads[i : i + batch]).courses
    by: dict[str, list[CourseResult]] = {p: [] for p in config.policies}
    for p, c in zip(payloads, courses, strict=True):
        by[p.policy_name].append(c)
    for name in by:
        by[name].sort(key=lambda c: c.index)
    return by


def _fmt(d: Any) -> str:
    return f"{d.diff.mean:+.2f} [{d.diff.lo:+.2f}, {d.diff.hi:+.2f}]"


def main() -> None:
    """Parse the arguments, run the sweep, print one row per value."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--values", type=float, nargs="+", default=[0.05, 0.1, 0.2, 0.4])
    ap.add_argument("--patients", type=int, default=9)
    ap.add_argument("--sessions", type=int, default=4)
    ap.add_argument("--blocks", type=int, default=12)
    ap.add_argument("--seed", type=int, default=20)
    ap.add_argument("--batch", type=int, default=6, help="courses run in lockstep (batched blocks)")
    args = ap.parse_args()
    config = TrialConfig(
        patients=args.patients, sessions=args.sessions, blocks=args.blocks, policies=(AAN, TRANSPARENT),
        seed=args.seed,
    )  # fmt: skip
    print(
        f"{args.patients} patients x {args.sessions} sessions x {args.blocks} blocks, seed {args.seed}; "
        "assist-as-needed minus transparent, paired, mean [95 % t CI]"
    )
    print("| error_scale (rad) | FM-UE change | FM-UE change, no rater noise | FM-proxy change | seconds |")
    print("|---|---|---|---|---|")
    for value in args.values:
        t0 = time.perf_counter()
        by = run_value(config, value, args.batch)
        a, b = by[AAN], by[TRANSPARENT]
        fm = paired_difference("aan", [c.fm_ue_change for c in a], "tr", [c.fm_ue_change for c in b])
        true = [[c.post.fm_ue_true - c.baseline.fm_ue_true for c in arm] for arm in (a, b)]
        fm_true = paired_difference("aan", true[0], "tr", true[1])
        proxy = paired_difference("aan", [c.endpoint for c in a], "tr", [c.endpoint for c in b])
        print(f"| {value:g} | {_fmt(fm)} | {_fmt(fm_true)} | {_fmt(proxy)} | {time.perf_counter() - t0:.0f} |")


if __name__ == "__main__":
    main()
