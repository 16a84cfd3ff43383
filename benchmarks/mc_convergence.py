"""Monte-Carlo convergence of a robust trial's conclusions: how many physiology draws and patients are enough.

A robust trial (``camdp trial ... --uncertainty K``) answers each comparison with a mixture over K
draws of the card's uncertain population parameters, ``--patients`` patients nested in each
(:mod:`sims.trial.robust`). This script re-analyses a finished one on nested subsets, the first
``k`` draws and the first ``m`` patients of each (the same seeds: a subset is what a smaller trial
with the same ``--seed`` would have run), and prints for every comparison the difference, its 95 %
interval, ``p_better`` and their Monte-Carlo standard errors (Morris, White & Crowther 2019, Stat Med
38:2074, the MCSE of a mean over independent repetitions) against ``k`` and ``m``. If the MCSE falls
as ``1 / sqrt(k)`` (the column ``MCSE sqrt(k)`` then stays level) the draws are independent
repetitions and the MCSE of a larger trial can be read off: ``k`` draws for a target MCSE ``t`` are
about ``(MCSE_K sqrt(K) / t)^2``. Nothing is simulated: it reads ``trial.json``.

Usage::

    python benchmarks/mc_convergence.py TRIAL_DIR [--target-mcse 0.01]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from sims.trial.robust import RobustError, robust_comparison


def _mcid(report: dict[str, Any]) -> float:
    """The MCID the trial used for its overall comparison (chronic or subacute)."""
    for comp in report["robust"]["comparisons"]:
        if "mcid" in comp["overall"]:
            return float(comp["overall"]["mcid"])
    return 4.25


def _sizes(full: int) -> list[int]:
    """2, 3, 5, ... up to ``full``: the nested subset sizes."""
    sizes = sorted({s for s in (2, 3, 5, 10, 20, 50, 100, 200, 500, 1000) if s < full} | {full})
    return [s for s in sizes if s >= 2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trial", type=Path, help="directory of a robust trial (camdp trial ... --uncertainty K)")
    parser.add_argument("--target-mcse", type=float, default=0.01, help="MCSE of the difference to plan for")
    args = parser.parse_args(argv)
    path = args.trial / "trial.json"
    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        print(f"mc_convergence: {path}: cannot read a trial report ({exc})", file=sys.stderr)
        return 2
    if "robust" not in report:
        print(f"mc_convergence: {path} is not a robust trial (run camdp trial with --uncertainty K)", file=sys.stderr)
        return 2
    cfg = report["config"]
    n, draws = int(cfg["patients"]), int(cfg["uncertainty"])
    mcid = _mcid(report)
    per = {name: p["per_patient"] for name, p in report["policies"].items()}
    names = list(cfg["policies"])
    print(f"{args.trial}: {draws} physiology draws x {n} patients, endpoint {report['endpoint']}, MCID {mcid:g}; "
          f"the first k draws and the first m patients of each")  # fmt: skip
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            ea, eb = per[a], per[b]

            def diff(j: int, ea: list[Any] = ea, eb: list[Any] = eb) -> float | None:
                x, y = ea[j], eb[j]
                return None if x is None or y is None else float(x["endpoint"]) - float(y["endpoint"])

            print(f"\n{a} - {b}")
            print(f"  {'k':>4s} {'m':>4s}  {'diff':>8s} {'95 % interval':>20s} {'MCSE':>8s} {'MCSE sqrt(k)':>12s} "
                  f"{'p_better':>8s} {'MCSE':>6s}  sign flips")  # fmt: skip
            last = None
            for m in _sizes(n):
                for k in _sizes(draws):
                    rows = [[diff(d * n + j) for j in range(m)] for d in range(k)]
                    try:
                        rc = robust_comparison(a, b, rows, mcid=mcid)
                    except RobustError as exc:
                        print(f"  {k:4d} {m:4d}  {exc}")
                        continue
                    se = rc.mcse["diff"]
                    lo, hi = rc.ci
                    print(f"  {k:4d} {m:4d}  {rc.diff:+8.4f} [{lo:+8.4f}, {hi:+8.4f}] {se:8.4f} "
                          f"{se * math.sqrt(k):12.4f} {rc.p_better:8.3f} {rc.mcse['p_better']:6.3f}  "
                          f"{'yes' if rc.sign_flips else 'no'}")  # fmt: skip
                    if m == n and k == draws:
                        last = se
            if last is not None and last > 0:
                need = math.ceil((last * math.sqrt(draws) / args.target_mcse) ** 2)
                print(f"  draws for an MCSE of {args.target_mcse:g} on the difference at m = {n}: about {need} "
                      f"(from the full trial's MCSE {last:.4f} at k = {draws}, as 1 / sqrt(k))")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
