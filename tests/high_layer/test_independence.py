"""Targeted tests of Definition 1: every factor against every candidate parent, with power."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from high_layer.estimation.independence import factor_tests
from high_layer.estimation.permutation import IndependenceError


def _table(n: int, rng: np.random.Generator, leak: float) -> pd.DataFrame:
    s0, ss, s1 = rng.integers(0, 2, n), rng.integers(0, 3, n), rng.integers(0, 2, n)
    a0, a1 = rng.integers(0, 2, n), rng.integers(0, 2, n)
    # s0' depends on (s0, a0) and, with probability leak, is a1 (the other agent's action)
    s0n = np.where(rng.random(n) < leak, a1, (s0 + a0) % 2)
    ssn = (ss + a0 + a1) % 3
    s1n = np.where(rng.random(n) < 0.8, a1, s1)
    return pd.DataFrame(dict(s0=s0, ss=ss, s1=s1, a0=a0, a1=a1, s0_next=s0n, ss_next=ssn, s1_next=s1n))


def test_factor_tests_flag_the_planted_violation_only():
    rng = np.random.default_rng(10)
    tests = factor_tests(_table(1500, rng, leak=0.3), n_permutations=199, seed=1)
    flagged = {(t.factor, t.parent) for t in tests if t.violated}
    assert ("P0", "a1") in flagged
    assert all(f == "P0" for f, _ in flagged)
    t = next(t for t in tests if (t.factor, t.parent) == ("P0", "a1"))
    assert t.given == ("s0", "a0") and t.n == 1500
    assert 0 < t.detectable < t.effect
    assert t.power_medium > 0.99
    assert len(tests) == 3 + 2 + 3  # candidates outside each factor's parents
    assert tests[0].level == pytest.approx(0.05 / 8)


def test_factor_tests_extra_parent_and_row_selection():
    rng = np.random.default_rng(11)
    tab = _table(800, rng, leak=0.0)
    tab["s0_next"] = rng.integers(0, 2, 800)
    tab["preset"] = np.where((tab["s0_next"] == 1) ^ (rng.random(800) < 0.2), "a", "b")  # predicts s0'
    tests = factor_tests(tab, extra_parents=("preset",), n_permutations=99, rows=tab["a0"] == 0)
    t = next(t for t in tests if (t.factor, t.parent) == ("P0", "preset"))
    assert t.violated and t.n == int((tab["a0"] == 0).sum())


def test_bad_inputs_name_the_problem():
    with pytest.raises(IndependenceError, match="missing column 'a0'"):
        factor_tests(pd.DataFrame({"s0": [0]}))
    with pytest.raises(IndependenceError, match="alpha: must lie in"):
        factor_tests(_table(10, np.random.default_rng(0), 0.0), alpha=1.5)
    with pytest.raises(IndependenceError, match="rows: expected 10 booleans"):
        factor_tests(_table(10, np.random.default_rng(0), 0.0), rows=[True])
