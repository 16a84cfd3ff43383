"""Power of the G-test against a simulation, and the detectable effect as its inverse."""

from __future__ import annotations

import numpy as np
import pytest

from high_layer.estimation.permutation import IndependenceError, g_statistic
from high_layer.estimation.power import detectable_effect, g_test_power


def test_power_matches_simulation_and_detectable_effect_inverts_it():
    n, alpha = 300, 0.05
    # x uniform on 2 values, y on 2 values with P(y = x) = 0.5 + d: Cohen's w = 2 d
    d = 0.1
    w = 2 * d
    rng = np.random.default_rng(8)
    hits = 0
    reps = 400
    for _ in range(reps):
        x = rng.integers(0, 2, n)
        y = np.where(rng.random(n) < 0.5 + d, x, 1 - x)
        G, df = g_statistic(y, x)
        from scipy.stats import chi2

        hits += chi2.sf(G, df) < alpha
    analytic = g_test_power(w, n, 1, alpha)
    assert abs(hits / reps - analytic) < 0.07
    w80 = detectable_effect(n, 1, alpha, 0.8)
    assert g_test_power(w80, n, 1, alpha) == pytest.approx(0.8, abs=1e-6)
    assert detectable_effect(4 * n, 1, alpha) == pytest.approx(w80 / 2, rel=1e-6)  # w ~ 1 / sqrt(n)


def test_bad_inputs_name_the_problem():
    with pytest.raises(IndependenceError, match="alpha, power"):
        detectable_effect(10, 1, alpha=0.9, power=0.8)
    assert g_test_power(0.3, 0, 1) == 0.0 and detectable_effect(100, 0) == float("inf")  # nothing to test
