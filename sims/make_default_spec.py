"""Regenerate the NIHSS-like rehabilitation CaMDP spec ``sims/data/rehab_camdp.json`` from simulated rollouts.

(The ``nihss`` design of :mod:`sims.designs`; the default spec is the clinical one,
:mod:`sims.clinical.build`.)

Method (seeded, so the files are reproducible): for every patient preset (mild, moderate, severe)
run ``--episodes`` (6) episodes of ``--blocks`` (12) blocks of ``--block-duration`` (20) s with uniformly random
(strategy, controller) pairs (:class:`sims.episode.loop.RandomSchedule <sims.schedules.RandomSchedule>`), pool the
transitions, and estimate the spec with :func:`high_layer.estimation.estimator.estimate_camdp`, the project's one
estimator: each factor from its own counts (Definition 1), with a clinical Dirichlet prior: every
transition row gets ``--prior-weight`` pseudo-transitions spread as "mostly stay, sometimes move
one step" (:func:`clinical_prior`), so that pairs the rollouts never tried in a state stay
plausible (a rating rarely jumps two grades in one block) instead of uniform. Rewards are the
estimator's: the mean observed reward of each ``(s, a, s')`` cell, else of its ``(s, a)`` row,
else of the factor. The actions are ``A0 = (active, passive)`` (the
two strategies the patient model designates for the CaMDP) and ``A1`` = the four controllers;
``gamma = 0.95`` (an effective horizon of about 20 blocks, a session), product reward rule.

It then writes the best decentralized policy of the spec to ``sims/data/default_policy.json``.

Run: ``python -m sims.make_default_spec`` (about 1.5 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Final

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from high_layer.estimation.estimator import Factors, estimate_camdp
from high_layer.model import CaMDP, Labels, RewardRule
from high_layer.policy_io import save_policy
from high_layer.solvers.enumeration import best_decentralized
from high_layer.spec import save_camdp
from high_layer.transitions.schema import empty_transitions
from sims.abstraction import Abstraction
from sims.designs import DESIGNS
from sims.episode.loop import EpisodeConfig, RandomSchedule, run_episode

__all__ = ["build_spec", "clinical_prior", "clinical_prior_factors", "main", "placeholder_spec", "rollouts"]

STRATEGIES: Final = ("active", "passive")
CONTROLLERS: Final = ("transparent", "assist_as_needed", "passive_tracking", "resistive")
PATIENT_PRESETS: Final = ("mild", "moderate", "severe")
GAMMA: Final = 0.95


def clinical_prior(n: int, stay: float = 0.6) -> NDArray[np.float64]:
    """Row-stochastic prior ``(n, n)``: stay with ``stay``, move one step up or down with the rest, split evenly.

    At the ends of the scale the whole remainder goes to the one neighbour.
    """
    if n == 1:
        return np.ones((1, 1))
    P = np.zeros((n, n))
    idx = np.arange(n)
    P[idx, idx] = stay
    up, down = idx[:-1], idx[1:]
    P[up, up + 1] += (1 - stay) / 2
    P[down, down - 1] += (1 - stay) / 2
    P[0, 1] += (1 - stay) / 2
    P[n - 1, n - 2] += (1 - stay) / 2
    return P


def clinical_prior_factors(labels: Labels, prior_weight: float) -> Factors:
    """The clinical prior as Dirichlet pseudo-counts per factor: ``prior_weight * clinical_prior(n)`` on every row."""
    return Factors(*(prior_weight * clinical_prior(len(names)) for names in (labels.S0, labels.Ss, labels.S1)))


def build_spec(table: pd.DataFrame, labels: Labels, *, prior_weight: float = 2.0, gamma: float = GAMMA) -> CaMDP:
    """The CaMDP of pooled transitions with the clinical prior, estimated by :func:`~.estimate_camdp`.

    Parameters
    ----------
    table : pandas.DataFrame
        Transitions table (columns of :class:`high_layer.transitions.schema.TransitionRecord`).
    labels : Labels
        Names (and so sizes) of states and actions.
    prior_weight : float
        Pseudo-transitions per row, spread by :func:`clinical_prior` (no symmetric part: ``alpha = 0``).
    gamma : float
    """
    sizes = (len(labels.S0), len(labels.Ss), len(labels.S1), len(labels.A0), len(labels.A1))
    est = estimate_camdp(
        table,
        sizes=sizes,
        alpha=0.0,
        prior=clinical_prior_factors(labels, prior_weight),
        gamma=gamma,
        reward=RewardRule.PRODUCT,
        labels=labels,
        source="rollouts",
    )
    return est.model


def default_labels() -> Labels:
    """State labels of :class:`sims.abstraction.Abstraction`; actions (active, passive) x the 4 controllers."""
    st = Abstraction.state_labels()
    return Labels(S0=st["S0"], Ss=st["Ss"], S1=st["S1"], A0=STRATEGIES, A1=CONTROLLERS)


def placeholder_spec() -> CaMDP:
    """The clinical prior alone (no data), used to bootstrap the rollouts' action labels."""
    return build_spec(empty_transitions(), default_labels())


def rollouts(*, episodes: int, blocks: int, block_duration: float, seed: int) -> pd.DataFrame:
    """Pooled transitions of random-schedule episodes over the patient presets (episode index unique)."""
    spec = placeholder_spec()
    tables = []
    k = 0
    for patient in PATIENT_PRESETS:
        for _ in range(episodes):
            cfg = EpisodeConfig(
                blocks=blocks,
                seed=seed,
                patient=patient,
                block_duration=block_duration,
                episode=k,
                schedule=RandomSchedule(),
                abstraction="nihss",
            )
            tables.append(run_episode(cfg, spec=spec).transitions)
            k += 1
    return pd.concat(tables, ignore_index=True)


def main() -> None:
    """Regenerate the spec and the default policy."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6, help="episodes per patient preset (default 6)")
    parser.add_argument("--blocks", type=int, default=12, help="blocks per episode (default 12)")
    parser.add_argument("--block-duration", type=float, default=20.0, help="seconds per block (default 20)")
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--prior-weight", type=float, default=2.0)
    parser.add_argument("--out", type=Path, default=DESIGNS["nihss"].spec_path)
    parser.add_argument("--policy-out", type=Path, default=DESIGNS["nihss"].policy_path)
    parser.add_argument("--table-out", type=Path, default=None, help="also write the pooled table (.csv/.parquet)")
    args = parser.parse_args()
    start = time.perf_counter()
    table = rollouts(episodes=args.episodes, blocks=args.blocks, block_duration=args.block_duration, seed=args.seed)
    if args.table_out is not None:
        if args.table_out.suffix == ".csv":
            table.to_csv(args.table_out, index=False)
        else:
            table.to_parquet(args.table_out)
    spec = build_spec(table, default_labels(), prior_weight=args.prior_weight)
    save_camdp(spec, args.out)
    best = best_decentralized(spec)
    save_policy(
        args.policy_out,
        best.pi0,
        best.pi1,
        spec.labels,
        actions_as="label",
        meta={
            "comment": f"best decentralized policy ({best.method}) of {args.out.name}",
            "objective": round(float(best.objective), 6),
        },
    )
    visits = table.groupby(["a0", "a1"]).size()
    print(f"{len(table)} transitions in {time.perf_counter() - start:.1f} s; visits per (a0, a1):")
    print(visits.to_string())
    print(f"wrote {args.out} and {args.policy_out} (objective {best.objective:.4f}, {best.method})")


if __name__ == "__main__":
    main()
