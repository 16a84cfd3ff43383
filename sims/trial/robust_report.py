"""The robust part of a trial's report: every pair of policies over the physiology draws, by subgroup.

For a robust trial (``TrialConfig.uncertainty`` K) :func:`robust_comparisons` groups the paired
endpoint differences of every pair of policies by physiology draw (course index ``j`` is patient
``j % patients`` of draw ``j // patients``, :func:`sims.trial.runner.trial_patient`) and makes a
:func:`sims.trial.robust.robust_comparison` of the whole cohort and of each subgroup:

- **severity**: the patient's preset (``mild``, ``moderate``, ``severe``; the part of its name
  before ``#``);
- **time since stroke** at entry, in the phases of the Stroke Recovery and Rehabilitation
  Roundtable (Bernhardt et al. 2017, Int J Stroke 12:444): acute (< 7 days), early subacute
  (7 days - 3 months), late subacute (3-6 months), chronic (> 6 months).

The MCID of a comparison is the FM-UE's (:func:`low_layer.outcomes.fugl_meyer.fm_ue_mcid`): the
chronic lower end (4.25 points) for chronic patients, the subacute one (9 points) otherwise; a
group with patients of several phases takes the largest of theirs (a difference is called
clinically important only if it is so for every phase in it). The endpoint is on the FM-UE's
0-66 scale, so the MCID applies to it as it stands.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any, Final

from low_layer.outcomes.fugl_meyer import fm_ue_mcid
from sims.trial.config import TrialConfig
from sims.trial.results import CourseResult
from sims.trial.robust import CONFIDENT, SIGN_FLIP_SHARE, RobustError, conclusion_words, robust_comparison

__all__ = ["PHASES", "phase", "recommendations", "robust_comparisons", "robust_section", "robust_summary"]

#: Phases after stroke (Bernhardt et al. 2017): name and the first day of each.
PHASES: Final = (("acute", 0.0), ("early subacute", 7.0), ("late subacute", 90.0), ("chronic", 180.0))

Course = CourseResult


def phase(days: float) -> str:
    """The phase of a patient ``days`` after stroke (:data:`PHASES`)."""
    name = PHASES[0][0]
    for label, start in PHASES:
        if days >= start:
            name = label
    return name


def _mcid(phases: set[str]) -> float:
    return max(fm_ue_mcid(chronic=p == "chronic")[0] for p in phases)


def _traits(course: Course) -> dict[str, str]:
    days = course.sessions[0].days_since_stroke
    return {"severity": course.preset, "time since stroke": phase(days)}


class _Cohort:
    """The finished courses of a robust trial, addressed by draw: endpoints, differences and subgroups."""

    def __init__(self, config: TrialConfig, courses: Mapping[str, Sequence[Course | None]]) -> None:
        self.n, self.draws, self.courses = config.patients, config.draws, courses
        self.traits: dict[int, dict[str, str]] = {}
        for per in courses.values():
            for j, c in enumerate(per):
                if c is not None and j not in self.traits:
                    self.traits[j] = _traits(c)

    def endpoint(self, name: str, j: int) -> float | None:
        c = self.courses[name][j]
        return None if c is None else float(c.endpoint)

    def diff(self, a: str, b: str, j: int) -> float | None:
        x, y = self.endpoint(a, j), self.endpoint(b, j)
        return None if x is None or y is None else x - y

    def by_draw(self, members: set[int]) -> list[list[int]]:
        """The members of each draw, in index order."""
        return [[j for j in range(d * self.n, (d + 1) * self.n) if j in members] for d in range(self.draws)]

    def members(self, **traits: str) -> set[int]:
        """Indices of finished patients with the given traits (``severity=``, ``phase=``)."""
        keys = {"severity": "severity", "phase": "time since stroke"}
        return {j for j, t in self.traits.items() if all(t[keys[k]] == v for k, v in traits.items())}

    def compare(self, a: str, b: str, members: set[int]) -> dict[str, Any]:
        """The robust comparison of ``a`` and ``b`` on ``members``, with its conclusion, or ``{"error"}``."""
        phases = {self.traits[j]["time since stroke"] for j in members}
        rows = [[self.diff(a, b, j) for j in draw] for draw in self.by_draw(members)]
        try:
            rc = robust_comparison(a, b, rows, mcid=_mcid(phases or {"chronic"}))
        except RobustError as exc:
            return {"error": str(exc)}
        return rc.as_dict() | {"conclusion": conclusion_words(rc)}

    def robust_mean(self, name: str, members: set[int]) -> float | None:
        """Mean over draws of the draw's mean endpoint of ``name`` on ``members`` (draws without one left out)."""
        means = []
        for draw in self.by_draw(members):
            vals = [v for j in draw if (v := self.endpoint(name, j)) is not None]
            if vals:
                means.append(sum(vals) / len(vals))
        return sum(means) / len(means) if means else None


def robust_section(config: TrialConfig, courses: Mapping[str, Sequence[Course | None]]) -> dict[str, Any]:
    """``{"comparisons": ..., "recommendations": ...}`` of :func:`robust_comparisons` and
    :func:`recommendations`, from one pass over the courses."""  # noqa: D205, D209
    cohort = _Cohort(config, courses)
    return {"comparisons": _comparisons(config, cohort), "recommendations": _recommendations(config, cohort)}


def robust_comparisons(config: TrialConfig, courses: Mapping[str, Sequence[Course | None]]) -> list[dict[str, Any]]:
    """Per pair of policies (the order of ``itertools.combinations``), the robust comparison and its subgroups.

    Returns
    -------
    list of dict
        ``{"a", "b", "overall": {...}, "subgroups": {"severity": {NAME: {...}}, "time since stroke":
        {...}}}``, each ``{...}`` a :meth:`~sims.trial.robust.RobustComparison.as_dict` with its
        ``"conclusion"`` in words, or ``{"error": why}`` when it cannot be made.
    """
    return _comparisons(config, _Cohort(config, courses))


def _comparisons(config: TrialConfig, cohort: _Cohort) -> list[dict[str, Any]]:
    severities = sorted({t["severity"] for t in cohort.traits.values()}, key=_order)
    phases = sorted({t["time since stroke"] for t in cohort.traits.values()}, key=_order)
    out = []
    for a, b in itertools.combinations(list(config.policies), 2):
        groups = {
            "severity": {g: cohort.compare(a, b, cohort.members(severity=g)) for g in severities},
            "time since stroke": {g: cohort.compare(a, b, cohort.members(phase=g)) for g in phases},
        }
        out.append({"a": a, "b": b, "overall": cohort.compare(a, b, cohort.members()), "subgroups": groups})
    return out


def recommendations(config: TrialConfig, courses: Mapping[str, Sequence[Course | None]]) -> list[dict[str, Any]]:
    """Per cell (severity x time since stroke), the recommended policy and how sure it is.

    In each cell a policy's robust mean is the mean over draws of its patients' mean endpoint in
    that draw (draws without a finished patient of the cell left out). The recommended policy has
    the largest; it is compared with the next best by :func:`sims.trial.robust.robust_comparison`
    (``p_better``, ``p_mcid``: the probability that it beats the next best by the MCID).

    Returns
    -------
    list of dict
        ``{"severity", "time since stroke", "patients", "best", "next", "means": {policy: mean},
        "comparison": {...}}`` (``comparison`` ``{"error": ...}`` when the cell is too small).
    """
    return _recommendations(config, _Cohort(config, courses))


def _recommendations(config: TrialConfig, cohort: _Cohort) -> list[dict[str, Any]]:
    cells = {(t["severity"], t["time since stroke"]) for t in cohort.traits.values()}
    out = []
    for sev, ph in sorted(cells, key=lambda c: (_order(c[0]), _order(c[1]))):
        members = cohort.members(severity=sev, phase=ph)
        means = {name: cohort.robust_mean(name, members) for name in config.policies}
        ranked = sorted(((m, name) for name, m in means.items() if m is not None), reverse=True)
        row: dict[str, Any] = {"severity": sev, "time since stroke": ph, "patients": len(members), "means": means}
        if len(ranked) < 2:
            best = ranked[0][1] if ranked else None
            out.append(row | {"best": best, "next": None, "comparison": {"error": "fewer than two policies finished"}})
            continue
        (_, best), (_, nxt) = ranked[:2]
        out.append(row | {"best": best, "next": nxt, "comparison": cohort.compare(best, nxt, members)})
    return out


def _order(name: str) -> int:
    order = ["mild", "moderate", "severe"] + [p for p, _ in PHASES]
    return order.index(name) if name in order else len(order)


def _row(label: str, r: Mapping[str, Any]) -> str:
    if "error" in r:
        return f"| {label} | n/a | n/a | n/a | n/a | n/a | {r['error']} |"
    lo, hi = r["ci"]
    return (
        f"| {label} | {r['diff']:.2f} [{lo:.2f}, {hi:.2f}] | {r['p_better']:.2f} | {r['p_mcid']:.2f} / "
        f"{r['p_mcid_b']:.2f} | {'yes' if r['sign_flips'] else 'no'} | {r['draws']} x {r['patients'] / r['draws']:.0f} "
        f"| {r['conclusion']} |"
    )


def robust_summary(report: Mapping[str, Any]) -> list[str]:
    """The lines of ``summary.md``'s robust section (empty for a trial without physiology draws)."""
    robust = report.get("robust")
    if not robust:
        return []
    cfg = report["config"]
    lines = [
        "",
        f"## Robust conclusions over {cfg['uncertainty']} physiology draws",
        "",
        f"Each physiology draw is one value of every uncertain population parameter of the card, with "
        f"{cfg['patients']} new patients in it; the probabilities below mix both sources of uncertainty (which "
        f"physiology is true, and the patients of each). `p_better`: probability that a's mean endpoint exceeds b's; "
        f"`p_mcid`: that it does by at least the MCID (a / b: a beats b, b beats a); `sign flips`: at least "
        f"{SIGN_FLIP_SHARE:.0%} of the draws disagree with the majority on the sign. A conclusion is stated from a "
        f"probability of {CONFIDENT:g}. Method: {robust['method']}",
    ]
    for c in robust["comparisons"]:
        lines += [
            "",
            f"### {c['a']} vs {c['b']}",
            "",
            "| group | a - b [95 % interval] | p_better | p_mcid a / b | sign flips | draws x patients | conclusion |",
            "| --- | --- | --- | --- | --- | --- | --- |",
            _row("all patients", c["overall"]),
        ]
        for trait, groups in c["subgroups"].items():
            lines += [_row(f"{trait}: {g}", r) for g, r in groups.items()]
    lines += [
        "",
        "### Recommended policy per cell (largest robust mean endpoint)",
        "",
        "| severity | time since stroke | patients | recommended | next best | p_better | p_mcid (beats it by it) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in robust.get("recommendations", []):
        cmp = r["comparison"]
        p = (
            ("n/a", "n/a")
            if "error" in cmp
            else (f"{cmp['p_better']:.2f}", f"{cmp['p_mcid']:.2f} (MCID {cmp['mcid']:g})")
        )
        lines.append(
            f"| {r['severity']} | {r['time since stroke']} | {r['patients']} | {r['best']} | {r['next'] or 'n/a'} "
            f"| {p[0]} | {p[1]} |"
        )
    return lines
