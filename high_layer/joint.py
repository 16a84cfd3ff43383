"""The joint view of a CaMDP: index order, Kronecker products, expected rewards, ergodicity.

This module is the one place that owns the index order:

* joint state ``s = (s0 * |Ss| + ss) * |S1| + s1`` (C order over ``(s0, ss, s1)``), so that
  ``P[a0, a1] = P0[a0] (x) Ps[a0, a1] (x) P1[a1]`` with :func:`numpy.kron` in that order;
* joint action ``a = a0 * |A1| + a1`` (C order over ``(a0, a1)``).

Dense joint arrays are ``N x N`` per joint action; they are for small models and tests. Large
models use the structured products of :mod:`high_layer.operators`.
"""

from __future__ import annotations

from math import gcd
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import breadth_first_order, connected_components

from high_layer.limits import DENSE_MAX_STATES
from high_layer.model import CaMDP, ModelError, Sizes

__all__ = [
    "ErgodicityReport",
    "chain_is_ergodic",
    "ergodicity_report",
    "expected_factor_rewards",
    "expected_reward",
    "factor_cell_index",
    "factor_shapes",
    "joint_action_index",
    "joint_mdp",
    "joint_reward",
    "joint_transition",
    "state_index",
    "state_unravel",
]


def _state_shape(model: CaMDP | Sizes | tuple[int, int, int]) -> tuple[int, int, int]:
    if isinstance(model, CaMDP):
        return model.state_shape
    return (int(model[0]), int(model[1]), int(model[2]))


def _action_shape(model: CaMDP | Sizes | tuple[int, int]) -> tuple[int, int]:
    if isinstance(model, CaMDP):
        return model.action_shape
    return (int(model[-2]), int(model[-1]))


def state_index(
    model: CaMDP | Sizes | tuple[int, int, int], s0: ArrayLike, ss: ArrayLike, s1: ArrayLike
) -> NDArray[np.intp]:
    """Flat joint state index of ``(s0, ss, s1)`` (C order); an index out of range raises ``ValueError``.

    ``model`` is a CaMDP, its sizes ``(S0, Ss, S1, A0, A1)`` or its state shape ``(S0, Ss, S1)``.
    """
    return np.ravel_multi_index((np.asarray(s0), np.asarray(ss), np.asarray(s1)), _state_shape(model))


def state_unravel(
    model: CaMDP | Sizes | tuple[int, int, int], s: ArrayLike
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """Inverse of :func:`state_index`: ``(s0, ss, s1)`` of a flat joint state index."""
    s0, ss, s1 = np.unravel_index(np.asarray(s), _state_shape(model))
    return s0, ss, s1


def joint_action_index(model: CaMDP | Sizes | tuple[int, int], a0: ArrayLike, a1: ArrayLike) -> NDArray[np.intp]:
    """Flat joint action index ``a0 * |A1| + a1``; ``model`` is a CaMDP, its sizes or ``(A0, A1)``."""
    return np.ravel_multi_index((np.asarray(a0), np.asarray(a1)), _action_shape(model))


def factor_shapes(sizes: Sizes) -> tuple[tuple[int, int, int], tuple[int, int, int, int], tuple[int, int, int]]:
    """Shapes of the factor arrays ``P0`` (A0, S0, S0), ``Ps`` (A0, A1, Ss, Ss), ``P1`` (A1, S1, S1).

    Parameters
    ----------
    sizes : tuple of int
        ``(S0, Ss, S1, A0, A1)``.
    """
    S0, Ss, S1, A0, A1 = sizes
    return (A0, S0, S0), (A0, A1, Ss, Ss), (A1, S1, S1)


def factor_cell_index(
    sizes: Sizes,
    s0: ArrayLike,
    ss: ArrayLike,
    s1: ArrayLike,
    a0: ArrayLike,
    a1: ArrayLike,
    s0_next: ArrayLike,
    ss_next: ArrayLike,
    s1_next: ArrayLike,
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """Flat C-order cells of transitions in the factor arrays of :func:`factor_shapes`.

    Parameters
    ----------
    sizes : tuple of int
        ``(S0, Ss, S1, A0, A1)``.
    s0, ss, s1, a0, a1, s0_next, ss_next, s1_next : array_like of int, shape (n,)
        The transitions, already range-checked against ``sizes`` (as
        :func:`high_layer.transitions.schema.transition_arrays` does): out-of-range values are not
        detected here.

    Returns
    -------
    i0, i_s, i1 : ndarray of intp, shape (n,)
        Cells ``(a0, s0, s0')`` of ``P0``, ``(a0, a1, ss, ss')`` of ``Ps``, ``(a1, s1, s1')`` of ``P1``.
    """
    S0, Ss, S1, _, A1 = sizes
    a0_, a1_ = np.asarray(a0, dtype=np.intp), np.asarray(a1, dtype=np.intp)
    # the C-order ravel written out: 2-3x faster than np.ravel_multi_index, which re-checks bounds
    i0 = (a0_ * S0 + np.asarray(s0)) * S0 + np.asarray(s0_next)
    i_s = ((a0_ * A1 + a1_) * Ss + np.asarray(ss)) * Ss + np.asarray(ss_next)
    i1 = (a1_ * S1 + np.asarray(s1)) * S1 + np.asarray(s1_next)
    return i0.astype(np.intp, copy=False), i_s.astype(np.intp, copy=False), i1.astype(np.intp, copy=False)


def _require_dense(model: CaMDP) -> None:
    if model.n_states > DENSE_MAX_STATES:
        raise ModelError(
            f"the joint model has {model.n_states} states; dense joint matrices are limited to "
            f"{DENSE_MAX_STATES} (use the structured operators in high_layer.operators)"
        )


def joint_transition(model: CaMDP) -> NDArray[np.float64]:
    """Dense joint transitions ``P[a0, a1, s, s'] = P0[a0] (x) Ps[a0, a1] (x) P1[a1]``.

    Returns
    -------
    P : ndarray, shape (A0, A1, N, N)
    """
    _require_dense(model)
    A0, A1 = model.action_shape
    N = model.n_states
    P = np.empty((A0, A1, N, N))
    for a0 in range(A0):
        for a1 in range(A1):
            P[a0, a1] = np.kron(np.kron(model.P0[a0], model.Ps[a0, a1]), model.P1[a1])
    return P


def joint_reward(model: CaMDP) -> NDArray[np.float64]:
    """Dense joint rewards ``R[a0, a1, s, s']`` combined by the model's reward rule.

    ``"product"``: ``R0[a0] (x) Rs[a0, a1] (x) R1[a1]`` (Definition 1). ``"sum"``:
    ``R0[a0, s0, s0'] + Rs[a0, a1, ss, ss'] + R1[a1, s1, s1']``. Each factor's reward is lifted to
    the axes ``(s0, ss, s1, s0', ss', s1')`` and :meth:`CaMDP.combine <high_layer.model.CaMDP.combine>` does the rest.

    Returns
    -------
    R : ndarray, shape (A0, A1, N, N)
    """
    _require_dense(model)
    A0, A1 = model.action_shape
    N = model.n_states
    R = np.empty((A0, A1, N, N))
    for a0 in range(A0):
        for a1 in range(A1):
            R[a0, a1] = model.combine(
                model.R0[a0][:, None, None, :, None, None],
                model.Rs[a0, a1][None, :, None, None, :, None],
                model.R1[a1][None, None, :, None, None, :],
            ).reshape(N, N)
    return R


def expected_factor_rewards(
    model: CaMDP,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Expected one-step component rewards ``r0[a0, s0]``, ``rs[a0, a1, ss]``, ``r1[a1, s1]``.

    ``r0[a0, s0] = sum_{s0'} P0[a0, s0, s0'] R0[a0, s0, s0']`` and likewise for the others.
    """
    r0 = np.einsum("aij,aij->ai", model.P0, model.R0)
    rs = np.einsum("abij,abij->abi", model.Ps, model.Rs)
    r1 = np.einsum("bij,bij->bi", model.P1, model.R1)
    return r0, rs, r1


def expected_reward(model: CaMDP) -> NDArray[np.float64]:
    """Expected one-step global reward ``r[a0, a1, s0, ss, s1]`` (the paper's ``diag(P R^T)``).

    The factor transitions are independent given the state and the actions, so the expectation
    factors: a product ``r0 * rs * r1`` for the ``"product"`` rule, a sum for ``"sum"``. Costs
    ``A0 A1 N`` memory, never ``N^2``.

    Returns
    -------
    r : ndarray, shape (A0, A1, S0, Ss, S1)
    """
    r0, rs, r1 = expected_factor_rewards(model)
    return model.combine(r0[:, None, :, None, None], rs[:, :, None, :, None], r1[None, :, None, None, :])


def joint_mdp(model: CaMDP) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The flat joint MDP with joint actions, for oracles such as pymdptoolbox.

    Returns
    -------
    P : ndarray, shape (A0 * A1, N, N)
        ``P[a, s, s']`` with ``a = a0 * |A1| + a1``.
    r : ndarray, shape (N, A0 * A1)
        Expected one-step reward ``r[s, a]``.
    """
    A0, A1 = model.action_shape
    N = model.n_states
    P = joint_transition(model).reshape(A0 * A1, N, N)
    r = expected_reward(model).reshape(A0 * A1, N).T.copy()
    return P, r


# -- ergodicity (Lemma 1) -------------------------------------------------------------------------
def _period(adj: csr_array) -> int:
    """Period of a strongly connected directed graph (gcd of level differences along edges)."""
    order, _ = breadth_first_order(adj, 0, directed=True, return_predecessors=True)
    level = np.full(adj.shape[0], -1, dtype=np.int64)
    level[0] = 0
    indptr, indices = adj.indptr, adj.indices
    for u in order:  # BFS order: parents are levelled before children
        for v in indices[indptr[u] : indptr[u + 1]]:
            if level[v] < 0:
                level[v] = level[u] + 1
    coo = adj.tocoo()
    diffs = np.abs(level[coo.row] + 1 - level[coo.col])
    g = 0
    for d in np.unique(diffs):
        g = gcd(g, int(d))
    return g


def chain_is_ergodic(P: ArrayLike, *, atol: float = 0.0) -> tuple[bool, bool]:
    """Whether a stochastic matrix is irreducible and aperiodic.

    Parameters
    ----------
    P : array_like, shape (n, n)
    atol : float
        Entries ``<= atol`` count as absent edges.

    Returns
    -------
    irreducible, aperiodic : bool
        ``aperiodic`` is only meaningful when ``irreducible`` is true (False otherwise).
    """
    adj = csr_array(np.asarray(P) > atol)
    n_comp, _ = connected_components(adj, directed=True, connection="strong")
    if n_comp != 1:
        return False, False
    return True, _period(adj) == 1


class ErgodicityReport(NamedTuple):
    """Per factor and action, whether the factor chain is irreducible and aperiodic (Lemma 1).

    Attributes
    ----------
    P0 : ndarray of bool, shape (A0, 2)
        ``[a0, (irreducible, aperiodic)]``.
    Ps : ndarray of bool, shape (A0, A1, 2)
    P1 : ndarray of bool, shape (A1, 2)
    ergodic : bool
        Every factor under every action is irreducible and aperiodic; by Lemma 1 the joint chain
        ``P0 (x) Ps (x) P1`` is then ergodic under every joint action.
    """

    P0: NDArray[np.bool_]
    Ps: NDArray[np.bool_]
    P1: NDArray[np.bool_]
    ergodic: bool


def ergodicity_report(model: CaMDP) -> ErgodicityReport:
    """Check the ergodicity assumption of the paper's lemmas, factor by factor."""
    A0, A1 = model.action_shape
    p0 = np.array([chain_is_ergodic(model.P0[a]) for a in range(A0)])
    ps = np.array([[chain_is_ergodic(model.Ps[a, b]) for b in range(A1)] for a in range(A0)])
    p1 = np.array([chain_is_ergodic(model.P1[b]) for b in range(A1)])
    ergodic = bool(p0.all() and ps.all() and p1.all())
    return ErgodicityReport(p0, ps, p1, ergodic)
