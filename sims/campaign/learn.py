"""What a campaign learns with: its abstraction and spec, the exploration schedule, and the solve over eta.

**Solve** on the estimate by co-adaptation, the patient (Agent0) with Revised Policy Improvement
(Procedure 1, threshold ``eta``, to limit switches of the therapy plan), the robot greedy, for every
``eta`` of the grid; the learned policy is the one at ``eta_learned``. When co-adaptation oscillates
(outcome ``"cycle"``, the paper's non-stationarity), the joint policy of the cycle with the highest
value on the estimate is taken.

``eta`` values are relative: the absolute threshold is ``eta * scale`` with ``scale`` the mean value
of the starting policy on the estimate, because Revised PI compares gaps in value units
(:func:`high_layer.solvers.improvement.agent_scores` with ``aggregate="mean"``).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from high_layer.model import CaMDP, check_policy
from high_layer.policy_io import load_policy
from high_layer.solvers.coadapt import coadapt
from high_layer.solvers.evaluation import evaluate_policy
from high_layer.solvers.improvement import Greedy, Revised
from sims.campaign.config import CampaignConfig
from sims.designs import design_named
from sims.schedules import EpsilonGreedySchedule, RandomSchedule

__all__ = ["campaign_abstraction", "exploration_schedule", "policy_key", "solve_grid", "spec_path", "start_policy"]


def campaign_abstraction(config: CampaignConfig) -> str:
    """The abstraction that rates the campaign's blocks: a design name of :data:`sims.designs.DESIGNS <.DESIGNS>`.

    An :class:`~sims.episode.config.EpisodeConfig` resolves it (its abstraction, block duration and
    supported rest between blocks: none for ``nihss``, 60 s for ``clinical``, the regime its shipped
    spec was estimated in and the trial's).
    """
    return config.abstraction


def spec_path(config: CampaignConfig) -> Path:
    """The spec file (sizes, labels, gamma, reward rule): ``config.spec``, else the abstraction's shipped one."""
    if config.spec:
        return Path(config.spec)

    return design_named(config.abstraction).spec_path


def start_policy(spec: CaMDP, config: CampaignConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Where co-adaptation (and epsilon-greedy exploration) starts.

    ``nihss``: the shipped ``default_policy.json`` when it fits the spec (as campaigns always did);
    ``clinical``: the first action everywhere (``active`` with a ``transparent`` robot), not the shipped
    ``clinical_policy.json``, so that nothing learned from the shipped estimate's exploration enters a
    closed loop that must learn from its own. A policy that does not fit the spec: the first action everywhere.
    """
    if config is None or config.abstraction == "nihss":
        path = design_named("nihss").policy_path
        if path.exists():
            try:
                pi0, pi1 = load_policy(path, spec)
                return check_policy(spec, pi0, pi1)
            except ValueError:
                pass
    S0, Ss, S1 = spec.state_shape
    return check_policy(spec, np.zeros((S0, Ss), int), np.zeros((S1, Ss), int))


def exploration_schedule(config: CampaignConfig, spec: CaMDP) -> Any:
    """Uniformly random pairs, or epsilon-greedy around :func:`start_policy`."""
    if config.exploration == "random":
        return RandomSchedule()
    pi0, pi1 = start_policy(spec, config)
    return EpsilonGreedySchedule(pi0.tolist(), pi1.tolist(), config.epsilon)


def policy_key(pi0: np.ndarray, pi1: np.ndarray) -> str:
    """A short, stable, file-safe name for a joint policy (its action digits)."""
    digits = "".join(map(str, np.asarray(pi0).ravel())) + "-" + "".join(map(str, np.asarray(pi1).ravel()))
    return "policy_" + hashlib.sha1(digits.encode()).hexdigest()[:10]


def solve_grid(model: CaMDP, etas: tuple[float, ...], config: CampaignConfig | None = None) -> list[dict[str, Any]]:
    """Co-adapt on ``model`` once per relative ``eta``; one JSON-ready dict per eta (see the module docstring).

    Returns
    -------
    list of dict
        ``eta, eta_abs, pi0, pi1, outcome, iterations, model_switches_a0, model_switches_a1,
        model_value, key`` (:func:`policy_key`).
    """
    start0, start1 = start_policy(model, config)
    scale = float(np.mean(np.abs(evaluate_policy(model, start0, start1).V))) or 1.0
    solved = []
    for eta in etas:
        res = coadapt(model, start0, start1, rule0=Revised(eta * scale), rule1=Greedy(), aggregate="mean",
                      max_iter=200)  # fmt: skip
        pi0, pi1 = res.final
        if res.outcome == "cycle" and res.cycle_start is not None:
            # an oscillation never settles: take the cycle's best joint policy on the estimate
            best = res.cycle_start + int(np.argmax(res.objective[res.cycle_start :]))
            pi0, pi1 = res.pi0[best], res.pi1[best]
        solved.append(
            {
                "eta": eta,
                "eta_abs": eta * scale,
                "pi0": pi0.tolist(),
                "pi1": pi1.tolist(),
                "outcome": res.outcome,
                "iterations": res.iterations,
                "model_switches_a0": int(res.switches[:, 0].sum()) if res.iterations else 0,
                "model_switches_a1": int(res.switches[:, 1].sum()) if res.iterations else 0,
                "model_value": float(evaluate_policy(model, pi0, pi1).objective()),
                "key": policy_key(pi0, pi1),
            }
        )
    return solved
