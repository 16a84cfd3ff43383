"""Each published row against the simulated trial: the estimate, its interval at the published n, agreement.

For a row at week ``w`` the simulated patients give, per arm, the rated FM-UE at baseline and at ``w``:

- a **contrast** ``A - B`` on the FM-UE: the ANCOVA difference of the change, adjusted for the baseline
  (:func:`sims.trial.ancova.ancova`), the analysis of Lo et al. 2010 and of most trials;
- a **contrast** on another measure (ARAT): the standardized difference ``d`` = ANCOVA difference /
  pooled SD of the FM-UE change, compared with the published standardized effect (direction and size:
  the simulator measures the FM-UE, not the ARAT);
- an **arm's change** from baseline: the mean change (points), or ``d`` = mean change / its SD;
- a published **finding** without a number (``measure = "other"``): the simulated FM-UE contrast's
  finding at the published n (A better when the interval lies above 0, B better below, else no
  difference) against the published one.

The simulated trial's sampling distribution at the *published* n is taken as normal around the
simulated estimate with the standard error scaled to the published arm sizes:
``se_pub = se_sim sqrt(n_eff,sim / n_eff,pub)`` with ``n_eff = 1 / (1/n_A + 1/n_B)`` for a contrast and
``n`` for one arm; for a standardized effect ``se = sqrt(1/n_A + 1/n_B + d^2 / (2 (n_A + n_B)))`` (one arm:
``sqrt(1/n + d^2 / (2 n))``; Hedges & Olkin 1985). A row **agrees** when the published estimate lies in
that distribution's central 95 %, ``estimate +- 1.96 se_pub``. With ``--n`` above the published n the
simulated estimate is more precise but the interval stays the one a trial of the published size would
have.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Final

import numpy as np
from scipy.stats import t as student_t

from sims.replication.protocol import Protocol, Published
from sims.replication.results import PatientCourse
from sims.trial.ancova import ancova

__all__ = ["Z95", "arm_scores", "compare_row"]

#: Two-sided 95 % normal quantile.
Z95: Final = 1.959963984540054


def arm_scores(courses: Sequence[PatientCourse], week: float) -> tuple[np.ndarray, np.ndarray]:
    """Rated FM-UE at baseline and at ``week`` of every patient assessed then, shape ``(n,)`` each."""
    base, follow = [], []
    for c in courses:
        a = c.at_week(week)
        if a is not None:
            base.append(float(c.fm_ue_baseline))
            follow.append(float(a.fm_ue))
    return np.asarray(base, dtype=np.float64), np.asarray(follow, dtype=np.float64)


def _pooled_sd(*changes: np.ndarray) -> float:
    dof = sum(c.size - 1 for c in changes)
    if dof <= 0:
        return math.nan
    return math.sqrt(sum(float(np.sum((c - c.mean()) ** 2)) for c in changes) / dof)


def _interval(value: float, se: float) -> list[float | None]:
    if not (math.isfinite(value) and math.isfinite(se)):
        return [None, None]
    return [value - Z95 * se, value + Z95 * se]


def _j(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def compare_row(row: Published, protocol: Protocol, courses: Mapping[str, Sequence[PatientCourse]]) -> dict[str, Any]:
    """The simulated estimate of one published row, its interval at the published n, and agreement.

    Parameters
    ----------
    row : Published
    protocol : Protocol
    courses : mapping of str to sequence of PatientCourse
        Per arm, the finished patients (:func:`sims.replication.course.replication_steps`).

    Returns
    -------
    dict
        ``label``, ``arms``, ``week``, ``measure``, ``compared_on`` (``"points"`` or ``"smd"``),
        ``published`` (``value``, ``ci``, ``smd``, ``smd_ci``, ``source``), ``simulated`` (``value``,
        ``se_simulated``, ``ci_simulated`` at the simulated n, ``interval_at_published_n``, ``n``,
        ``n_published``, and for a contrast on points the ANCOVA's ``p_value``), ``agrees``,
        ``direction_agrees``; ``None`` values where too few patients finished.
    """
    on_points = row.compared_on in ("points", "finding")
    published_value = row.value if row.compared_on == "points" else row.smd
    n_pub = [protocol.arm(a).n for a in row.arms]
    scores = [arm_scores(courses.get(a, ()), row.week) for a in row.arms]
    n_sim = [s[0].size for s in scores]
    sim: dict[str, Any] = {"n": n_sim, "n_published": n_pub}
    value = se_sim = se_pub = math.nan
    if row.is_contrast and min(n_sim) >= 2:
        (ba, fa), (bb, fb) = scores
        res = ancova(ba.tolist(), fa.tolist(), bb.tolist(), fb.tolist(), a=row.arms[0], b=row.arms[1])
        dof = max(1, sum(n_sim) - 3)
        from_ci = (res.ci[1] - res.ci[0]) / 2.0
        t = _t_quantile(dof)
        se_points = from_ci / t if math.isfinite(from_ci) else math.nan
        if on_points:
            value, se_sim = res.diff, se_points
            eff_sim, eff_pub = 1.0 / (1 / n_sim[0] + 1 / n_sim[1]), 1.0 / (1 / n_pub[0] + 1 / n_pub[1])
            se_pub = se_sim * math.sqrt(eff_sim / eff_pub)
            sim["p_value"] = _j(res.p_value)
        else:
            sd = _pooled_sd(fa - ba, fb - bb)
            value = res.diff / sd if sd > 0 else math.nan
            se_sim = _smd_se(value, *n_sim)
            se_pub = _smd_se(value, *n_pub)
            sim["pooled_sd_change"] = _j(sd)
    elif not row.is_contrast and n_sim[0] >= 2:
        change = scores[0][1] - scores[0][0]
        sd = float(np.std(change, ddof=1))
        if on_points:
            value = float(change.mean())
            se_sim = sd / math.sqrt(n_sim[0])
            se_pub = sd / math.sqrt(n_pub[0])
        else:
            value = float(change.mean()) / sd if sd > 0 else math.nan
            se_sim, se_pub = _smd_se(value, n_sim[0]), _smd_se(value, n_pub[0])
        sim["sd_change"] = _j(sd)
    sim |= {
        "value": _j(value),
        "se_simulated": _j(se_sim),
        "ci_simulated": _interval(value, se_sim),
        "se_at_published_n": _j(se_pub),
        "interval_at_published_n": _interval(value, se_pub),
    }
    lo, hi = sim["interval_at_published_n"]
    agrees = None if lo is None or published_value is None else bool(lo <= published_value <= hi)
    direction = None
    if row.compared_on == "finding" and lo is not None:
        simulated_finding = "a_better" if lo > 0 else "b_better" if hi < 0 else "no_difference"
        sim["finding"] = simulated_finding
        agrees = simulated_finding == row.finding
    elif published_value is not None and math.isfinite(value):
        direction = bool(np.sign(value) == np.sign(published_value)) if published_value != 0 else None
    return {
        "label": row.label,
        "arms": list(row.arms),
        "week": row.week,
        "measure": row.measure,
        "compared_on": row.compared_on,
        "published": {
            "finding": row.finding,
            "value": row.value,
            "ci": list(row.ci) if row.ci else None,
            "smd": row.smd,
            "smd_ci": list(row.smd_ci) if row.smd_ci else None,
            "source": row.source,
            "note": row.note,
        },
        "simulated": sim,
        "agrees": agrees,
        "direction_agrees": direction,
    }


def _smd_se(d: float, *n: int) -> float:
    """Large-sample SE of a standardized mean difference (two arms) or standardized change (one arm)."""
    if not math.isfinite(d) or min(n) < 1:
        return math.nan
    if len(n) == 2:
        return math.sqrt(1 / n[0] + 1 / n[1] + d * d / (2.0 * (n[0] + n[1])))
    return math.sqrt(1 / n[0] + d * d / (2.0 * n[0]))


def _t_quantile(dof: int) -> float:
    """Two-sided 95 % Student t quantile (the ANCOVA interval's)."""
    return float(student_t.ppf(0.975, dof))
