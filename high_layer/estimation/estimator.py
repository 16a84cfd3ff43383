"""Estimating a CaMDP from a transitions table: factored maximum likelihood with a Dirichlet prior.

The transitions table (one row per block, the record
:class:`high_layer.transitions.schema.TransitionRecord`) is the interchange format between the
simulator and the estimator; it is validated once, by
:func:`high_layer.transitions.schema.transition_arrays` (pass its result to skip the check).
Definition 1 says each factor's next state depends only on its own parents, so each factor is
estimated from its own marginal counts:

* ``P0[a0, s0, s0']`` from the triples ``(s0, a0, s0')``,
* ``Ps[a0, a1, ss, ss']`` from ``(ss, a0, a1, ss')``,
* ``P1[a1, s1, s1']`` from ``(s1, a1, s1')``,

and the rewards ``R0, Rs, R1`` as the mean observed component reward per ``(s, a, s')`` of their
factor. Every row of the table informs every factor, which is why the factored estimate needs far
fewer transitions than the unfactored joint estimate for the same error
(:mod:`high_layer.estimation.study`: the joint estimate, a sampler, the comparison).

Prior and unvisited entries
---------------------------
* Transitions: a Dirichlet prior on every row with parameters ``c[s'] = alpha + prior[s']``: a
  symmetric ``alpha`` plus, optionally, per-cell pseudo-counts ``prior`` (e.g. a clinical "mostly
  stay, sometimes move one step" row, :func:`sims.make_default_spec.clinical_prior`). The estimate
  is the posterior mean ``(n[s'] + c[s']) / (n + sum c)``, so an unvisited ``(s, a)`` row is the
  prior's mean (uniform for the symmetric prior). With no prior mass at all (``alpha = 0``, no
  ``prior``) the estimate is the maximum-likelihood ``n[s'] / n``, and an unvisited row (no MLE
  exists) is set to uniform. Unvisited rows are flagged in
  :class:`FactoredEstimate.unvisited <high_layer.estimation.estimator.FactoredEstimate>`.
* Credible intervals are the equal-tailed intervals of the Beta marginals of the Dirichlet posterior,
  ``p[s'] ~ Beta(n[s'] + c[s'], n - n[s'] + sum c - c[s'])``. A cell with ``c[s'] = 0`` has an
  improper posterior when unobserved, so the *intervals only* use Jeffreys' 0.5 there
  (:class:`FactoredEstimate.interval_prior <high_layer.estimation.estimator.FactoredEstimate>` is 0.5 when
  ``alpha = 0``); a factor with one state has the exact interval ``[1, 1]``.
  :class:`FactoredEstimate.prior <high_layer.estimation.estimator.FactoredEstimate>` keeps the full parameters ``c``
  (the posterior is ``Dirichlet(counts + prior)``, :mod:`high_layer.estimation.posterior`).
* Rewards: an unvisited ``(s, a, s')`` gets the mean observed reward of its ``(s, a)`` row if that
  row was visited, else the factor's global mean reward, else 0 (no data at all). The mean is a
  neutral guess: with the ``"product"`` reward rule, 0 would annihilate the global reward of every
  joint transition through that cell, and any other constant would bias the row's expected reward.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy.stats import beta

from high_layer.errors import HighLayerError
from high_layer.joint import factor_cell_index, factor_shapes
from high_layer.limits import ESTIMATION_MAX_CELLS
from high_layer.model import CaMDP, Labels, RewardRule, RewardRuleName, Sizes
from high_layer.transitions.schema import SIZE_NAMES, TransitionArrays, infer_sizes, transition_arrays

__all__ = [
    "EstimationError",
    "FactoredEstimate",
    "Factors",
    "TransitionCounts",
    "bincount_shaped",
    "count_transitions",
    "dirichlet_posterior_mean",
    "estimate_camdp",
]


class EstimationError(HighLayerError):
    """A transitions table cannot be estimated from; the message names the source, row and column."""


class Factors(NamedTuple):
    """One array per transition factor, in the shapes of ``P0``, ``Ps``, ``P1``."""

    P0: NDArray[Any]
    Ps: NDArray[Any]
    P1: NDArray[Any]


# -- counting --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TransitionCounts:
    """Factored visit counts and reward sums of a transitions table.

    Attributes
    ----------
    N0 : ndarray of int64, shape (A0, S0, S0)
        ``N0[a0, s0, s0']``, number of rows with that patient-only transition.
    Ns : ndarray of int64, shape (A0, A1, Ss, Ss)
    N1 : ndarray of int64, shape (A1, S1, S1)
    W0, Ws, W1 : ndarray of float64
        Sums of ``r0``, ``rs``, ``r1`` over the same cells.
    n_transitions : int
    """

    N0: NDArray[np.int64]
    Ns: NDArray[np.int64]
    N1: NDArray[np.int64]
    W0: NDArray[np.float64]
    Ws: NDArray[np.float64]
    W1: NDArray[np.float64]
    n_transitions: int

    @property
    def counts(self) -> Factors:
        """``(N0, Ns, N1)``."""
        return Factors(self.N0, self.Ns, self.N1)

    @property
    def visits(self) -> Factors:
        """Row visit counts ``N0.sum(-1)`` (A0, S0), ``Ns.sum(-1)`` (A0, A1, Ss), ``N1.sum(-1)`` (A1, S1)."""
        return Factors(self.N0.sum(-1), self.Ns.sum(-1), self.N1.sum(-1))


def bincount_shaped(
    idx: NDArray[np.int64], shape: tuple[int, ...], weights: NDArray[np.float64] | None = None
) -> NDArray:
    """``np.bincount`` of raveled indices into an array of ``shape`` (int64 counts, or float sums with ``weights``)."""
    size = int(np.prod(shape))
    out = np.bincount(idx, weights=weights, minlength=size)
    if weights is None:
        out = out.astype(np.int64, copy=False)
    return out.reshape(shape)


def count_transitions(arrays: TransitionArrays, sizes: Sizes) -> TransitionCounts:
    """Vectorized factored counts (one :func:`numpy.bincount` per array on raveled cells).

    Parameters
    ----------
    arrays : TransitionArrays
        Validated columns (:func:`high_layer.transitions.schema.transition_arrays`); they are
        range-checked against ``sizes`` here if they were not already.
    sizes : tuple of int
        ``(S0, Ss, S1, A0, A1)``.
    """
    arrays = transition_arrays(arrays, sizes=sizes)
    a0 = arrays["a0"]
    i0, i_s, i1 = factor_cell_index(
        sizes, *(arrays[c] for c in ("s0", "ss", "s1", "a0", "a1", "s0_next", "ss_next", "s1_next"))
    )
    sh0, shs, sh1 = factor_shapes(sizes)
    return TransitionCounts(
        N0=bincount_shaped(i0, sh0),
        Ns=bincount_shaped(i_s, shs),
        N1=bincount_shaped(i1, sh1),
        W0=bincount_shaped(i0, sh0, arrays["r0"]),
        Ws=bincount_shaped(i_s, shs, arrays["rs"]),
        W1=bincount_shaped(i1, sh1, arrays["r1"]),
        n_transitions=len(a0),
    )


# -- the factored estimate -------------------------------------------------------------------------
def dirichlet_posterior_mean(
    N: NDArray[np.int64], prior: float | NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Posterior mean of every row of counts ``N[..., s']`` under a Dirichlet prior.

    Parameters
    ----------
    N : ndarray of int64, shape (..., S)
    prior : float or ndarray broadcastable to N's shape
        Dirichlet parameters ``c[..., s']`` (a float is the symmetric prior ``alpha``).

    Returns
    -------
    P : ndarray, shape of N
        ``(N + c) / (n + sum c)``; a row with neither visits nor prior mass is uniform.
    unvisited : ndarray of bool, shape ``N.shape[:-1]``
        Rows never visited.
    """
    S = N.shape[-1]
    c = np.broadcast_to(np.asarray(prior, dtype=np.float64), N.shape)
    n = N.sum(-1, keepdims=True)
    unvisited = n[..., 0] == 0
    total = n + c.sum(-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        P = (N + c) / total
    P = np.where(total == 0, 1.0 / S, P)
    return P, unvisited


def _intervals(N: NDArray[np.int64], prior: NDArray[np.float64], credibility: float) -> tuple[NDArray, NDArray]:
    """Equal-tailed Beta-marginal intervals; cells without prior mass take Jeffreys' 0.5 (intervals only)."""
    if N.shape[-1] == 1:
        ones = np.ones(N.shape)
        return ones, ones.copy()
    c = np.where(prior > 0, prior, 0.5)
    a = N + c
    b = (N + c).sum(-1, keepdims=True) - a
    tail = (1.0 - credibility) / 2.0
    return beta.ppf(tail, a, b), beta.ppf(1.0 - tail, a, b)


def _mean_reward(W: NDArray[np.float64], N: NDArray[np.int64]) -> NDArray[np.float64]:
    total_n = N.sum()
    fill_global = W.sum() / total_n if total_n else 0.0
    row_n, row_w = N.sum(-1, keepdims=True), W.sum(-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        row_mean = np.where(row_n > 0, row_w / np.maximum(row_n, 1), fill_global)
        return np.where(N > 0, W / np.maximum(N, 1), row_mean)


@dataclass(frozen=True, eq=False)
class FactoredEstimate:
    """A CaMDP estimated factor by factor, with its counts and posterior credible intervals.

    Attributes
    ----------
    model : CaMDP
        Posterior-mean transitions and mean rewards; save it with
        :func:`high_layer.save_camdp <high_layer.spec.save_camdp>`.
    counts : TransitionCounts
    lower, upper : Factors
        Equal-tailed credible bounds for every probability, shapes of ``P0, Ps, P1``.
    unvisited : Factors
        Boolean masks of never-visited rows, shapes ``(A0, S0)``, ``(A0, A1, Ss)``, ``(A1, S1)``.
    sizes : tuple of int
        ``(S0, Ss, S1, A0, A1)``.
    alpha : float
        Symmetric part of the Dirichlet prior of the point estimate.
    interval_prior : float
        Symmetric prior of the intervals (``alpha``, or Jeffreys' 0.5 when ``alpha == 0``).
    prior : Factors
        The full Dirichlet parameters ``c = alpha + prior`` per cell, shapes of ``P0, Ps, P1``
        (read-only); the posterior of each row is ``Dirichlet(counts + prior)``.
    credibility : float
        Posterior mass inside each interval, e.g. 0.95.
    """

    model: CaMDP
    counts: TransitionCounts
    lower: Factors
    upper: Factors
    unvisited: Factors
    sizes: Sizes
    alpha: float
    interval_prior: float
    credibility: float
    prior: Factors

    @property
    def visits(self) -> Factors:
        """Row visit counts per factor."""
        return self.counts.visits

    @property
    def n_transitions(self) -> int:
        """Number of rows the estimate used."""
        return self.counts.n_transitions


def estimate_camdp(
    table: TransitionArrays | pd.DataFrame | Mapping[str, ArrayLike],
    *,
    sizes: Sizes | None = None,
    spec: CaMDP | None = None,
    alpha: float = 1.0,
    prior: Factors | None = None,
    gamma: float | None = None,
    reward: RewardRule | RewardRuleName | None = None,
    labels: Labels | None = None,
    credibility: float = 0.95,
    source: str = "table",
) -> FactoredEstimate:
    """Factored posterior-mean estimate of a CaMDP from a transitions table.

    Parameters
    ----------
    table : TransitionArrays, pandas.DataFrame or mapping of str to array_like
        The transitions table (:class:`high_layer.transitions.schema.TransitionRecord` columns),
        validated by :func:`high_layer.transitions.schema.transition_arrays` unless it already is.
    sizes : tuple of int, optional
        ``(S0, Ss, S1, A0, A1)``. Default: from ``spec``, else from the data
        (:func:`high_layer.transitions.schema.infer_sizes`).
    spec : CaMDP, optional
        A model whose sizes, labels, ``gamma`` and reward rule the estimate takes (its numbers are not used).
    alpha : float
        Symmetric Dirichlet prior, ``>= 0`` (see the module notes for unvisited rows).
    prior : Factors, optional
        Extra Dirichlet pseudo-counts per cell, finite and ``>= 0``, each broadcastable to the
        shape of its factor (``P0``: (A0, S0, S0), ``Ps``: (A0, A1, Ss, Ss), ``P1``: (A1, S1, S1)),
        added to ``alpha``.
    gamma : float, optional
        Discount factor of the estimated model; default the spec's, else 0.95.
    reward : {"product", "sum"}, optional
        Reward rule of the estimated model; default the spec's, else ``"product"``.
    labels : Labels, optional
        Default the spec's when its sizes match, else ``"s0=0"``-style names.
    credibility : float
        Posterior mass of each credible interval, in (0, 1).
    source : str
        Name of the table for error messages.

    Raises
    ------
    EstimationError
        On a negative ``alpha`` or ``prior``, a credibility outside (0, 1), or sizes inferred from
        the data whose factors would exceed :data:`high_layer.limits.ESTIMATION_MAX_CELLS`.
    TransitionsError
        On a bad table (from :func:`high_layer.transitions.schema.transition_arrays`): the message
        names ``source``, the row and the column.
    """
    if not np.isfinite(alpha) or alpha < 0:
        raise EstimationError(f"prior alpha must be a finite number >= 0, got {alpha}")
    if not 0.0 < credibility < 1.0:
        raise EstimationError(f"credibility must lie in (0, 1), got {credibility}")
    if sizes is None and spec is not None:
        sizes = spec.sizes
    arrays = transition_arrays(table, sizes=sizes, source=source, copy=False)
    inferred = sizes is None
    sizes = infer_sizes(arrays) if sizes is None else tuple(int(k) for k in sizes)  # type: ignore[assignment]
    assert sizes is not None
    shapes = factor_shapes(sizes)
    cells = max(int(np.prod(sh, dtype=object)) for sh in shapes)
    if cells > ESTIMATION_MAX_CELLS:
        how = "inferred from the data" if inferred else "given"
        named = ", ".join(f"{n} = {k}" for n, k in zip(SIZE_NAMES, sizes, strict=True))
        raise EstimationError(
            f"{source}: sizes {how} ({named}) need {cells} cells in one factor, more than "
            f"{ESTIMATION_MAX_CELLS}; pass the spec or sizes of the model"
        )
    priors = _prior_parameters(alpha, prior, shapes)
    counts = count_transitions(arrays, sizes)
    estimates, lowers, uppers, unvisited = [], [], [], []
    interval_prior = alpha if alpha > 0 else 0.5
    for N, c in zip(counts.counts, priors, strict=True):
        P, unv = dirichlet_posterior_mean(N, c)
        lo, hi = _intervals(N, c, credibility)
        for arr in (P, lo, hi, unv):
            arr.setflags(write=False)
        estimates.append(P)
        lowers.append(lo)
        uppers.append(hi)
        unvisited.append(unv)
    R0, Rs, R1 = (_mean_reward(W, N) for W, N in zip((counts.W0, counts.Ws, counts.W1), counts.counts, strict=True))
    if labels is None and spec is not None and spec.sizes == sizes:
        labels = spec.labels
    model = CaMDP(
        estimates[0],
        estimates[1],
        estimates[2],
        R0,
        Rs,
        R1,
        gamma=gamma if gamma is not None else (spec.gamma if spec is not None else 0.95),
        reward=RewardRule.parse(reward)
        if reward is not None
        else (spec.reward if spec is not None else RewardRule.PRODUCT),
        labels=labels,  # type: ignore[arg-type]  # None means default labels
    )
    return FactoredEstimate(
        model=model,
        counts=counts,
        lower=Factors(*lowers),
        upper=Factors(*uppers),
        unvisited=Factors(*unvisited),
        sizes=sizes,
        alpha=float(alpha),
        interval_prior=float(interval_prior),
        credibility=float(credibility),
        prior=priors,
    )


def _prior_parameters(alpha: float, prior: Factors | None, shapes: tuple[tuple[int, ...], ...]) -> Factors:
    """The Dirichlet parameters ``alpha + prior`` of every cell, full shapes, read-only."""
    extra: tuple[Any, ...] = (0.0, 0.0, 0.0) if prior is None else tuple(prior)
    if len(extra) != 3:
        raise EstimationError(f"prior: expected one array per factor (P0, Ps, P1), got {len(extra)}")
    out = []
    for name, p, shape in zip(Factors._fields, extra, shapes, strict=True):
        try:
            arr = np.broadcast_to(np.asarray(p, dtype=np.float64), shape)
        except ValueError:
            raise EstimationError(
                f"prior.{name}: shape {np.shape(p)} does not broadcast to the factor's {shape}"
            ) from None
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise EstimationError(f"prior.{name}: pseudo-counts must be finite and >= 0")
        full = alpha + np.array(arr, dtype=np.float64)
        full.setflags(write=False)
        out.append(full)
    return Factors(*out)
