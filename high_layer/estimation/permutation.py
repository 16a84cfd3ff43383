"""Conditional-independence statistics of discrete data and their null by permutation within strata.

- :func:`g_statistic`: the stratified G statistic ``2 sum_z sum_xy n_zxy ln(n_zxy n_z / (n_zx n_zy))``
  with ``df = sum_z (observed x values - 1)(observed y values - 1)``.
- :func:`permutation_test`: its p-value by permuting ``X`` within the strata of ``Z`` (exact in
  finite samples, unlike the chi-square approximation with sparse cells), all permutations in one
  vectorized ``bincount``.
- :func:`stratified_mean_test`: the same permutation scheme for a *continuous* outcome (e.g. the
  fatigue a block adds) with the between-group sum of squares within strata as the statistic.
- :func:`category_codes`, :func:`joint_strata`, :func:`within_strata_permutations`: the coding of
  columns and strata, and the permutations, shared by the tests.

Used by the targeted tests of Definition 1 (:mod:`high_layer.estimation.independence`); their power
is in :mod:`high_layer.estimation.power`. Pure numpy/scipy.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import chi2

__all__ = [
    "IndependenceError",
    "category_codes",
    "g_statistic",
    "joint_strata",
    "permutation_test",
    "stratified_mean_test",
    "within_strata_permutations",
]


class IndependenceError(ValueError):
    """Bad input to an independence test; the message names it."""


def category_codes(name: str, values: ArrayLike) -> NDArray[np.int64]:
    """Integer codes ``0..k-1`` of any discrete column."""
    a = np.asarray(values)
    if a.ndim != 1:
        raise IndependenceError(f"{name}: expected a 1-d column, got shape {a.shape}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise IndependenceError(f"{name}: has non-finite values")
    _, inv = np.unique(a, return_inverse=True)
    return inv.astype(np.int64).ravel()


def joint_strata(columns: Sequence[NDArray[np.int64]], n: int) -> NDArray[np.int64]:
    """One code per combination of the given code columns (all rows one stratum when there are none)."""
    if not columns:
        return np.zeros(n, dtype=np.int64)
    z = np.zeros(n, dtype=np.int64)
    for c in columns:
        z = z * (int(c.max()) + 1 if c.size else 1) + c
    return category_codes("strata", z)


def _g_from_counts(c: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """G and df of count tables ``c[..., z, x, y]`` (leading axes batched)."""
    n_zx = c.sum(-1, keepdims=True)
    n_zy = c.sum(-2, keepdims=True)
    n_z = n_zx.sum(-2, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        term = np.where(c > 0, c * np.log(c * n_z / (n_zx * n_zy)), 0.0)
    G = 2.0 * term.sum(axis=(-3, -2, -1))
    rows = (n_zx[..., 0] > 0).sum(-1)
    cols = (n_zy[..., 0, :] > 0).sum(-1)
    df = (np.maximum(rows - 1, 0) * np.maximum(cols - 1, 0)).sum(-1)
    return np.maximum(G, 0.0), df


def g_statistic(y: ArrayLike, x: ArrayLike, z: ArrayLike | None = None) -> tuple[float, int]:
    """Stratified G statistic of ``y`` independent of ``x`` given ``z``.

    Parameters
    ----------
    y, x : array_like, shape (n,)
        Discrete outcome and candidate parent (any labels).
    z : array_like, shape (n,), optional
        Discrete stratum (the conditioning set coded as one column); default one stratum.

    Returns
    -------
    G : float
    df : int
        ``sum over strata of (observed x values - 1)(observed y values - 1)``.
    """
    yc, xc = category_codes("y", y), category_codes("x", x)
    n = yc.size
    zc = np.zeros(n, dtype=np.int64) if z is None else category_codes("z", z)
    if xc.size != n or zc.size != n:
        raise IndependenceError(f"y, x, z: expected equal lengths, got {n}, {xc.size}, {zc.size}")
    if n == 0:
        return 0.0, 0
    Z, X, Y = int(zc.max()) + 1, int(xc.max()) + 1, int(yc.max()) + 1
    c = np.bincount((zc * X + xc) * Y + yc, minlength=Z * X * Y).reshape(Z, X, Y).astype(np.float64)
    G, df = _g_from_counts(c)
    return float(G), int(df)


def within_strata_permutations(z: NDArray[np.int64], n_perm: int, rng: np.random.Generator) -> NDArray[np.intp]:
    """``(n_perm, n)`` index arrays, each a random permutation of the rows within every stratum of ``z``."""
    order = np.argsort(z, kind="stable")
    zs = z[order].astype(np.float64)
    keys = zs[None, :] + rng.random((n_perm, z.size))  # sorted strata, random order inside each
    out = np.empty((n_perm, z.size), dtype=np.intp)
    out[:, order] = order[np.argsort(keys, axis=1)]  # row order[i] takes a random row of its own stratum
    return out


def permutation_test(
    y: ArrayLike,
    x: ArrayLike,
    z: ArrayLike | None = None,
    *,
    n_permutations: int = 999,
    seed: int | np.random.Generator = 0,
    batch: int = 250,
) -> tuple[float, int, float, float]:
    """G-test of ``y`` independent of ``x`` given ``z``, p-value by permuting ``x`` within strata of ``z``.

    Parameters
    ----------
    y, x, z : array_like, shape (n,)
        As in :func:`g_statistic`.
    n_permutations : int
        Number of permutations, >= 1; the p-value is ``(1 + #{G_perm >= G}) / (1 + n_permutations)``.
    seed : int or numpy.random.Generator
    batch : int
        Permutations per vectorized batch (memory ``batch * n`` indices).

    Returns
    -------
    G : float
    df : int
    p_asymptotic : float
        Chi-square tail of ``G`` at ``df`` (1 when ``df == 0``).
    p_permutation : float
    """
    if isinstance(n_permutations, bool) or not isinstance(n_permutations, int) or n_permutations < 1:
        raise IndependenceError(f"n_permutations: must be an int >= 1, got {n_permutations!r}")
    yc, xc = category_codes("y", y), category_codes("x", x)
    n = yc.size
    zc = np.zeros(n, dtype=np.int64) if z is None else category_codes("z", z)
    if xc.size != n or zc.size != n:
        raise IndependenceError(f"y, x, z: expected equal lengths, got {n}, {xc.size}, {zc.size}")
    G, df = g_statistic(yc, xc, zc)
    p_asym = float(chi2.sf(G, df)) if df > 0 else 1.0
    if n == 0 or df == 0:
        return G, df, p_asym, 1.0
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    Z, X, Y = int(zc.max()) + 1, int(xc.max()) + 1, int(yc.max()) + 1
    cells = Z * X * Y
    base = zc * (X * Y) + yc
    exceed = 0
    done = 0
    while done < n_permutations:
        k = min(batch, n_permutations - done)
        perm = within_strata_permutations(zc, k, rng)
        xp = xc[perm]  # x moved within strata; z and y stay with their rows
        idx = (np.arange(k)[:, None] * cells + base[None, :] + xp * Y).ravel()
        c = np.bincount(idx, minlength=k * cells).reshape(k, Z, X, Y).astype(np.float64)
        Gp, _ = _g_from_counts(c)
        exceed += int(np.sum(Gp >= G - 1e-9 * max(G, 1.0)))
        done += k
    return G, df, p_asym, (1.0 + exceed) / (1.0 + n_permutations)


def stratified_mean_test(
    y: ArrayLike,
    x: ArrayLike,
    z: ArrayLike | None = None,
    *,
    n_permutations: int = 999,
    seed: int | np.random.Generator = 0,
) -> tuple[float, float, dict[Any, float]]:
    """Does a continuous outcome ``y`` depend on a discrete ``x`` given ``z``? Permutation test within strata.

    The statistic is the between-group sum of squares within strata,
    ``sum_z sum_x n_zx (mean_zx - mean_z)^2``; ``x`` is permuted within each stratum of ``z``.

    Parameters
    ----------
    y : array_like of float, shape (n,)
    x, z : array_like, shape (n,)
        Discrete group and stratum (``z`` optional).
    n_permutations : int
    seed : int or numpy.random.Generator

    Returns
    -------
    statistic : float
    p_permutation : float
    means : dict
        Mean of ``y`` per value of ``x`` (pooled over strata).
    """
    yv = np.asarray(y, dtype=np.float64).ravel()
    if not np.isfinite(yv).all():
        raise IndependenceError("y: has non-finite values")
    xa = np.asarray(x).ravel()
    xc = category_codes("x", xa)
    n = yv.size
    zc = np.zeros(n, dtype=np.int64) if z is None else category_codes("z", z)
    if xc.size != n or zc.size != n:
        raise IndependenceError(f"y, x, z: expected equal lengths, got {n}, {xc.size}, {zc.size}")
    if isinstance(n_permutations, bool) or not isinstance(n_permutations, int) or n_permutations < 1:
        raise IndependenceError(f"n_permutations: must be an int >= 1, got {n_permutations!r}")
    means = {v: float(yv[xa == v].mean()) for v in np.unique(xa)} if n else {}
    if n == 0:
        return 0.0, 1.0, means
    Z, X = int(zc.max()) + 1, int(xc.max()) + 1
    z_sum = np.bincount(zc, weights=yv, minlength=Z)
    z_n = np.bincount(zc, minlength=Z)
    total_within = float(np.sum(z_sum**2 / np.maximum(z_n, 1)))

    def stat(xcodes: NDArray[np.int64]) -> NDArray[np.float64]:
        k = xcodes.shape[0]
        idx = (np.arange(k)[:, None] * (Z * X) + zc[None, :] * X + xcodes).ravel()
        s = np.bincount(idx, weights=np.tile(yv, k), minlength=k * Z * X).reshape(k, Z * X)
        m = np.bincount(idx, minlength=k * Z * X).reshape(k, Z * X)
        return np.sum(s**2 / np.maximum(m, 1), axis=1) - total_within

    observed = float(stat(xc[None, :])[0])
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    perm = within_strata_permutations(zc, n_permutations, rng)
    null = stat(xc[perm])
    p = (1.0 + float(np.sum(null >= observed - 1e-12 * max(abs(observed), 1.0)))) / (1.0 + n_permutations)
    return observed, p, means
