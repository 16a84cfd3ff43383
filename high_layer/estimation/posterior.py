"""How sure is a policy? The Dirichlet posterior of an estimate, sampled and solved draw by draw.

A :class:`~high_layer.estimation.estimator.FactoredEstimate` is a posterior mean; each transition
row ``(s, a)`` of each factor has the posterior ``Dirichlet(counts + prior)``
(:class:`FactoredEstimate.prior <high_layer.estimation.estimator.FactoredEstimate>`). :func:`posterior_policy_analysis`
draws ``K`` models from it (every row independently, by normalized Gamma variates), and for every draw, batched over
draws:

* evaluates the given decentralized policy ``(pi0, pi1)`` exactly (stacked dense solves): the
  posterior distribution of its value, per joint state and under the initial distribution;
* finds the centralized optimum by policy iteration (stacked solves, tie-aware greedy steps of
  :func:`high_layer.solvers.greedy.greedy_choice`): the probability that each action is optimal at
  each abstract joint state, and the value the policy leaves on the table;
* scores each agent's actions at each of its observations against the other agent's policy, as
  the improvement rules do (:func:`high_layer.solvers.improvement.agent_scores`, summed over the
  unobserved factor): the probability that each action is that agent's best response, i.e. how
  often the policy's own choice survives a posterior draw.

Rewards are the estimate's (mean observed component rewards); only the transitions are sampled.
Rows that have neither visits nor prior mass (``alpha = 0`` and unvisited) have no posterior; they
are drawn from the flat ``Dirichlet(1, ..., 1)`` and counted in
:class:`PosteriorPolicyAnalysis.improper_rows <high_layer.estimation.posterior.PosteriorPolicyAnalysis>`.

The joint matrices are dense (``K x |A0||A1| x N x N`` floats per chunk of draws), so the model may
have at most :data:`high_layer.limits.AUTO_DENSE_MAX_STATES` joint states; the default
rehabilitation spec has 45. ``benchmarks/bench_posterior.py`` times 1000 draws on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from high_layer.estimation.estimator import EstimationError, FactoredEstimate, Factors
from high_layer.limits import AUTO_DENSE_MAX_STATES
from high_layer.model import check_policy
from high_layer.solvers.evaluation import initial_distribution
from high_layer.solvers.greedy import greedy_choice
from high_layer.solvers.stacked import stacked_joint as _joint_batch
from high_layer.solvers.stacked import stacked_values as _evaluate

__all__ = ["PosteriorPolicyAnalysis", "posterior_policy_analysis", "sample_posterior"]

#: Bytes of the stacked joint transitions of one chunk of draws (``chunk x A x N x N`` float64).
_CHUNK_BYTES: Final = 64 * 2**20


def sample_posterior(estimate: FactoredEstimate, draws: int, *, seed: int | np.random.Generator = 0) -> Factors:
    """Draw factor transition arrays from the estimate's Dirichlet posterior.

    Parameters
    ----------
    estimate : FactoredEstimate
    draws : int
        Number of draws ``K >= 1``.
    seed : int or numpy.random.Generator

    Returns
    -------
    Factors
        ``P0`` of shape (K, A0, S0, S0), ``Ps`` (K, A0, A1, Ss, Ss), ``P1`` (K, A1, S1, S1); every
        row of every draw sums to 1.
    """
    if int(draws) != draws or draws < 1:
        raise EstimationError(f"draws: must be an integer >= 1, got {draws!r}")
    rng = np.random.default_rng(seed)
    out = []
    for N, c in zip(estimate.counts.counts, estimate.prior, strict=True):
        conc = N + c
        flat = conc.sum(-1, keepdims=True) == 0  # no data and no prior: the flat Dirichlet
        conc = np.where(flat, 1.0, conc)
        G = rng.standard_gamma(np.broadcast_to(conc, (int(draws), *conc.shape)))
        out.append(G / G.sum(-1, keepdims=True))
    return Factors(*out)


@dataclass(frozen=True, eq=False)
class PosteriorPolicyAnalysis:
    """Posterior uncertainty of a decentralized policy's value and of the decisions it makes.

    Attributes
    ----------
    draws : int
        ``K``, the number of posterior draws.
    pi0 : ndarray of intp, shape (S0, Ss)
    pi1 : ndarray of intp, shape (S1, Ss)
        The policy analysed.
    value : ndarray, shape (K,)
        Its value under the initial distribution, per draw.
    value_states : ndarray, shape (K, S0, Ss, S1)
        Its value from each joint state, per draw.
    optimal_value : ndarray, shape (K,)
        The centralized optimum's value under the initial distribution, per draw (an upper bound).
    p_central0 : ndarray, shape (S0, Ss, S1, A0)
        Posterior probability that ``a0`` is the patient's action of the centralized optimum at
        each joint state (sums to 1 over the last axis).
    p_central1 : ndarray, shape (S0, Ss, S1, A1)
    p_best0 : ndarray, shape (S0, Ss, A0)
        Posterior probability that ``a0`` is Agent0's best response at observation ``(s0, ss)``
        with Agent1 at ``pi1`` (ties keep the policy's action).
    p_best1 : ndarray, shape (S1, Ss, A1)
        Likewise for Agent1 at ``(s1, ss)`` with Agent0 at ``pi0``.
    improper_rows : int
        Transition rows drawn from the flat Dirichlet (no data, no prior).
    unvisited : Factors
        The estimate's never-visited rows (decisions resting on the prior alone go through them).
    """

    draws: int
    pi0: NDArray[np.intp]
    pi1: NDArray[np.intp]
    value: NDArray[np.float64]
    value_states: NDArray[np.float64]
    optimal_value: NDArray[np.float64]
    p_central0: NDArray[np.float64]
    p_central1: NDArray[np.float64]
    p_best0: NDArray[np.float64]
    p_best1: NDArray[np.float64]
    improper_rows: int
    unvisited: Factors

    @property
    def support0(self) -> NDArray[np.float64]:
        """``p_best0`` at the policy's own action, shape (S0, Ss): how often its choice survives a draw."""
        return np.take_along_axis(self.p_best0, self.pi0[..., None], axis=-1)[..., 0]

    @property
    def support1(self) -> NDArray[np.float64]:
        """``p_best1`` at the policy's own action, shape (S1, Ss)."""
        return np.take_along_axis(self.p_best1, self.pi1[..., None], axis=-1)[..., 0]

    def value_interval(self, credibility: float = 0.95) -> tuple[float, float]:
        """Equal-tailed posterior interval of the policy's value (under the initial distribution)."""
        if not 0.0 < credibility < 1.0:
            raise ValueError(f"credibility: must lie in (0, 1), got {credibility}")
        tail = (1.0 - credibility) / 2.0
        lo, hi = np.quantile(self.value, [tail, 1.0 - tail])
        return float(lo), float(hi)

    def regret(self) -> NDArray[np.float64]:
        """``optimal_value - value`` per draw, shape (K,): what the decentralized policy gives up."""
        return self.optimal_value - self.value


def _q(P: NDArray, r: NDArray, V: NDArray, gamma: float) -> NDArray[np.float64]:
    """``Q[k, a, s] = r + gamma P V``."""
    return np.asarray(r + gamma * np.einsum("kasn,kn->kas", P, V), dtype=np.float64)


def _centralized(
    P: NDArray, r: NDArray, gamma: float, max_iter: int
) -> tuple[NDArray[np.intp], NDArray[np.float64], bool]:
    """Batched Howard policy iteration: optimal flat joint actions ``(k, N)``, values ``(k, N)``, converged."""
    flat = greedy_choice(r.transpose(1, 0, 2)).action  # (k, N)
    V = _evaluate(P, r, flat, gamma)
    for _ in range(max_iter):
        new = greedy_choice(_q(P, r, V, gamma).transpose(1, 0, 2), flat).action
        if np.array_equal(new, flat):
            return flat, V, True
        flat = new
        V = _evaluate(P, r, flat, gamma)
    return flat, V, False


def posterior_policy_analysis(
    estimate: FactoredEstimate,
    pi0: ArrayLike,
    pi1: ArrayLike,
    *,
    draws: int = 1000,
    seed: int | np.random.Generator = 0,
    init_dist: ArrayLike | None = None,
    max_iter: int = 100,
) -> PosteriorPolicyAnalysis:
    """Sample the estimate's posterior, solve every draw, and report how sure the policy is.

    Parameters
    ----------
    estimate : FactoredEstimate
        At most :data:`high_layer.limits.AUTO_DENSE_MAX_STATES` joint states.
    pi0 : array_like of int, shape (S0, Ss)
    pi1 : array_like of int, shape (S1, Ss)
        The decentralized policy to analyse (e.g. the best one of the posterior mean).
    draws : int
        Posterior draws ``K`` (at least 1000 for stable probabilities to about +-0.03).
    seed : int or numpy.random.Generator
    init_dist : array_like, shape (S0, Ss, S1) or (N,), optional
        Initial state distribution of the values (uniform by default, as
        :func:`high_layer.solvers.enumeration.best_decentralized`).
    max_iter : int
        Largest number of policy-iteration steps per chunk of draws.

    Returns
    -------
    PosteriorPolicyAnalysis

    Raises
    ------
    EstimationError
        On a model too large for the dense batched solves, or policy iteration not converging.
    """
    model = estimate.model
    pi0, pi1 = check_policy(model, pi0, pi1)
    N = model.n_states
    if N > AUTO_DENSE_MAX_STATES:
        raise EstimationError(
            f"posterior analysis solves dense joint systems: {N} joint states exceed "
            f"{AUTO_DENSE_MAX_STATES} (high_layer.limits.AUTO_DENSE_MAX_STATES)"
        )
    mu = initial_distribution(model.state_shape, init_dist).ravel()
    S0, Ss, S1, A0, A1 = model.sizes
    sample = sample_posterior(estimate, draws, seed=seed)
    K = int(draws)
    # the policy as flat joint actions per joint state, and the indices the agent scores sum over
    a0_s = np.broadcast_to(pi0[:, :, None], model.state_shape).ravel()
    a1_s = np.broadcast_to(pi1.T[None, :, :], model.state_shape).ravel()
    policy_flat = a0_s * A1 + a1_s  # (N,)
    value_states = np.empty((K, N))
    optimal = np.empty((K, N), dtype=np.intp)
    optimal_value = np.empty(K)
    best0 = np.zeros((S0, Ss, A0))
    best1 = np.zeros((S1, Ss, A1))
    chunk = max(1, _CHUNK_BYTES // (8 * A0 * A1 * N * N))
    for lo in range(0, K, chunk):
        hi = min(K, lo + chunk)
        P, r = _joint_batch(model, sample.P0[lo:hi], sample.Ps[lo:hi], sample.P1[lo:hi])
        k = hi - lo
        V = _evaluate(P, r, np.broadcast_to(policy_flat, (k, N)), model.gamma)
        value_states[lo:hi] = V
        flat, V_opt, ok = _centralized(P, r, model.gamma, max_iter)
        if not ok:
            raise EstimationError(f"posterior analysis: policy iteration did not converge in {max_iter} steps")
        optimal[lo:hi] = flat
        optimal_value[lo:hi] = V_opt @ mu
        Q = _q(P, r, V, model.gamma).reshape(k, A0, A1, N)
        # Agent0 scores a0 at (s0, ss) with Agent1 at pi1: sum over s1 of Q[a0, pi1[s1, ss], s]
        # (joint states are C order over (s0, ss, s1), so the sums are reshapes)
        q0 = Q[:, :, a1_s, np.arange(N)]  # (k, A0, N)
        score0 = q0.reshape(k, A0, S0, Ss, S1).sum(axis=-1)  # (k, A0, S0, Ss)
        # Agent1 scores a1 at (s1, ss) with Agent0 at pi0: sum over s0 of Q[pi0[s0, ss], a1, s]
        q1 = Q[:, a0_s, :, np.arange(N)].transpose(1, 2, 0)  # (k, A1, N); advanced indices came first
        score1 = q1.reshape(k, A1, S0, Ss, S1).sum(axis=2).transpose(0, 1, 3, 2)  # (k, A1, S1, Ss)
        b0 = greedy_choice(score0.transpose(1, 0, 2, 3), np.broadcast_to(pi0, (k, S0, Ss))).action  # (k, S0, Ss)
        b1 = greedy_choice(score1.transpose(1, 0, 2, 3), np.broadcast_to(pi1, (k, S1, Ss))).action
        best0 += (b0[..., None] == np.arange(A0)).sum(axis=0)
        best1 += (b1[..., None] == np.arange(A1)).sum(axis=0)
    c0, c1 = np.divmod(optimal, A1)
    p_central0 = (c0[..., None] == np.arange(A0)).mean(axis=0).reshape(*model.state_shape, A0)
    p_central1 = (c1[..., None] == np.arange(A1)).mean(axis=0).reshape(*model.state_shape, A1)
    improper = sum(
        int(((N_ + c).sum(-1) == 0).sum()) for N_, c in zip(estimate.counts.counts, estimate.prior, strict=True)
    )
    arrays = (value_states @ mu, value_states.reshape(K, *model.state_shape), optimal_value, p_central0, p_central1)
    value, vs, ov, pc0, pc1 = (np.ascontiguousarray(a) for a in arrays)
    pb0, pb1 = best0 / K, best1 / K
    for arr in (value, vs, ov, pc0, pc1, pb0, pb1):
        arr.setflags(write=False)
    return PosteriorPolicyAnalysis(K, pi0, pi1, value, vs, ov, pc0, pc1, pb0, pb1, improper, estimate.unvisited)
