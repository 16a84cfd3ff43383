"""Targeted conditional-independence tests of Definition 1, one per factor and candidate parent, with power.

Definition 1 says which variables each factor's next state may depend on: ``s0'`` on ``(s0, a0)``,
``ss'`` on ``(ss, a0, a1)``, ``s1'`` on ``(s1, a1)``. The omnibus test of
:mod:`high_layer.estimation.factorization` asks whether a factor depends on *anything* else in the
full configuration; with a few counts per cell it has almost no power. The tests here ask one
question each: is the factor's next state independent of **one** candidate parent ``X`` (the other
agent's action, another factor's state, or a column of the table such as the patient's preset)
given the factor's own parents ``Z``? Fewer cells per stratum means far more power.

- :func:`factor_tests`: every factor against every candidate parent on a transitions table,
  Bonferroni-corrected, each an :class:`IndependenceTest` with its G statistic and permutation
  p-value (:func:`high_layer.estimation.permutation.permutation_test`), its observed effect
  ``w = sqrt(G / n)``, its detectable effect and its power at a medium effect
  (:mod:`high_layer.estimation.power`).

Pure numpy/scipy; no knowledge of the simulator.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from high_layer.estimation.permutation import IndependenceError, category_codes, joint_strata, permutation_test
from high_layer.estimation.power import detectable_effect, g_test_power

__all__ = ["DEFINITION_1", "IndependenceTest", "factor_tests"]

#: Each factor's next-state column and its parents under Definition 1.
DEFINITION_1: Final[Mapping[str, tuple[str, tuple[str, ...]]]] = {
    "P0": ("s0_next", ("s0", "a0")),
    "Ps": ("ss_next", ("ss", "a0", "a1")),
    "P1": ("s1_next", ("s1", "a1")),
}
_CANDIDATES: Final = ("s0", "ss", "s1", "a0", "a1")


@dataclass(frozen=True)
class IndependenceTest:
    """One targeted test: ``outcome`` independent of ``parent`` given ``given``.

    Attributes
    ----------
    factor : str
        ``"P0"``, ``"Ps"`` or ``"P1"``.
    outcome, parent : str
        Column names.
    given : tuple of str
        The factor's own parents under Definition 1.
    n : int
    statistic : float
        G.
    df : int
    p_asymptotic, p_permutation : float
    effect : float
        Observed Cohen's ``w = sqrt(G / n)`` (biased upward by ``df / n`` under the null).
    detectable : float
        ``w`` detected with power 0.8 at the test's level with this ``n`` and ``df``.
    power_medium : float
        Power at ``w = 0.3`` (Cohen's "medium").
    level : float
        The per-test level (after the Bonferroni correction).
    violated : bool
        ``p_permutation < level``: the data say the factor depends on ``parent``.
    """

    factor: str
    outcome: str
    parent: str
    given: tuple[str, ...]
    n: int
    statistic: float
    df: int
    p_asymptotic: float
    p_permutation: float
    effect: float
    detectable: float
    power_medium: float
    level: float
    violated: bool

    def as_dict(self) -> dict[str, Any]:
        """Plain values (for JSON and tables)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def factor_tests(
    table: Any,
    *,
    extra_parents: Sequence[str] = (),
    structure: Mapping[str, tuple[str, tuple[str, ...]]] = DEFINITION_1,
    alpha: float = 0.05,
    n_permutations: int = 999,
    seed: int = 0,
    rows: ArrayLike | None = None,
) -> tuple[IndependenceTest, ...]:
    """Test every factor against every candidate parent outside its own parents.

    Parameters
    ----------
    table : pandas.DataFrame or mapping of str to array_like
        Transitions (columns ``s0, ss, s1, a0, a1, s0_next, ss_next, s1_next``) and any ``extra_parents``.
    extra_parents : sequence of str
        Further candidate parents, e.g. a hidden ``"preset"`` column (severity).
    structure : mapping
        Factor name -> (next-state column, its parents); default Definition 1.
    alpha : float
        Family-wise level; each of the ``m`` tests runs at ``alpha / m`` (Bonferroni).
    n_permutations : int
        Permutations per test; raised to ``ceil(5 m / alpha)`` when fewer, so that a permutation
        p-value can fall below the corrected level at all.
    seed : int
    rows : array_like of bool, shape (n,), optional
        Use only these rows (e.g. active blocks).

    Returns
    -------
    tuple of IndependenceTest
        In the order of ``structure``, then of the candidates.
    """
    if not 0.0 < alpha < 1.0:
        raise IndependenceError(f"alpha: must lie in (0, 1), got {alpha}")
    needed = {c for out, par in structure.values() for c in (out, *par)} | set(_CANDIDATES) | set(extra_parents)
    cols: dict[str, NDArray[Any]] = {}
    for c in sorted(needed):
        try:
            cols[c] = np.asarray(table[c]).ravel()
        except (KeyError, IndexError, ValueError):
            raise IndependenceError(f"table: missing column {c!r}") from None
    n_all = len(next(iter(cols.values())))
    if rows is not None:
        mask = np.asarray(rows, dtype=bool).ravel()
        if mask.size != n_all:
            raise IndependenceError(f"rows: expected {n_all} booleans, got {mask.size}")
        cols = {k: v[mask] for k, v in cols.items()}
    n = len(next(iter(cols.values())))
    plan = [
        (name, out, par, cand)
        for name, (out, par) in structure.items()
        for cand in (*_CANDIDATES, *extra_parents)
        if cand not in par
    ]
    level = alpha / max(len(plan), 1)
    n_permutations = max(int(n_permutations), int(np.ceil(5.0 / level)))
    rng = np.random.default_rng(seed)
    results = []
    for name, out, par, cand in plan:
        z = joint_strata([category_codes(p, cols[p]) for p in par], n)
        G, df, p_asym, p_perm = permutation_test(cols[out], cols[cand], z, n_permutations=n_permutations, seed=rng)
        results.append(
            IndependenceTest(
                factor=name,
                outcome=out,
                parent=cand,
                given=tuple(par),
                n=int(n),
                statistic=G,
                df=df,
                p_asymptotic=p_asym,
                p_permutation=p_perm,
                effect=float(np.sqrt(G / n)) if n else 0.0,
                detectable=detectable_effect(n, df, level) if df > 0 else float("inf"),
                power_medium=g_test_power(0.3, n, df, level),
                level=level,
                violated=bool(p_perm < level),
            )
        )
    return tuple(results)
