"""Structured products for decentralized policies ``(pi0[s0, ss], pi1[s1, ss])``, never forming ``N x N``.

A value function is kept as an array ``V[s0, ss, s1]``. Applying a factor's transition matrix is a
contraction over that factor's axis only. For a decentralized policy ``a0 = pi0[s0, ss]``,
``a1 = pi1[s1, ss]`` a product with ``P_pi`` is done in three contractions:

1. ``s1'`` with ``P1[a1]`` for every ``a1`` (``|A1| N |S1|`` multiply-adds, one matrix product);
2. ``ss'`` with ``Ps[a0, a1]`` for every ``a0`` but only the ``a1 = pi1[s1, ss]`` that Agent1
   plays at the output's ``(ss, s1)``: the rows ``ss`` are grouped by that action for each ``s1``,
   so each group is one matrix product with a contiguous block (``|A0| N |Ss|``);
3. ``s0'`` with ``P0[a0]`` only for ``a0 = pi0[s0, ss]``, grouped the same way (``N |S0|``).

That is ``N (|A1||S1| + |A0||Ss| + |S0|)`` multiply-adds and ``O(|A0| N + |A1| N)`` memory. The
Python loops run over the groups (at most ``|S1||A1| + |Ss||A0|`` of them), each a BLAS call.
The agents' observation scores (:func:`observation_scores`) push the sum over the unobserved factor
inside the products. Joint-action Q-values and centralized policies are in
:mod:`high_layer.operators.centralized`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from high_layer.joint import expected_factor_rewards
from high_layer.model import CaMDP, check_policy, check_value

__all__ = [
    "DecentralizedTransition",
    "apply_policy_transition",
    "observation_scores",
    "policy_reward",
]


#: Transition probabilities below this are zeroed in reduced-precision operators (products of such
#: numbers are subnormal in float32, which is orders of magnitude slower; their effect is < 1e-12).
_FLUSH_BELOW: Final = 1e-12


def policy_reward(model: CaMDP, pi0: ArrayLike, pi1: ArrayLike) -> NDArray[np.float64]:
    """Expected one-step reward ``r_pi[s0, ss, s1]`` under a decentralized policy.

    Parameters
    ----------
    model : CaMDP
    pi0 : array_like of int, shape (S0, Ss)
    pi1 : array_like of int, shape (S1, Ss)

    Returns
    -------
    r_pi : ndarray, shape (S0, Ss, S1)
    """
    pi0, pi1 = check_policy(model, pi0, pi1)
    r0, rs, r1 = expected_factor_rewards(model)
    S0, Ss, S1 = model.state_shape
    s0 = np.arange(S0)[:, None]
    s1 = np.arange(S1)[:, None]
    part0 = r0[pi0, s0][:, :, None]  # (S0, Ss, 1)
    part1 = r1[pi1, s1].T[None, :, :]  # (1, Ss, S1)
    # rs[pi0[s0, ss], pi1[s1, ss], ss] -> (S0, Ss, S1)
    parts = rs[pi0[:, :, None], pi1.T[None, :, :], np.arange(Ss)[None, :, None]]
    return model.combine(part0, parts, part1)


def _groups(pi: NDArray[np.intp], n_act: int) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """Sort each row of ``pi`` (shape (K, M)) by action: order (K, M), inverse positions (K, M), bounds (K, A+1)."""
    order = np.argsort(pi, axis=1, kind="stable")
    pos = np.empty_like(order)
    np.put_along_axis(pos, order, np.arange(pi.shape[1])[None, :], axis=1)
    counts = (pi[:, :, None] == np.arange(n_act)).sum(axis=1)
    bounds = np.concatenate([np.zeros((pi.shape[0], 1), dtype=np.intp), np.cumsum(counts, axis=1)], axis=1)
    return order, pos, bounds


@dataclass(frozen=True, eq=False)
class DecentralizedTransition:
    """``P_pi`` of one decentralized policy, prepared for repeated structured products.

    Build it with :meth:`from_policy`; calling it on ``V`` returns ``P_pi V``. The preparation
    gathers the policy's rows of ``Ps`` and ``P0`` once (``|A0||Ss|^2|S1| + |Ss||S0|^2`` floats),
    so a Krylov solver pays it once per policy. With ``dtype=np.float32`` the factors' rows and the
    work buffers are single precision (about half the time per product), for the inner solves of
    a mixed-precision refinement; the result then has about 7 significant digits.

    Attributes
    ----------
    model : CaMDP
    pi0 : ndarray of intp, shape (S0, Ss)
    pi1 : ndarray of intp, shape (S1, Ss)
    P1 : ndarray, shape (A1 * S1, S1')
        ``P1[a1, s1, s1']`` in the operator's precision.
    mid_order : ndarray of intp, shape (S1, Ss)
        For each ``s1``, the shared states ``ss`` sorted by ``pi1[s1, ss]``.
    mid_take : ndarray of intp, shape (S1 * Ss,)
        Flat row ``s1 * Ss + k`` of the sorted layout that holds ``(s1, ss)``, for each ``(s1, ss)``.
    mid_bounds : ndarray of intp, shape (S1, A1 + 1)
        ``mid_order[s1, mid_bounds[s1, a1]:mid_bounds[s1, a1 + 1]]`` are the ``ss`` where Agent1 plays ``a1``.
    mid_rows : ndarray, shape (S1, Ss, A0, Ss')
        ``Ps[a0, pi1[s1, ss], ss, ss']`` with ``ss`` in ``mid_order[s1]`` order.
    last_order : ndarray of intp, shape (Ss, S0)
        For each ``ss``, the ``s0`` sorted by ``pi0[s0, ss]``.
    last_take : ndarray of intp, shape (S0 * Ss,)
        Flat row ``ss * S0 + k`` of the sorted layout that holds ``(s0, ss)``, for each ``(s0, ss)``.
    last_bounds : ndarray of intp, shape (Ss, A0 + 1)
    last_rows : ndarray, shape (Ss, S0, S0')
        ``P0[pi0[s0, ss], s0, s0']`` with ``s0`` in ``last_order[ss]`` order.
    """

    model: CaMDP
    pi0: NDArray[np.intp]
    pi1: NDArray[np.intp]
    P1: NDArray[np.floating]
    mid_order: NDArray[np.intp]
    mid_take: NDArray[np.intp]
    mid_bounds: NDArray[np.intp]
    mid_rows: NDArray[np.floating]
    last_order: NDArray[np.intp]
    last_take: NDArray[np.intp]
    last_bounds: NDArray[np.intp]
    last_rows: NDArray[np.floating]
    _work: _Workspace = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_work", _Workspace.build(self))

    @classmethod
    def from_policy(
        cls, model: CaMDP, pi0: ArrayLike, pi1: ArrayLike, *, dtype: type[np.floating] = np.float64
    ) -> DecentralizedTransition:
        """Prepare ``P_pi`` for the decentralized policy ``(pi0, pi1)`` (validated), in ``dtype``."""
        pi0, pi1 = check_policy(model, pi0, pi1)
        A0, A1 = model.action_shape
        mid_order, mid_pos, mid_bounds = _groups(pi1, A1)  # rows: s1, columns: ss
        a1 = np.take_along_axis(pi1, mid_order, axis=1)  # (S1, Ss) sorted actions
        # Ps[:, a1, ss, :] -> (A0, S1, Ss, Ss') -> (S1, Ss, A0, Ss')
        mid_rows = np.ascontiguousarray(model.Ps[:, a1, mid_order, :].transpose(1, 2, 0, 3), dtype=dtype)
        last_order, last_pos, last_bounds = _groups(np.ascontiguousarray(pi0.T), A0)  # rows: ss, columns: s0
        a0 = np.take_along_axis(pi0.T, last_order, axis=1)  # (Ss, S0)
        last_rows = np.ascontiguousarray(model.P0[a0, last_order, :], dtype=dtype)  # (Ss, S0, S0')
        S0, Ss, S1 = model.state_shape
        mid_take = (np.arange(S1)[:, None] * Ss + mid_pos).ravel()  # rows (s1, ss) in C order
        last_take = (np.arange(Ss)[None, :] * S0 + last_pos.T).ravel()  # rows (s0, ss) in C order
        mid = (mid_order, mid_take, mid_bounds, mid_rows)
        P1 = np.ascontiguousarray(model.P1.reshape(A1 * S1, S1), dtype=dtype)
        if np.dtype(dtype) != np.float64:  # flush probabilities far below the precision: no subnormal slow paths
            for arr in (P1, mid_rows, last_rows):
                arr[arr < _FLUSH_BELOW] = 0.0
        return cls(model, pi0, pi1, P1, *mid, last_order, last_take, last_bounds, last_rows)

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        """Pickle as the recipe (model, policy, precision); the work buffers and lock are rebuilt."""
        return _rebuild_transition, (self.model, self.pi0, self.pi1, self.P1.dtype.type)

    @property
    def multiply_adds(self) -> int:
        """Multiply-adds of one product, ``N (|A1||S1| + |A0||Ss| + |S0|)``."""
        S0, Ss, S1 = self.model.state_shape
        A0, A1 = self.model.action_shape
        return self.model.n_states * (A1 * S1 + A0 * Ss + S0)

    def __call__(self, V: ArrayLike) -> NDArray[np.floating]:
        """``(P_pi V)[s0, ss, s1]`` for ``V`` of shape (S0, Ss, S1) or (N,); returns a new (S0, Ss, S1) array.

        The product is computed in the operator's precision. Safe to call from several threads
        (calls on one instance take turns on its work buffers).
        """
        model = self.model
        V = check_value(model, V).astype(self.P1.dtype, copy=False)
        S0, Ss, S1 = model.state_shape
        w = self._work
        with w.lock:
            # 1. W1[a1, s1, s0', ss'] = sum_{s1'} P1[a1, s1, s1'] V[s0', ss', s1']
            np.matmul(self.P1, V.reshape(S0 * Ss, S1).T, out=w.W1)
            # 2. W2s[s1, k, a0, s0'] = sum_{ss'} Ps[a0, a1, ss, ss'] W1[a1, s1, s0', ss'], ss = mid_order[s1, k]
            for rows, right, out in w.mid_tasks:
                np.matmul(rows, right, out=out)
            # 3. out[s0, ss, s1] = sum_{s0'} P0[pi0[s0, ss], s0, s0'] W2[s1, ss, pi0[s0, ss], s0'], where
            #    W2[:, ss] (S1, A0 S0') is gathered from W2s one ss at a time (it stays in cache)
            for take, tasks in w.last_tasks:
                W2 = w.W2s_rows[take]
                for lo, hi, rows, out in tasks:
                    np.matmul(rows, W2[:, lo:hi].T, out=out)
            return w.outs_rows[self.last_take].reshape(S0, Ss, S1)


def _rebuild_transition(
    model: CaMDP, pi0: NDArray[np.intp], pi1: NDArray[np.intp], dtype: type[np.floating]
) -> DecentralizedTransition:
    return DecentralizedTransition.from_policy(model, pi0, pi1, dtype=dtype)


@dataclass(frozen=True, eq=False)
class _Workspace:
    """Work buffers of a :class:`DecentralizedTransition` and the matrix products that fill them."""

    lock: threading.Lock
    W1: NDArray[np.floating]  # (A1 S1, S0 Ss): [a1, s1, s0', ss']
    W2s: NDArray[np.floating]  # (S1, Ss, A0, S0'): [s1, k, a0, s0'], ss sorted per s1
    W2s_rows: NDArray[np.floating]  # view (S1 Ss, A0 S0)
    outs_rows: NDArray[np.floating]  # (Ss S0, S1): [ss, k, s1], s0 sorted per ss
    mid_tasks: tuple[tuple[NDArray[np.floating], NDArray[np.floating], NDArray[np.floating]], ...]
    last_tasks: tuple[
        tuple[NDArray[np.intp], tuple[tuple[int, int, NDArray[np.floating], NDArray[np.floating]], ...]], ...
    ]

    @classmethod
    def build(cls, op: DecentralizedTransition) -> _Workspace:
        S0, Ss, S1 = op.model.state_shape
        A0, A1 = op.model.action_shape
        dt = op.P1.dtype
        W1 = np.empty((A1 * S1, S0 * Ss), dtype=dt)
        W1v = W1.reshape(A1, S1, S0, Ss)
        W2s = np.empty((S1, Ss, A0, S0), dtype=dt)
        outs = np.empty((Ss, S0, S1), dtype=dt)
        mid, last = [], []
        for s1, a1 in zip(*np.nonzero(np.diff(op.mid_bounds, axis=1)), strict=True):
            lo, hi = op.mid_bounds[s1, a1], op.mid_bounds[s1, a1 + 1]
            mid.append((op.mid_rows[s1, lo:hi].reshape(-1, Ss), W1v[a1, s1].T, W2s[s1, lo:hi].reshape(-1, S0)))
        take = op.mid_take.reshape(S1, Ss)  # row of W2s holding (s1, ss)
        for ss in range(Ss):
            tasks = []
            for a0 in np.flatnonzero(np.diff(op.last_bounds[ss])):
                lo, hi = op.last_bounds[ss, a0], op.last_bounds[ss, a0 + 1]
                tasks.append((int(a0) * S0, (int(a0) + 1) * S0, op.last_rows[ss, lo:hi], outs[ss, lo:hi]))
            last.append((np.ascontiguousarray(take[:, ss]), tuple(tasks)))
        rows = W2s.reshape(S1 * Ss, A0 * S0)
        return cls(threading.Lock(), W1, W2s, rows, outs.reshape(Ss * S0, S1), tuple(mid), tuple(last))


def apply_policy_transition(model: CaMDP, pi0: ArrayLike, pi1: ArrayLike, V: ArrayLike) -> NDArray[np.float64]:
    """``(P_pi V)[s0, ss, s1]`` for a decentralized policy, through the factors.

    Costs ``N (|A1||S1| + |A0||Ss| + |S0|)`` multiply-adds; for repeated products with one
    policy build a :class:`DecentralizedTransition` once.

    Parameters
    ----------
    model : CaMDP
    pi0 : array_like of int, shape (S0, Ss)
    pi1 : array_like of int, shape (S1, Ss)
    V : array_like, shape (S0, Ss, S1)

    Returns
    -------
    PV : ndarray, shape (S0, Ss, S1)
    """
    return np.asarray(DecentralizedTransition.from_policy(model, pi0, pi1)(V), dtype=np.float64)


def observation_scores(
    model: CaMDP, V: ArrayLike, pi0: ArrayLike, pi1: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Each agent's Q-values summed over the joint states consistent with its observation.

    ``score0[a0, s0, ss] = sum_{s1} Q[a0, pi1[s1, ss], s0, ss, s1]`` (Agent1 held at ``pi1``) and
    ``score1[a1, s1, ss] = sum_{s0} Q[pi0[s0, ss], a1, s0, ss, s1]``, with ``Q`` as in
    :func:`~high_layer.operators.centralized.q_values`, but without forming ``Q``: the sum over the unobserved factor is
    pushed inside the products (``sum_{s1: pi1[s1, ss] = a1} P1[a1, s1, :]`` is one row per ``(a1, ss)``),
    so the cost is ``N |Ss| (|A0| + |A1|)`` multiply-adds and ``O((|A0| + |A1|) N)`` memory.

    Parameters
    ----------
    model : CaMDP
    V : array_like, shape (S0, Ss, S1)
    pi0 : array_like of int, shape (S0, Ss)
    pi1 : array_like of int, shape (S1, Ss)

    Returns
    -------
    score0 : ndarray, shape (A0, S0, Ss)
    score1 : ndarray, shape (A1, S1, Ss)
    """
    pi0, pi1 = check_policy(model, pi0, pi1)
    V = check_value(model, V)
    S0, Ss, S1 = model.state_shape
    A0, A1 = model.action_shape
    g = model.gamma
    r0, rs, r1 = expected_factor_rewards(model)
    ss_ = np.arange(Ss)
    # -- Agent0: sum over s1 with a1 = pi1[s1, ss]
    M1 = (pi1[None, :, :] == np.arange(A1)[:, None, None]).astype(np.float64)  # (A1, S1, Ss)
    C1 = np.matmul(M1.transpose(0, 2, 1), model.P1)  # (A1, Ss, S1'): summed P1 rows
    U1 = (C1.reshape(A1 * Ss, S1) @ V.reshape(S0 * Ss, S1).T).reshape(A1, Ss, S0, Ss)  # [a1, ss, s0', ss']
    X0 = np.zeros((Ss, A0, S0))
    for a1 in range(A1):  # X0[ss, a0, s0'] = sum_{a1, ss'} Ps[a0, a1, ss, ss'] U1[a1, ss, s0', ss']
        X0 += np.matmul(model.Ps[:, a1].transpose(1, 0, 2), U1[a1].transpose(0, 2, 1))
    score0 = g * np.matmul(model.P0, X0.transpose(1, 2, 0))  # (A0, S0, Ss)
    rs1 = rs[:, pi1, ss_[None, :]]  # (A0, S1, Ss): rs[a0, pi1[s1, ss], ss]
    r1p = r1[pi1, np.arange(S1)[:, None]]  # (S1, Ss): r1[pi1[s1, ss], s1]
    # reward of (a0, s0, ss) summed over s1: r0[a0, s0] (+) rs1[a0, s1, ss] (+) r1p[s1, ss], axes (a0, s0, s1, ss)
    score0 += model.combine(r0[:, :, None, None], rs1[:, None], r1p[None, None]).sum(axis=2)
    # -- Agent1: sum over s0 with a0 = pi0[s0, ss]
    M0 = (pi0[None, :, :] == np.arange(A0)[:, None, None]).astype(np.float64)  # (A0, S0, Ss)
    C0 = np.matmul(M0.transpose(0, 2, 1), model.P0)  # (A0, Ss, S0')
    U0 = (C0.reshape(A0 * Ss, S0) @ V.reshape(S0, Ss * S1)).reshape(A0, Ss, Ss, S1)  # [a0, ss, ss', s1']
    X1 = np.zeros((Ss, A1, S1))
    for a0 in range(A0):  # X1[ss, a1, s1'] = sum_{a0, ss'} Ps[a0, a1, ss, ss'] U0[a0, ss, ss', s1']
        X1 += np.matmul(model.Ps[a0].transpose(1, 0, 2), U0[a0])
    score1 = g * np.matmul(model.P1, X1.transpose(1, 2, 0))  # (A1, S1, Ss)
    rs0 = rs[pi0, :, ss_[None, :]]  # (S0, Ss, A1): rs[pi0[s0, ss], a1, ss]
    r0p = r0[pi0, np.arange(S0)[:, None]]  # (S0, Ss): r0[pi0[s0, ss], s0]
    # reward of (a1, s1, ss) summed over s0: r0p[s0, ss] (+) rs0[s0, ss, a1] (+) r1[a1, s1], axes (a1, s1, s0, ss)
    rs0_ = rs0.transpose(2, 0, 1)[:, None]  # (A1, 1, S0, Ss)
    score1 += model.combine(r0p[None, None], rs0_, r1[:, :, None, None]).sum(axis=2)
    return score0, score1
