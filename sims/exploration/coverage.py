"""Coverage of an exploration table: visits per row of each factor, and the decisions that rest on the prior.

:func:`coverage_report` counts the visits of every row of ``P0[a0, s0]``, ``Ps[a0, a1, ss]`` and
``P1[a1, s1]`` and, for a decentralized policy, lists every decision whose chosen action's rows were
never visited (the decision rests on the prior alone).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from sims.exploration.design import ExplorationError

__all__ = ["Coverage", "coverage_report"]


@dataclass(frozen=True)
class Coverage:
    """Visits per row of each factor and the decisions that rest on the prior alone.

    Attributes
    ----------
    N0 : ndarray of int64, shape (A0, S0)
        Visits of each row ``P0[a0, s0]``.
    Ns : ndarray of int64, shape (A0, A1, Ss)
        Visits of each row ``Ps[a0, a1, ss]``.
    N1 : ndarray of int64, shape (A1, S1)
        Visits of each row ``P1[a1, s1]``.
    prior_only : tuple of str
        One line per decision of the policy whose chosen action's rows were never visited
        (empty without a policy).
    decisions : int
        Number of decisions checked (``S0 * Ss + S1 * Ss`` with a policy, else 0).
    """

    N0: NDArray[np.int64]
    Ns: NDArray[np.int64]
    N1: NDArray[np.int64]
    prior_only: tuple[str, ...]
    decisions: int

    def summary(self) -> dict[str, Any]:
        """Counts of unvisited and thinly visited rows per factor, and the prior-only decisions."""
        out: dict[str, Any] = {}
        for name, N in (("P0", self.N0), ("Ps", self.Ns), ("P1", self.N1)):
            out[name] = {
                "rows": int(N.size),
                "unvisited": int((N == 0).sum()),
                "under_10": int((N < 10).sum()),
                "median_visits": float(np.median(N)),
            }
        out["prior_only_decisions"] = list(self.prior_only)
        out["decisions"] = self.decisions
        return out


def coverage_report(
    table: pd.DataFrame,
    sizes: tuple[int, int, int, int, int],
    pi0: ArrayLike | None = None,
    pi1: ArrayLike | None = None,
    labels: Any = None,
) -> Coverage:
    """Visits per row, and the policy's decisions that rest on the prior alone.

    A patient decision ``pi0[s0, ss] = a0`` rests on the prior alone when the row ``P0[a0, s0]`` or
    every row ``Ps[a0, a1, ss]`` with ``a1`` a robot choice at ``ss`` (``pi1[:, ss]``) was never
    visited; a robot decision ``pi1[s1, ss] = a1`` when ``P1[a1, s1]`` or every ``Ps[a0, a1, ss]``
    with ``a0`` in ``pi0[:, ss]`` was never visited.

    Parameters
    ----------
    table : pandas.DataFrame
        Transitions (columns ``s0, ss, s1, a0, a1``).
    sizes : (S0, Ss, S1, A0, A1)
    pi0 : array_like of int, shape (S0, Ss), optional
    pi1 : array_like of int, shape (S1, Ss), optional
    labels : high_layer.model.Labels, optional
        Names for the report lines.
    """
    S0, Ss, S1, A0, A1 = (int(x) for x in sizes)
    cols = {}
    for c, n in (("s0", S0), ("ss", Ss), ("s1", S1), ("a0", A0), ("a1", A1)):
        if c not in table:
            raise ExplorationError(f"table: missing column {c!r}")
        v = np.asarray(table[c], dtype=np.int64)
        if v.size and (v.min() < 0 or v.max() >= n):
            raise ExplorationError(f"table: column {c!r} has values outside 0..{n - 1}")
        cols[c] = v
    N0 = np.bincount(cols["a0"] * S0 + cols["s0"], minlength=A0 * S0).reshape(A0, S0)
    Ns = np.bincount((cols["a0"] * A1 + cols["a1"]) * Ss + cols["ss"], minlength=A0 * A1 * Ss).reshape(A0, A1, Ss)
    N1 = np.bincount(cols["a1"] * S1 + cols["s1"], minlength=A1 * S1).reshape(A1, S1)
    if pi0 is None or pi1 is None:
        return Coverage(N0, Ns, N1, (), 0)
    p0 = np.asarray(pi0, dtype=np.intp)
    p1 = np.asarray(pi1, dtype=np.intp)
    if p0.shape != (S0, Ss) or p1.shape != (S1, Ss):
        raise ExplorationError(f"policy: expected pi0 {(S0, Ss)} and pi1 {(S1, Ss)}, got {p0.shape} and {p1.shape}")

    def name(kind: str, i: int) -> str:
        return str(getattr(labels, kind)[i]) if labels is not None else f"{kind}={i}"

    lines = []
    for ss in range(Ss):
        robot = np.unique(p1[:, ss])
        patient = np.unique(p0[:, ss])
        for s0 in range(S0):
            a0 = int(p0[s0, ss])
            if N0[a0, s0] == 0 or not Ns[a0, robot, ss].any():
                lines.append(
                    f"patient at ({name('S0', s0)}; {name('Ss', ss)}) -> {name('A0', a0)}: "
                    f"P0 row {int(N0[a0, s0])} visits, Ps rows {Ns[a0, robot, ss].tolist()}"
                )
        for s1 in range(S1):
            a1 = int(p1[s1, ss])
            if N1[a1, s1] == 0 or not Ns[patient, a1, ss].any():
                lines.append(
                    f"robot at ({name('S1', s1)}; {name('Ss', ss)}) -> {name('A1', a1)}: "
                    f"P1 row {int(N1[a1, s1])} visits, Ps rows {Ns[patient, a1, ss].tolist()}"
                )
    return Coverage(N0, Ns, N1, tuple(lines), S0 * Ss + S1 * Ss)
