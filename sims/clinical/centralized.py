"""The centralized (joint) alternative to Definition 1, and what the decentralized restriction costs.

Where the simulator's causal structure does not fit Definition 1 (a factor's next state depends
on the other agent's action or on another factor: :mod:`high_layer.estimation.independence`), the
paper's own alternative for hospital settings is a centralized controller that sees the whole state
and picks both actions. :func:`estimate_centralized` estimates that joint MDP from the same
transitions table, one Dirichlet row per joint ``(s, a0, a1)``, shrunk toward the factored estimate
(``prior_weight`` pseudo-transitions distributed as the factored model predicts: with no data a
joint row *is* the factored row, with many it is the data). Rewards: the mean observed global
reward of the row (the product or sum of the row's three components), shrunk the same way toward
the factored model's expected reward.

:func:`decentralization_cost` then judges both policies **on the joint model** (the less restricted
of the two): the centralized optimum against the best decentralized policy of the factored model,
mapped to joint actions ``a = (pi0[s0, ss], pi1[s1, ss])``. The difference is the value the
decentralized restriction (and the factorization it rests on) costs, as far as the data can tell.

Flat MDPs here are ``P[a, s, s']`` with ``a = a0 * A1 + a1`` and ``s`` in the C order of
:mod:`high_layer.joint`; solved by batched policy iteration (exact linear solves).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from high_layer.joint import expected_reward, joint_transition
from high_layer.model import CaMDP

__all__ = [
    "CentralizedError",
    "CentralizedModel",
    "DecentralizationCost",
    "decentralization_cost",
    "decentralized_joint_actions",
    "estimate_centralized",
    "evaluate_flat",
    "policy_iteration_flat",
]


class CentralizedError(ValueError):
    """Bad input to the centralized model; the message names it."""


@dataclass(frozen=True, eq=False)
class CentralizedModel:
    """A joint MDP over the abstract state.

    Attributes
    ----------
    P : ndarray, shape (A, N, N)
        ``P[a, s, s']``, ``a = a0 * A1 + a1``.
    R : ndarray, shape (A, N)
        Expected one-step global reward.
    counts : ndarray of int64, shape (A, N)
        Observed transitions per row.
    gamma : float
    state_shape : (int, int, int)
    action_shape : (int, int)
    """

    P: NDArray[np.float64]
    R: NDArray[np.float64]
    counts: NDArray[np.int64]
    gamma: float
    state_shape: tuple[int, int, int]
    action_shape: tuple[int, int]


def estimate_centralized(table: Any, factored: CaMDP, *, prior_weight: float = 2.0) -> CentralizedModel:
    """The joint MDP of ``table``, each row shrunk toward ``factored`` by ``prior_weight`` pseudo-transitions.

    Parameters
    ----------
    table : pandas.DataFrame or mapping
        Transitions
        (:data:`high_layer.transitions.load.TRANSITION_COLUMNS <high_layer.transitions.schema.TRANSITION_COLUMNS>`).
    factored : CaMDP
        The factored estimate of the same table (sizes, gamma, reward rule and the prior).
    prior_weight : float
        Pseudo-transitions per joint row, > 0.
    """
    if not (np.isfinite(prior_weight) and prior_weight > 0):
        raise CentralizedError(f"prior_weight: must be > 0, got {prior_weight!r}")
    S0, Ss, S1, A0, A1 = factored.sizes
    N, A = S0 * Ss * S1, A0 * A1
    arr = {}
    for c, n_c in (("s0", S0), ("ss", Ss), ("s1", S1), ("a0", A0), ("a1", A1)):
        for col in (c, f"{c}_next") if c[0] == "s" else (c,):
            try:
                v = np.asarray(table[col], dtype=np.int64)
            except KeyError:
                raise CentralizedError(f"table: missing column {col!r}") from None
            if v.size and (v.min() < 0 or v.max() >= n_c):
                raise CentralizedError(f"table: column {col!r} has values outside 0..{n_c - 1}")
            arr[col] = v
    s = (arr["s0"] * Ss + arr["ss"]) * S1 + arr["s1"]
    s2 = (arr["s0_next"] * Ss + arr["ss_next"]) * S1 + arr["s1_next"]
    a = arr["a0"] * A1 + arr["a1"]
    r0, rs, r1 = (np.asarray(table[c], dtype=np.float64) for c in ("r0", "rs", "r1"))
    r = r0 * rs * r1 if factored.reward == "product" else r0 + rs + r1
    C = np.bincount((a * N + s) * N + s2, minlength=A * N * N).reshape(A, N, N).astype(np.float64)
    n = C.sum(-1)
    W = np.bincount(a * N + s, weights=r, minlength=A * N).reshape(A, N)
    Pf = joint_transition(factored).reshape(A, N, N)
    Rf = expected_reward(factored).reshape(A, N)
    P = (C + prior_weight * Pf) / (n + prior_weight)[..., None]
    R = (W + prior_weight * Rf) / (n + prior_weight)
    return CentralizedModel(P, R, n.astype(np.int64), float(factored.gamma), (S0, Ss, S1), (A0, A1))


def evaluate_flat(P: ArrayLike, R: ArrayLike, gamma: float, pi: ArrayLike) -> NDArray[np.float64]:
    """Values ``V[..., s]`` of deterministic policies ``pi[..., s]`` (batched over leading axes).

    Parameters
    ----------
    P : ndarray, shape (..., A, N, N)
    R : ndarray, shape (..., A, N)
    gamma : float
    pi : ndarray of int, shape (..., N)
    """
    P, R, pi = np.asarray(P, dtype=np.float64), np.asarray(R, dtype=np.float64), np.asarray(pi, dtype=np.intp)
    N = P.shape[-1]
    idx = pi[..., None, :, None]
    P_pi = np.take_along_axis(P, np.broadcast_to(idx, (*pi.shape[:-1], 1, N, 1)), axis=-3)[..., 0, :, :]
    r_pi = np.take_along_axis(R, pi[..., None, :], axis=-2)[..., 0, :]
    M = np.eye(N) - gamma * P_pi
    return np.linalg.solve(M, r_pi[..., None])[..., 0]


def policy_iteration_flat(
    P: ArrayLike, R: ArrayLike, gamma: float, *, max_iter: int = 100
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Optimal deterministic policies and values of flat MDPs (batched over leading axes).

    Parameters
    ----------
    P : ndarray, shape (..., A, N, N)
    R : ndarray, shape (..., A, N)
    gamma : float
        In [0, 1).
    max_iter : int

    Returns
    -------
    pi : ndarray of int, shape (..., N)
        Ties go to the lowest action.
    V : ndarray, shape (..., N)
    """
    if not 0.0 <= gamma < 1.0:
        raise CentralizedError(f"gamma: must be in [0, 1), got {gamma!r}")
    P, R = np.asarray(P, dtype=np.float64), np.asarray(R, dtype=np.float64)
    pi = np.argmax(R, axis=-2)
    V = evaluate_flat(P, R, gamma, pi)
    for _ in range(max_iter):
        Q = R + gamma * np.einsum("...asn,...n->...as", P, V)
        best = np.argmax(Q, axis=-2)
        q_cur = np.take_along_axis(Q, pi[..., None, :], axis=-2)[..., 0, :]
        q_best = np.take_along_axis(Q, best[..., None, :], axis=-2)[..., 0, :]
        improve = q_best > q_cur + 1e-12 * np.maximum(np.abs(q_cur), 1.0)
        if not improve.any():
            break
        pi = np.where(improve, best, pi)
        V = evaluate_flat(P, R, gamma, pi)
    return pi, V


def decentralized_joint_actions(
    pi0: ArrayLike, pi1: ArrayLike, state_shape: tuple[int, int, int], n_a1: int
) -> NDArray[np.intp]:
    """Joint action ``a = pi0[s0, ss] * A1 + pi1[s1, ss]`` of every joint state, shape (N,)."""
    S0, Ss, S1 = state_shape
    p0, p1 = np.asarray(pi0, dtype=np.intp), np.asarray(pi1, dtype=np.intp)
    if p0.shape != (S0, Ss) or p1.shape != (S1, Ss):
        raise CentralizedError(f"policy: expected pi0 {(S0, Ss)} and pi1 {(S1, Ss)}, got {p0.shape}, {p1.shape}")
    a = p0[:, :, None] * n_a1 + p1.T[None, :, :]
    return a.reshape(-1)


@dataclass(frozen=True, eq=False)
class DecentralizationCost:
    """Both policies judged on the joint model.

    Attributes
    ----------
    value_centralized, value_decentralized : float
        ``mu . V`` of the centralized optimum and of the decentralized policy on the joint model.
    cost : float
        ``value_centralized - value_decentralized`` (>= 0).
    relative : float
        ``cost / value_centralized``.
    pi : ndarray of int, shape (N,)
        The centralized optimum (joint actions).
    V_centralized, V_decentralized : ndarray, shape (N,)
    agree : float
        Fraction of joint states where both policies pick the same joint action.
    """

    value_centralized: float
    value_decentralized: float
    cost: float
    relative: float
    pi: NDArray[np.intp]
    V_centralized: NDArray[np.float64]
    V_decentralized: NDArray[np.float64]
    agree: float


def decentralization_cost(
    model: CentralizedModel, pi0: ArrayLike, pi1: ArrayLike, init_dist: ArrayLike | None = None
) -> DecentralizationCost:
    """The value the decentralized policy ``(pi0, pi1)`` loses against the centralized optimum of ``model``.

    Parameters
    ----------
    model : CentralizedModel
    pi0 : array_like of int, shape (S0, Ss)
    pi1 : array_like of int, shape (S1, Ss)
    init_dist : array_like, shape (N,), optional
        Where the values are weighed (uniform by default).
    """
    N = model.P.shape[-1]
    mu = np.full(N, 1.0 / N) if init_dist is None else np.asarray(init_dist, dtype=np.float64).reshape(-1)
    if mu.shape != (N,) or not np.isclose(mu.sum(), 1.0) or (mu < 0).any():
        raise CentralizedError(f"init_dist: expected a distribution over {N} joint states")
    pi, V = policy_iteration_flat(model.P, model.R, model.gamma)
    a_dec = decentralized_joint_actions(pi0, pi1, model.state_shape, model.action_shape[1])
    V_dec = evaluate_flat(model.P, model.R, model.gamma, a_dec)
    vc, vd = float(mu @ V), float(mu @ V_dec)
    return DecentralizationCost(
        vc, vd, vc - vd, (vc - vd) / vc if vc else 0.0, pi, V, V_dec, float(np.mean(pi == a_dec))
    )
