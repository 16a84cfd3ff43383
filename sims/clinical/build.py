"""Build the clinical CaMDP spec and its policies from exploration sessions (issue 14).

Method (seeded, reproducible; the seeds are disjoint from every trial cohort's):

1. Exploration (:mod:`sims.exploration`), in the trial's regime (10 s blocks, 60 s supported rest
   between blocks, 12 blocks a session): ``--sessions`` (24) sessions per preset with balanced
   actions (seed :data:`sims.exploration.EXPLORATION_SEED <sims.exploration.design.EXPLORATION_SEED>`), plus
   ``--warm-sessions`` (12) per preset that start tired (6 blocks of unassisted practice first; seed
   ``EXPLORATION_SEED + 4``), so that the tiring and fatigued states the policy decides in are visited.
2. The factored estimate, :func:`sims.clinical.analysis.estimate_clinical`
   (:func:`high_layer.estimation.estimator.estimate_camdp`, Dirichlet ``alpha = 0.1``, product rule,
   ``gamma = 0.95``), written to ``sims/data/clinical_camdp.json``.
3. Its best decentralized policy (:func:`high_layer.solvers.enumeration.best_decentralized`,
   weighed by where sessions start), ``sims/data/clinical_policy.json``.
4. The centralized alternative (:mod:`sims.clinical.centralized`) and its optimal policy,
   ``sims/data/clinical_centralized_policy.json``; the analysis (factor tests, decentralization
   cost, coverage) is printed.

Run: ``python -m sims.clinical.build`` (about 15 minutes on 2 cores), or
``python -m sims.clinical.build --table A.parquet,B.parquet`` to rebuild from saved tables.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pandas as pd

from high_layer.policy_io import save_policy
from high_layer.spec import save_camdp
from low_layer.model import ARMS
from sims.clinical.analysis import CONTROLLERS, STRATEGIES, analyse, centralized_lines, policy_lines, posterior_lines
from sims.clinical.policy import save_centralized
from sims.designs.clinical import ClinicalAbstraction
from sims.exploration import EXPLORATION_SEED, ExplorationDesign, explore, rerate

__all__ = ["DATA", "designs", "main"]

DATA = Path(__file__).resolve().parents[1] / "data"


def designs(sessions: int, warm_sessions: int, arm: str = "arm_exo") -> list[ExplorationDesign]:
    """The two exploration designs of the shipped spec (see the module docstring), on ``arm``."""
    out = [ExplorationDesign(sessions=sessions, seed=EXPLORATION_SEED, arm=arm)]
    if warm_sessions:
        out.append(
            ExplorationDesign(
                sessions=warm_sessions,
                seed=EXPLORATION_SEED + 4,
                warmup=6,
                warmup_every=1,
                first_episode=1000,
                arm=arm,
            )
        )
    return out


def main() -> None:
    """Explore (or read saved tables), estimate, solve, write the spec and both policies."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=24, help="balanced sessions per preset (default 24)")
    parser.add_argument("--warm-sessions", type=int, default=12, help="sessions per preset that start tired (12)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--table", type=str, default=None, help="comma-separated saved tables instead of exploring")
    parser.add_argument("--table-out", type=Path, default=None, help="write the pooled table (.parquet)")
    parser.add_argument(
        "--arm", default="arm_exo", choices=tuple(ARMS), help="arm-exo model the exploration runs on (arm_exo)"
    )
    parser.add_argument(
        "--out-dir", type=Path, default=None, help="where to write (default: the shipped sims/data, runs/clinical_ARM)"
    )
    args = parser.parse_args()
    if args.out_dir is None:  # the shipped spec is the planar arm's: another arm's never overwrites it
        args.out_dir = DATA if args.arm == "arm_exo" else Path("runs") / f"clinical_{args.arm}"
    args.out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    if args.table:
        table = pd.concat([pd.read_parquet(p) for p in args.table.split(",")], ignore_index=True)
        table = rerate(table, ClinicalAbstraction())  # the current thresholds and rewards
    else:
        table = pd.concat(
            [explore(d, workers=args.workers) for d in designs(args.sessions, args.warm_sessions, args.arm)]
        )
        table = table.reset_index(drop=True)
    if args.table_out is not None:
        table.to_parquet(args.table_out)
    a = analyse(table)
    model = a.estimate.model
    out = args.out_dir
    save_camdp(model, out / "clinical_camdp.json")
    save_policy(
        out / "clinical_policy.json",
        a.pi0,
        a.pi1,
        model.labels,
        actions_as="label",
        meta={
            "comment": f"best decentralized policy ({a.method}) of clinical_camdp.json (python -m sims.clinical.build)",
            "objective": round(a.objective, 6),
        },
    )
    save_centralized(
        out / "clinical_centralized_policy.json",
        a.cost.pi,
        STRATEGIES,
        CONTROLLERS,
        meta={
            "comment": "centralized optimum of the joint model of the same table (sims.clinical.centralized)",
            "value": round(a.cost.value_centralized, 6),
        },
    )
    print(f"{len(table)} transitions, {table['episode'].nunique()} sessions, {time.perf_counter() - start:.0f} s")
    print("\n".join(policy_lines(a)))
    c = a.cost
    print(
        f"joint model: centralized {c.value_centralized:.4f}, decentralized {c.value_decentralized:.4f}, "
        f"cost {c.cost:.4f} ({100 * c.relative:.1f} %)"
    )
    print("\n".join(centralized_lines(a, table)))
    print("\n".join(posterior_lines(a)))
    print(f"prior-only decisions: {len(a.coverage.prior_only)} of {a.coverage.decisions}")
    print("\n".join(a.coverage.prior_only))
    print(f"wrote {out / 'clinical_camdp.json'}, clinical_policy.json, clinical_centralized_policy.json")


if __name__ == "__main__":
    main()
