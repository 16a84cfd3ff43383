"""Estimate the clinical CaMDP from an exploration table and analyse it: fit, policy, centralized cost, coverage.

:func:`estimate_clinical` is :func:`high_layer.estimation.estimator.estimate_camdp` (the one estimator)
with the clinical labels; :func:`analyse` adds what issue 14 asks of the estimate: the targeted
factor tests (:func:`high_layer.estimation.independence.factor_tests`, with the hidden preset as a
candidate parent), the best decentralized policy, the centralized alternative and what the
decentralized restriction costs (:mod:`sims.clinical.centralized`), and the coverage of the rows the
policy rests on (:func:`sims.exploration.coverage_report <sims.exploration.coverage.coverage_report>`).

Run ``python -m sims.clinical.analysis TABLE.parquet`` to print the analysis of a saved table
(:func:`sims.exploration.explore <sims.exploration.session.explore>`).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import pandas as pd

from high_layer.estimation.estimator import FactoredEstimate, estimate_camdp
from high_layer.estimation.independence import IndependenceTest, factor_tests
from high_layer.estimation.posterior import posterior_policy_analysis
from high_layer.model import Labels
from high_layer.solvers.enumeration import best_decentralized
from high_layer.transitions.schema import TRANSITION_COLUMNS
from sims.clinical.centralized import (
    CentralizedModel,
    DecentralizationCost,
    decentralization_cost,
    estimate_centralized,
)
from sims.designs.clinical import ClinicalAbstraction
from sims.episode.actions import REST
from sims.exploration import Coverage, coverage_report

__all__ = [
    "CONTROLLERS",
    "GAMMA",
    "PRIOR_ALPHA",
    "STRATEGIES",
    "ClinicalAnalysis",
    "analyse",
    "clinical_labels",
    "estimate_clinical",
    "initial_distribution",
    "main",
]

#: The patient's actions: practise actively, or a supported rest in place of the block.
STRATEGIES: Final = ("active", REST)
#: The robot's actions: the low layer's controllers.
CONTROLLERS: Final = ("transparent", "assist_as_needed", "passive_tracking", "resistive")
#: Discount per block: an effective horizon of 20 blocks, a session and a half of 12 blocks.
GAMMA: Final = 0.95
#: Symmetric Dirichlet prior per row. Small, because impairment (in the shared factor) never
#: changes within a session: every pseudo-count on another shared state is a jump of impairment
#: class the data never show (alpha = 0.1 puts 0.6 / (n + 0.9) of a visited row there). An
#: unvisited row is uniform whatever alpha; the coverage report flags decisions resting on one.
PRIOR_ALPHA: Final = 0.1


def clinical_labels() -> Labels:
    """State labels of :class:`~.ClinicalAbstraction`; actions :data:`STRATEGIES` x :data:`CONTROLLERS`."""
    st = ClinicalAbstraction.state_labels()
    return Labels(S0=st["S0"], Ss=st["Ss"], S1=st["S1"], A0=STRATEGIES, A1=CONTROLLERS)


def estimate_clinical(table: pd.DataFrame, *, alpha: float = PRIOR_ALPHA, gamma: float = GAMMA) -> FactoredEstimate:
    """The factored estimate of the clinical CaMDP (product reward rule) from an exploration table."""
    labels = clinical_labels()
    sizes = (len(labels.S0), len(labels.Ss), len(labels.S1), len(labels.A0), len(labels.A1))
    return estimate_camdp(
        table[list(TRANSITION_COLUMNS)],
        sizes=sizes,
        alpha=alpha,
        gamma=gamma,
        reward="product",
        labels=labels,
        source="exploration",
    )


def initial_distribution(table: pd.DataFrame, shape: tuple[int, int, int]) -> np.ndarray:
    """Where sessions start: the empirical distribution of the first block's state, shape (N,)."""
    first = table[table["block"] == table.groupby("episode")["block"].transform("min")]
    s = np.ravel_multi_index((first["s0"].to_numpy(), first["ss"].to_numpy(), first["s1"].to_numpy()), shape)
    mu = np.bincount(s, minlength=int(np.prod(shape))).astype(np.float64)
    return mu / mu.sum()


@dataclass(frozen=True, eq=False)
class ClinicalAnalysis:
    """What :func:`analyse` found.

    Attributes
    ----------
    estimate : FactoredEstimate
    tests : tuple of IndependenceTest
    pi0 : ndarray of int, shape (S0, Ss)
    pi1 : ndarray of int, shape (S1, Ss)
    objective : float
        The decentralized policy's value on the factored model, weighed by ``init``.
    method : str
        How the decentralized policy was found.
    centralized : CentralizedModel
    cost : DecentralizationCost
    coverage : Coverage
    init : ndarray, shape (N,)
    posterior : high_layer.estimation.posterior.PosteriorPolicyAnalysis or None
        ``draws`` Dirichlet draws of the estimate, each solved (None with ``draws = 0``).
    posterior_seconds : float
    """

    estimate: FactoredEstimate
    tests: tuple[IndependenceTest, ...]
    pi0: np.ndarray
    pi1: np.ndarray
    objective: float
    method: str
    centralized: CentralizedModel
    cost: DecentralizationCost
    coverage: Coverage
    init: np.ndarray
    posterior: Any = None
    posterior_seconds: float = 0.0


def analyse(
    table: pd.DataFrame, *, alpha: float = PRIOR_ALPHA, seed: int = 0, n_permutations: int = 999, draws: int = 1000
) -> ClinicalAnalysis:
    """Estimate, test, solve (decentralized and centralized), check coverage, sample the posterior (``draws``)."""
    est = estimate_clinical(table, alpha=alpha)
    model = est.model
    tests = factor_tests(table, extra_parents=("preset",), n_permutations=n_permutations, seed=seed)
    mu = initial_distribution(table, model.state_shape)
    best = best_decentralized(model, init_dist=mu.reshape(model.state_shape), seed=seed, starts=16)
    central = estimate_centralized(table, model, prior_weight=1.0)
    cost = decentralization_cost(central, best.pi0, best.pi1, mu)
    cov = coverage_report(table, model.sizes, best.pi0, best.pi1, model.labels)
    post, seconds = None, 0.0
    if draws:
        t0 = time.perf_counter()
        post = posterior_policy_analysis(est, best.pi0, best.pi1, draws=draws, seed=seed, init_dist=mu)
        seconds = time.perf_counter() - t0
    return ClinicalAnalysis(
        est, tests, best.pi0, best.pi1, float(best.objective), best.method, central, cost, cov, mu, post, seconds
    )


def posterior_lines(analysis: ClinicalAnalysis) -> list[str]:
    """The posterior summary: value interval, regret, and how often each agent's choice survives a draw."""
    post = analysis.posterior
    if post is None:
        return []
    lab = analysis.estimate.model.labels
    lo, hi = post.value_interval()
    reg = np.quantile(post.regret(), [0.5, 0.975])
    out = [
        f"{post.draws} posterior draws in {analysis.posterior_seconds:.2f} s: value {np.median(post.value):.3f} "
        f"[{lo:.3f}, {hi:.3f}], regret vs each draw's centralized optimum median {reg[0]:.3f} (97.5 % {reg[1]:.3f})",
        "P(the policy's choice is the best response), per shared state: patient by participation, robot by assistance",
    ]
    for ss, name in enumerate(lab.Ss):
        p0 = " ".join(f"{x:.2f}" for x in post.support0[:, ss])
        p1 = " ".join(f"{x:.2f}" for x in post.support1[:, ss])
        out.append(f"  {name:20s} patient [{p0}]  robot [{p1}]")
    return out


def policy_lines(analysis: ClinicalAnalysis) -> list[str]:
    """The decentralized policy as text: per shared state, the patient's and the robot's choice per own state."""
    lab = analysis.estimate.model.labels
    lines = []
    for ss, name in enumerate(lab.Ss):
        patient = ", ".join(f"{lab.S0[s0].split()[0]}: {lab.A0[analysis.pi0[s0, ss]]}" for s0 in range(len(lab.S0)))
        robot = ", ".join(f"{lab.S1[s1].split()[0]}: {lab.A1[analysis.pi1[s1, ss]]}" for s1 in range(len(lab.S1)))
        lines.append(f"{name:20s} patient [{patient}]  robot [{robot}]")
    return lines


def centralized_lines(analysis: ClinicalAnalysis, table: pd.DataFrame) -> list[str]:
    """The centralized optimum in the joint states the exploration visited (state -> strategy/controller)."""
    model = analysis.estimate.model
    lab = model.labels
    A1 = len(lab.A1)
    seen = np.unique(np.ravel_multi_index((table["s0"], table["ss"], table["s1"]), model.state_shape))
    out = []
    for s in seen:
        s0, ss, s1 = np.unravel_index(int(s), model.state_shape)
        a0, a1 = divmod(int(analysis.cost.pi[s]), A1)
        out.append(f"({lab.S0[s0]}; {lab.Ss[ss]}; {lab.S1[s1]}) -> {lab.A0[a0]}/{lab.A1[a1]}")
    return out


def main() -> None:
    """Print the analysis of a saved exploration table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("table", type=Path, help="exploration table (.parquet) from sims.exploration.explore")
    parser.add_argument("--alpha", type=float, default=PRIOR_ALPHA)
    args = parser.parse_args()
    table = pd.read_parquet(args.table)
    a = analyse(table, alpha=args.alpha)
    print(f"{len(table)} transitions; decentralized policy ({a.method}), value {a.objective:.4f} on the factored model")
    print("\nFactor tests (family-wise 0.05, Bonferroni):")
    for t in a.tests:
        flag = "DEPENDS" if t.violated else "-"
        print(
            f"  {t.factor} on {t.parent:7s} given {','.join(t.given):9s} n={t.n} G={t.statistic:6.1f} df={t.df:3d} "
            f"p_perm={t.p_permutation:.4f} w={t.effect:.2f} w80={t.detectable:.2f}  {flag}"
        )
    print("\nDecentralized policy:")
    print("\n".join("  " + line for line in policy_lines(a)))
    c = a.cost
    print(
        f"\nOn the joint model: centralized {c.value_centralized:.4f}, decentralized {c.value_decentralized:.4f}, "
        f"cost {c.cost:.4f} ({100 * c.relative:.1f} %); same joint action in {100 * c.agree:.0f} % of joint states"
    )
    print("Centralized optimum in visited joint states:")
    print("\n".join("  " + line for line in centralized_lines(a, table)))
    summary: dict[str, Any] = a.coverage.summary()
    print("\n" + "\n".join(posterior_lines(a)))
    print("\nCoverage:", {k: v for k, v in summary.items() if k != "prior_only_decisions"})
    print(f"Decisions resting on the prior alone: {len(a.coverage.prior_only)} of {a.coverage.decisions}")
    print("\n".join("  " + line for line in a.coverage.prior_only))


if __name__ == "__main__":
    main()
