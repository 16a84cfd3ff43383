"""High layer: the Co-adaptive MDP (CaMDP), its solvers and the paper's procedures.

Pure numpy/scipy over finite factored models; knows nothing of MuJoCo or Rerun.

Subpackages and modules, one idea each:

- :mod:`~high_layer.model`: the frozen factored :class:`~high_layer.model.CaMDP`; :mod:`~high_layer.joint`: the one
  owner of the joint index order and the Kronecker (flat) view; :mod:`~high_layer.operators`:
  structured factor products;
- :mod:`high_layer.solvers`: evaluation, improvement rules, co-adaptation, exact and structured solvers,
  asymptotics (Lemmas 1-2);
- :mod:`high_layer.transitions`: the transitions table (record, readers);
- :mod:`high_layer.estimation`: estimating a CaMDP from transitions, the factorization test;
- :mod:`~high_layer.spec`, :mod:`~high_layer.policy_io`, :mod:`~high_layer.jsonfile`: files;
  :mod:`~high_layer.examples`: the paper's numerical example.

Every public name below is loaded from its one defining module on first use, so ``import high_layer``
stays light (no pandas, scipy.stats or pyarrow until estimation is used).
"""

from __future__ import annotations

import importlib
from typing import Any, Final

#: Defining module -> the public names it exports (each name listed once).
_EXPORTS: Final[dict[str, tuple[str, ...]]] = {
    "high_layer.solvers.asymptotics": (
        "AverageReward",
        "average_reward",
        "discount_gaps",
        "stationary_distribution",
    ),
    "high_layer.solvers.coadapt": (
        "CoadaptResult",
        "coadapt",
        "schedule_agents",
    ),
    "high_layer.solvers.evaluation": (
        "PolicyEvaluation",
        "bellman_residual",
        "evaluate_policies",
        "evaluate_policy",
        "joint_policy_transition",
        "policy_transition",
    ),
    "high_layer.examples": (
        "paper_example",
        "paper_policy",
        "paper_policy_number",
        "random_camdp",
    ),
    "high_layer.solvers.improvement": (
        "Greedy",
        "PIAlike",
        "Revised",
        "RuleStep",
        "agent_scores",
    ),
    "high_layer.solvers.greedy": (
        "GreedyChoice",
        "greedy_choice",
    ),
    "high_layer.joint": (
        "ergodicity_report",
        "expected_reward",
        "joint_mdp",
        "joint_reward",
        "joint_transition",
        "state_index",
        "state_unravel",
    ),
    "high_layer.model": (
        "CaMDP",
        "Labels",
        "ModelError",
        "RewardRule",
        "check_policy",
    ),
    "high_layer.operators.decentralized": (
        "DecentralizedTransition",
        "apply_policy_transition",
        "observation_scores",
        "policy_reward",
    ),
    "high_layer.operators.centralized": (
        "apply_joint_policy_transition",
        "check_joint_policy",
        "joint_policy_reward",
        "q_values",
    ),
    "high_layer.policy_io": (
        "Policy",
        "PolicyError",
        "load_policy",
        "save_policy",
    ),
    "high_layer.solvers.enumeration": (
        "DecentralizedResult",
        "best_decentralized",
        "enumerate_decentralized",
        "n_decentralized_policies",
    ),
    "high_layer.solvers.centralized": (
        "CentralizedResult",
        "centralized_optimum",
        "centralized_policy_iteration",
        "centralized_value_iteration",
        "joint_from_decentralized",
    ),
    "high_layer.limits": (
        "AUTO_DENSE_MAX_STATES",
        "DENSE_MAX_STATES",
        "ENUMERATION_MAX",
        "MIXED_MIN_STATES",
    ),
    "high_layer.spec": (
        "SpecError",
        "load_camdp",
        "save_camdp",
    ),
    "high_layer.solvers.krylov": (
        "KrylovInfo",
        "KrylovSolution",
        "evaluate_joint_policy",
        "evaluate_structured",
        "solve_policy_system",
    ),
    "high_layer.estimation.estimator": (
        "EstimationError",
        "FactoredEstimate",
        "Factors",
        "TransitionCounts",
        "count_transitions",
        "dirichlet_posterior_mean",
        "estimate_camdp",
    ),
    "high_layer.estimation.study": (
        "EstimatorComparison",
        "JointEstimate",
        "compare_estimators",
        "estimate_joint",
        "joint_error",
        "sample_transitions",
    ),
    "high_layer.estimation.posterior": (
        "PosteriorPolicyAnalysis",
        "posterior_policy_analysis",
        "sample_posterior",
    ),
    "high_layer.estimation.factorization": (
        "FactorizationReport",
        "FactorTest",
        "factorization_test",
        "g_test_conditional",
    ),
    "high_layer.transitions.schema": (
        "TRANSITION_COLUMNS",
        "TransitionArrays",
        "TransitionRecord",
        "TransitionsError",
        "infer_sizes",
        "transition_arrays",
        "transitions_frame",
        "validate_transitions",
    ),
    "high_layer.transitions.load": (
        "TransitionsLoadError",
        "load_transitions",
    ),
}

_MODULE_OF: Final[dict[str, str]] = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str) -> Any:
    """Load ``name`` from its defining module on first use."""
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'high_layer' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(__all__) | set(globals()))
