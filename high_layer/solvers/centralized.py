"""The centralized optimum: one controller sees the whole joint state and picks both actions.

A centralized policy plays ``(a0[s0, ss, s1], a1[s0, ss, s1])``; no decentralized policy can do
better, state by state, so its value is the upper bound the decentralized solvers are measured
against. :func:`centralized_optimum` is the one entry point: it picks the path by size
(:data:`high_layer.limits.AUTO_DENSE_MAX_STATES`) and the result says which one it took.

* dense path: Howard's policy iteration with exact ``N x N`` linear solves of the joint system;
* structured path: :func:`centralized_policy_iteration`, the same iteration with Krylov
  evaluations (:func:`high_layer.solvers.krylov.evaluate_joint_policy`) warm-started from the
  previous value, switching only where the gain exceeds twice the evaluation's error bound, so
  rounding cannot make it cycle;
* :func:`centralized_value_iteration`, a cross-check on the structured operators.

Every improvement step picks actions with :func:`high_layer.solvers.greedy.greedy_choice` over the
Q-values of :func:`high_layer.operators.centralized.q_values` (flat joint actions ``a0 * |A1| + a1``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from high_layer.joint import expected_reward
from high_layer.limits import AUTO_DENSE_MAX_STATES
from high_layer.model import CaMDP, check_policy
from high_layer.operators.centralized import check_joint_policy, q_values
from high_layer.solvers.evaluation import EvalMethod, joint_policy_transition
from high_layer.solvers.greedy import greedy_choice
from high_layer.solvers.krylov import evaluate_joint_policy

__all__ = [
    "CentralizedResult",
    "centralized_optimum",
    "centralized_policy_iteration",
    "centralized_value_iteration",
    "joint_from_decentralized",
]


@dataclass(frozen=True, eq=False)
class CentralizedResult:
    """The centralized (joint-observation) optimum and how it was found.

    Attributes
    ----------
    a0, a1 : ndarray of intp, shape (S0, Ss, S1)
        The joint action in each joint state (read-only).
    V : ndarray, shape (S0, Ss, S1)
        Its value (read-only).
    method : {"dense", "structured"}
        The path: exact dense solves, or the factored (Krylov) operators.
    algorithm : {"policy_iteration", "value_iteration"}
    iterations : int
        Policy iteration: improvement steps (the dense path counts evaluations); value
        iteration: sweeps.
    converged : bool
        Policy iteration: the policy is stable; value iteration: the stopping rule was met.
    error_bound : float
        Bound on ``max |V - V_pi|`` from the last evaluation's residual (policy iteration) or on
        ``max |V - V*|`` from the last sweep's change (value iteration).
    matvecs : int
        Products with the joint transitions (one :func:`~high_layer.operators.centralized.q_values` counts as one).
    """

    a0: NDArray[np.intp]
    a1: NDArray[np.intp]
    V: NDArray[np.float64]
    method: Literal["dense", "structured"]
    algorithm: Literal["policy_iteration", "value_iteration"]
    iterations: int
    converged: bool
    error_bound: float
    matvecs: int

    @property
    def pi(self) -> NDArray[np.intp]:
        """``pi[s0, ss, s1] = (a0, a1)``, shape (S0, Ss, S1, 2)."""
        return np.stack([self.a0, self.a1], axis=-1)


def joint_from_decentralized(model: CaMDP, pi0: ArrayLike, pi1: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The centralized form ``(a0[s0, ss, s1], a1[s0, ss, s1])`` of a decentralized policy."""
    pi0, pi1 = check_policy(model, pi0, pi1)
    a0 = np.broadcast_to(pi0[:, :, None], model.state_shape).copy()
    a1 = np.broadcast_to(pi1.T[None, :, :], model.state_shape).copy()
    return a0, a1


def _result(
    model: CaMDP,
    flat: NDArray[np.intp],
    V: NDArray[np.float64],
    method: Literal["dense", "structured"],
    algorithm: Literal["policy_iteration", "value_iteration"],
    iterations: int,
    converged: bool,
    error_bound: float,
    matvecs: int,
) -> CentralizedResult:
    q0, q1 = np.divmod(flat, model.action_shape[1])
    a0, a1 = q0.astype(np.intp), q1.astype(np.intp)
    V = np.array(V, dtype=np.float64).reshape(model.state_shape)
    for arr in (a0, a1, V):
        arr.setflags(write=False)
    return CentralizedResult(a0, a1, V, method, algorithm, iterations, converged, float(error_bound), matvecs)


def _flat_q(model: CaMDP, V: NDArray[np.float64]) -> NDArray[np.float64]:
    """Q-values over flat joint actions, shape (A0 * A1, S0, Ss, S1)."""
    A0, A1 = model.action_shape
    return q_values(model, V).reshape(A0 * A1, *model.state_shape)


def _dense_policy_iteration(model: CaMDP, max_iter: int) -> CentralizedResult:
    """Howard's policy iteration with exact dense solves, from the greedy policy of the one-step reward."""
    A0, A1 = model.action_shape
    S0, Ss, S1 = model.state_shape
    r = expected_reward(model)  # (A0, A1, S0, Ss, S1)
    flat = greedy_choice(r.reshape(A0 * A1, *model.state_shape)).action
    s0, ss, s1 = np.ix_(range(S0), range(Ss), range(S1))
    eye = np.eye(model.n_states)
    V = np.zeros(model.state_shape)
    iterations, matvecs, converged, residual = 0, 0, False, np.inf
    for _ in range(max_iter):
        iterations += 1
        a0, a1 = np.divmod(flat, A1)
        P = joint_policy_transition(model, a0, a1)
        r_pi = r[a0, a1, s0, ss, s1].ravel()
        V = np.asarray(np.linalg.solve(eye - model.gamma * P, r_pi), dtype=np.float64).reshape(model.state_shape)
        Q = _flat_q(model, V)
        matvecs += 1
        residual = float(np.max(np.abs(np.take_along_axis(Q, flat[None], axis=0)[0] - V)))
        new = greedy_choice(Q, flat).action
        if np.array_equal(new, flat):
            converged = True
            break
        flat = new
    return _result(
        model, flat, V, "dense", "policy_iteration", iterations, converged, residual / (1.0 - model.gamma), matvecs
    )


def centralized_policy_iteration(
    model: CaMDP,
    *,
    tol: float = 1e-10,
    max_iter: int = 100,
    init: tuple[ArrayLike, ArrayLike] | None = None,
) -> CentralizedResult:
    """Howard's policy iteration for the centralized optimum, on the structured operators.

    Each step evaluates the current joint policy by :func:`~high_layer.solvers.krylov.evaluate_joint_policy`
    (warm-started from the previous value) and switches each state to its greedy joint action, but only where
    the gain exceeds twice ``gamma`` times the evaluation's error bound, so rounding cannot make it
    cycle.

    Parameters
    ----------
    model : CaMDP
    tol : float
        Relative residual of each evaluation (see :func:`high_layer.solvers.krylov.solve_policy_system`).
    max_iter : int
        Largest number of improvement steps.
    init : (a0, a1), optional
        Starting joint policy, arrays of shape (S0, Ss, S1); the greedy policy of the one-step
        reward by default.

    Returns
    -------
    CentralizedResult
        With ``method="structured"``, ``algorithm="policy_iteration"``.
    """
    if max_iter < 0:
        raise ValueError(f"max_iter: must be >= 0, got {max_iter}")
    A1 = model.action_shape[1]
    matvecs = 1
    if init is None:
        flat = greedy_choice(_flat_q(model, np.zeros(model.state_shape))).action
    else:
        b0, b1 = check_joint_policy(model, *init)
        flat = b0 * A1 + b1
    V: NDArray[np.float64] | None = None
    err = np.inf
    for it in range(max_iter + 1):
        sol = evaluate_joint_policy(model, *np.divmod(flat, A1), tol=tol, V0=V)
        V = sol.V
        matvecs += sol.info.matvecs
        err = sol.info.error_bound
        if it == max_iter:
            break
        new = greedy_choice(_flat_q(model, V), flat, slack=2.0 * model.gamma * err).action
        matvecs += 1
        if np.array_equal(new, flat):
            return _result(model, flat, V, "structured", "policy_iteration", it, True, err, matvecs)
        flat = new
    assert V is not None
    return _result(model, flat, V, "structured", "policy_iteration", max_iter, False, err, matvecs)


def centralized_value_iteration(
    model: CaMDP, *, tol: float = 1e-8, max_iter: int = 100_000, V0: ArrayLike | None = None
) -> CentralizedResult:
    """Value iteration ``V <- max_a (r_a + gamma P_a V)`` on the structured operators.

    Stops when a sweep changes ``V`` by at most ``tol (1 - gamma) / (2 gamma)`` in the max norm,
    which makes the greedy policy's value and the returned ``V`` ``tol``-close to optimal.

    Parameters
    ----------
    model : CaMDP
    tol : float
        Target max-norm error.
    max_iter : int
    V0 : array_like, shape (S0, Ss, S1), optional

    Returns
    -------
    CentralizedResult
        With ``method="structured"``, ``algorithm="value_iteration"``.
    """
    g = model.gamma
    V = np.zeros(model.state_shape) if V0 is None else np.array(V0, dtype=np.float64).reshape(model.state_shape)
    stop = tol * (1.0 - g) / (2.0 * g)
    delta = np.inf
    flat = np.zeros(model.state_shape, dtype=np.intp)
    for it in range(1, max_iter + 1):
        flat, V_new, _ = greedy_choice(_flat_q(model, V))
        delta = float(np.max(np.abs(V_new - V)))
        V = V_new
        if delta <= stop:
            return _result(model, flat, V, "structured", "value_iteration", it, True, delta * g / (1.0 - g), it)
    return _result(model, flat, V, "structured", "value_iteration", max_iter, False, delta * g / (1.0 - g), max_iter)


def centralized_optimum(
    model: CaMDP, *, method: EvalMethod = "auto", tol: float = 1e-10, max_iter: int = 1000
) -> CentralizedResult:
    """The centralized optimum by policy iteration, on the path that suits the model's size.

    Parameters
    ----------
    model : CaMDP
    method : {"auto", "dense", "structured"}
        ``"dense"``: exact linear solves of the ``N x N`` joint system (at most
        :data:`high_layer.limits.DENSE_MAX_STATES` states). ``"structured"``:
        :func:`centralized_policy_iteration`. ``"auto"``: dense when ``model.n_states <=``
        :data:`high_layer.limits.AUTO_DENSE_MAX_STATES`.
    tol : float
        Relative residual of the structured path's evaluations.
    max_iter : int
        Largest number of policy-iteration sweeps of the dense path.

    Returns
    -------
    CentralizedResult
    """
    if method == "auto":
        method = "dense" if model.n_states <= AUTO_DENSE_MAX_STATES else "structured"
    if method == "structured":
        return centralized_policy_iteration(model, tol=tol)
    if method != "dense":
        raise ValueError(f"method: expected 'auto', 'dense' or 'structured', got {method!r}")
    return _dense_policy_iteration(model, max_iter)
