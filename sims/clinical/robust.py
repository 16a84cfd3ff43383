"""The robust clinical policy: the best decentralized policy over the Dirichlet posterior of the estimate.

The shipped clinical policy (:mod:`sims.clinical.build`) is the best decentralized policy of the
*posterior mean* of the clinical CaMDP. This module solves instead for the policy that does best
across ``--draws`` models drawn from the estimate's Dirichlet posterior
(:func:`high_layer.estimation.posterior.sample_posterior`), by the mean of its value (the Bayesian
expected value) or a low percentile of it (:func:`high_layer.solvers.robust.robust_decentralized`,
which says why each criterion and cites the literature), starting from the nominal policy of the
same table. Both policies are then judged on *held-out* posterior draws (another seed), because the
policy chosen on a sample looks better on that sample than it is (the optimizer's curse; Smith &
Winkler 2006, Manage Sci 52:311).

Why the physiology draws do not enter here: the clinical CaMDP's states and transitions are those
of blocks within a session (fatigue, performance, participation), estimated from exploration
sessions that run no between-session recovery (:mod:`sims.exploration.session`); the recovery card's
uncertain parameters act between sessions and on the trial's endpoint, not on these transitions. So
the model uncertainty of the policy is the posterior's, and the physiology's uncertainty is
judged where it acts: in a robust held-out trial (``camdp trial --uncertainty K``) of the policies.

Run::

    python -m sims.clinical.robust --sessions 8 --warm-sessions 4 --draws 200 --out-dir runs/robust_policy
    python -m sims.clinical.robust --table runs/explore.parquet --criterion percentile --quantile 0.1 ...

Writes ``clinical_robust_policy.json`` and ``clinical_nominal_policy.json`` (policy files of the
clinical labels: ``camdp trial --policies clinical:DIR/clinical_robust_policy.json``) and
``robust_policy.json`` (the criterion, both policies' values on the held-out draws, the command).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from high_layer.estimation.posterior import sample_posterior
from high_layer.files import atomic_write_json
from high_layer.policy_io import save_policy
from high_layer.solvers.enumeration import best_decentralized
from high_layer.solvers.robust import CRITERIA, policy_objectives, robust_decentralized
from sims.clinical.analysis import estimate_clinical, initial_distribution
from sims.clinical.build import designs
from sims.designs.clinical import ClinicalAbstraction
from sims.exploration import explore, rerate

__all__ = ["RobustClinicalPolicy", "main", "robust_clinical_policy"]


@dataclass(frozen=True, eq=False)
class RobustClinicalPolicy:
    """The nominal and the robust policy of one table, and how they fare on held-out posterior draws.

    Attributes
    ----------
    nominal, robust : (ndarray, ndarray)
        ``(pi0, pi1)`` of each, shapes (S0, Ss) and (S1, Ss).
    labels : Labels
        The clinical CaMDP's labels.
    criterion : str
    quantile : float or None
    draws, holdout : int
        Posterior draws solved on, and held-out draws judged on.
    held_out : ndarray, shape (2, holdout)
        ``J_m`` of the nominal (row 0) and the robust (row 1) policy on each held-out draw.
    """

    nominal: tuple[np.ndarray, np.ndarray]
    robust: tuple[np.ndarray, np.ndarray]
    labels: Any
    criterion: str
    quantile: float | None
    draws: int
    holdout: int
    held_out: np.ndarray

    def summary(self) -> dict[str, Any]:
        """Both policies on the held-out draws: mean, 10th percentile, and how often the robust one wins."""
        nom, rob = self.held_out
        changed = int(np.sum(self.nominal[0] != self.robust[0]) + np.sum(self.nominal[1] != self.robust[1]))
        return {
            "criterion": self.criterion,
            "quantile": self.quantile,
            "draws": self.draws,
            "holdout_draws": self.holdout,
            "decisions_changed": changed,
            "nominal": {"mean": float(nom.mean()), "p10": float(np.quantile(nom, 0.1))},
            "robust": {"mean": float(rob.mean()), "p10": float(np.quantile(rob, 0.1))},
            "p_robust_better": float(np.mean(rob > nom)),
            "mean_gain": float(np.mean(rob - nom)),
            "mean_gain_mcse": float(np.std(rob - nom, ddof=1) / np.sqrt(len(rob))),
        }


def robust_clinical_policy(
    table: pd.DataFrame,
    *,
    draws: int = 200,
    holdout: int = 1000,
    criterion: str = "mean",
    quantile: float = 0.1,
    seed: int = 0,
    starts: int = 16,
) -> RobustClinicalPolicy:
    """Estimate the clinical CaMDP from ``table``, then solve the nominal and the robust policy.

    Parameters
    ----------
    table : pandas.DataFrame
        An exploration table of the clinical abstraction
        (:func:`sims.exploration.explore <sims.exploration.session.explore>`).
    draws : int
        Posterior draws the robust policy is solved on (seed ``seed``).
    holdout : int
        Posterior draws both are judged on (seed ``seed + 1``).
    criterion : {"mean", "percentile"}
    quantile : float
        Of the percentile criterion.
    seed : int
    starts : int
        Co-adaptation starts of the nominal policy (as the shipped one: 16).
    """
    est = estimate_clinical(table)
    model = est.model
    mu = initial_distribution(table, model.state_shape)
    nominal = best_decentralized(model, init_dist=mu.reshape(model.state_shape), seed=seed, starts=starts)
    sample = sample_posterior(est, draws, seed=seed)
    robust = robust_decentralized(model, sample, init_dist=mu, criterion=criterion, quantile=quantile,  # type: ignore[arg-type]
                                  starts=[(nominal.pi0, nominal.pi1)], random_starts=2, seed=seed)  # fmt: skip
    held = sample_posterior(est, holdout, seed=seed + 1)
    J = policy_objectives(model, held, [(nominal.pi0, nominal.pi1), (robust.pi0, robust.pi1)], init_dist=mu)
    return RobustClinicalPolicy(
        nominal=(np.asarray(nominal.pi0), np.asarray(nominal.pi1)),
        robust=(np.asarray(robust.pi0), np.asarray(robust.pi1)),
        labels=model.labels,
        criterion=criterion,
        quantile=quantile if criterion == "percentile" else None,
        draws=draws,
        holdout=holdout,
        held_out=J,
    )


def main(argv: list[str] | None = None) -> None:
    """Explore (or read a saved table), solve the nominal and the robust policy, write both and the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=8, help="balanced exploration sessions per preset (8)")
    parser.add_argument("--warm-sessions", type=int, default=4, help="sessions per preset that start tired (4)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--table", type=Path, help="a saved exploration table (.parquet) instead of exploring")
    parser.add_argument("--table-out", type=Path, help="write the exploration table (.parquet)")
    parser.add_argument("--draws", type=int, default=200, help="posterior draws to solve on (200)")
    parser.add_argument("--holdout", type=int, default=1000, help="held-out posterior draws to judge on (1000)")
    parser.add_argument("--criterion", choices=CRITERIA, default="mean")
    parser.add_argument("--quantile", type=float, default=0.1, help="of the percentile criterion (0.1)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out-dir", type=Path, required=True)
    args = parser.parse_args(argv)
    for name in ("sessions", "draws", "holdout", "workers"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')}: expected a positive integer, got {getattr(args, name)}")
    if not 0.0 < args.quantile < 1.0:
        parser.error(f"--quantile: expected a number in (0, 1), got {args.quantile}")
    start = time.perf_counter()
    if args.table is not None:
        if not args.table.is_file():
            parser.error(f"--table: {args.table} is not a file")
        table = rerate(pd.read_parquet(args.table), ClinicalAbstraction())
    else:
        explored = [explore(d, workers=args.workers) for d in designs(args.sessions, args.warm_sessions)]
        table = pd.concat(explored).reset_index(drop=True)
    if args.table_out is not None:
        table.to_parquet(args.table_out)
    res = robust_clinical_policy(table, draws=args.draws, holdout=args.holdout, criterion=args.criterion,
                                 quantile=args.quantile, seed=args.seed)  # fmt: skip
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    for name, (pi0, pi1) in (("nominal", res.nominal), ("robust", res.robust)):
        comment = f"{name} decentralized policy of the clinical CaMDP (python -m sims.clinical.robust)"
        save_policy(out / f"clinical_{name}_policy.json", pi0, pi1, res.labels, actions_as="label",
                    meta={"comment": comment})  # fmt: skip
    summary = res.summary() | {
        "table": {"transitions": len(table), "sessions": int(table["episode"].nunique())},
        "seed": args.seed,
        "seconds": time.perf_counter() - start,
    }
    atomic_write_json(out / "robust_policy.json", summary, indent=2)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
