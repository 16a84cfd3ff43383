"""Power of the G (chi-square) test at Cohen's effect size ``w``, and the smallest detectable ``w``.

Noncentrality ``n w^2`` with the test's degrees of freedom (Cohen 1988, *Statistical Power Analysis
for the Behavioral Sciences*, 2nd ed., ch. 7). Cohen's conventions: ``w = 0.1`` small, 0.3 medium,
0.5 large. Pure scipy.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq
from scipy.stats import chi2, ncx2

from high_layer.estimation.permutation import IndependenceError

__all__ = ["detectable_effect", "g_test_power"]


def g_test_power(w: float, n: int, df: int, alpha: float = 0.05) -> float:
    """Power of a G (chi-square) test of level ``alpha`` with ``df`` degrees of freedom at Cohen's ``w``, ``n`` rows."""
    if df <= 0 or n <= 0:
        return 0.0
    crit = chi2.isf(alpha, df)
    return float(ncx2.sf(crit, df, n * float(w) ** 2))


def detectable_effect(n: int, df: int, alpha: float = 0.05, power: float = 0.8) -> float:
    """Smallest Cohen's ``w`` the test detects with probability ``power`` at level ``alpha`` (inf if none).

    Parameters
    ----------
    n : int
        Rows in the test.
    df : int
        Degrees of freedom.
    alpha : float
    power : float
        In (alpha, 1).
    """
    if not 0.0 < alpha < power < 1.0:
        raise IndependenceError(f"alpha, power: expected 0 < alpha < power < 1, got {alpha}, {power}")
    if df <= 0 or n <= 0:
        return float("inf")
    crit = chi2.isf(alpha, df)
    lam = brentq(lambda nc: ncx2.sf(crit, df, nc) - power, 1e-9, 1e6)
    return float(np.sqrt(lam / n))
