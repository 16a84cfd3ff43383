"""Conditional-independence statistics: the G statistic against scipy, permutations within strata, the null."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import chi2_contingency

from high_layer.estimation.permutation import (
    IndependenceError,
    g_statistic,
    permutation_test,
    stratified_mean_test,
    within_strata_permutations,
)


def test_g_statistic_matches_scipy_log_likelihood_on_one_stratum():
    rng = np.random.default_rng(1)
    x = rng.integers(0, 3, 400)
    y = (x + rng.integers(0, 2, 400)) % 4
    G, df = g_statistic(y, x)
    table = pd.crosstab(x, y).to_numpy()
    stat, _, dof, _ = chi2_contingency(table, correction=False, lambda_="log-likelihood")
    assert pytest.approx(stat, rel=1e-10) == G
    assert df == dof


def test_g_statistic_is_the_sum_over_strata():
    rng = np.random.default_rng(2)
    z = rng.integers(0, 3, 600)
    x = rng.integers(0, 2, 600)
    y = (x * (z == 1) + rng.integers(0, 2, 600)) % 3
    G, df = g_statistic(y, x, z)
    parts = [g_statistic(y[z == k], x[z == k]) for k in range(3)]
    assert pytest.approx(sum(p[0] for p in parts)) == G
    assert df == sum(p[1] for p in parts)


def test_permutations_stay_within_strata():
    rng = np.random.default_rng(3)
    z = rng.integers(0, 4, 50)
    perm = within_strata_permutations(z, 20, rng)
    for p in perm:
        assert np.array_equal(np.sort(p), np.arange(50))
        assert np.array_equal(z[p], z)  # every row is replaced by a row of its own stratum


def test_permutation_test_flags_a_conditional_dependence_and_not_a_confounded_one():
    rng = np.random.default_rng(4)
    n = 800
    z = rng.integers(0, 2, n)
    x_confounded = (z + (rng.random(n) < 0.2)) % 2  # x follows z
    y = (z + (rng.random(n) < 0.3)) % 2  # y follows z only
    _, _, p_marginal, _ = permutation_test(y, x_confounded, None, n_permutations=199)
    _, _, _, p_given_z = permutation_test(y, x_confounded, z, n_permutations=999, seed=5)
    assert p_marginal < 1e-6  # marginally dependent through z
    assert p_given_z > 0.01  # independent given z
    x_causal = rng.integers(0, 2, n)
    y2 = np.where(rng.random(n) < 0.25, x_causal, y)
    _, _, _, p_causal = permutation_test(y2, x_causal, z, n_permutations=999, seed=6)
    assert p_causal == pytest.approx(1 / 1000)


def test_permutation_p_values_are_roughly_uniform_under_the_null():
    rng = np.random.default_rng(7)
    ps = []
    for k in range(200):
        z = rng.integers(0, 3, 60)
        x = rng.integers(0, 2, 60)
        y = rng.integers(0, 3, 60)
        ps.append(permutation_test(y, x, z, n_permutations=99, seed=k)[3])
    ps = np.array(ps)
    assert 0.02 <= np.mean(ps <= 0.05) <= 0.10
    assert 0.4 <= np.mean(ps) <= 0.6


def test_stratified_mean_test_sees_a_group_effect_within_strata():
    rng = np.random.default_rng(9)
    n = 300
    z = rng.integers(0, 3, n)
    x = rng.integers(0, 3, n)
    y = 0.5 * z + 0.2 * (x == 0) + 0.1 * rng.standard_normal(n)
    _, p, means = stratified_mean_test(y, x, z, n_permutations=499)
    assert p == pytest.approx(1 / 500)
    assert means[0] > means[1]
    y_null = 0.5 * z + 0.1 * rng.standard_normal(n)
    _, p_null, _ = stratified_mean_test(y_null, x, z, n_permutations=499)
    assert p_null > 0.01


def test_bad_inputs_name_the_problem():
    with pytest.raises(IndependenceError, match="equal lengths"):
        g_statistic([0, 1], [0, 1, 0])
    with pytest.raises(IndependenceError, match="n_permutations"):
        permutation_test([0, 1], [0, 1], n_permutations=0)
    with pytest.raises(IndependenceError, match="has non-finite values"):
        stratified_mean_test([0.0, np.nan], [0, 1])
