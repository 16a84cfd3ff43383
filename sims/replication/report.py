"""The replication's reports: ``replication.json``, the reviewer's table ``replication.md``, one figure.

``replication.json``::

    {"config": {...}, "protocols": [{"name", "citation", "role", "arms": {ARM: {"n", "n_published",
      "therapy", "fm_ue_baseline": {"mean", "sd"}, "change": {WEEK: {"mean", "sd"}}, "screened_per_patient",
      "nonfitters", "days_since_stroke": {"median", "range"}}}, "rows": [compare_row(...)], "agree": k,
      "rows_compared": m}], "run": {...}}

``replication.md`` has one table per protocol (calibration rows marked), then each row's notes; the
figure (``replication.png``) shows every row's published estimate and interval beside the simulated
estimate and its interval at the published n, FM-UE points on the left, standardized effects on the right.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from low_layer.outcomes.fugl_meyer import fm_ue_mcid
from sims.replication.analysis import compare_row
from sims.replication.results import PatientCourse
from sims.replication.therapy import policy_name, session_practice
from sims.runtime.store import TaskOutcome

__all__ = ["replication_markdown", "write_report"]


def _stats(x: Sequence[float]) -> dict[str, float | None]:
    a = np.asarray(x, dtype=np.float64)
    if a.size == 0:
        return {"mean": None, "sd": None}
    return {"mean": float(a.mean()), "sd": float(a.std(ddof=1)) if a.size > 1 else None}


def _arm_summary(protocol: Any, arm: Any, courses: Sequence[PatientCourse], n_sim: int) -> dict[str, Any]:
    change: dict[str, Any] = {}
    for w in protocol.weeks:
        vals = [a.fm_ue_change for c in courses for a in c.assessments if math.isclose(a.week, w)]
        change[f"{w:g}"] = _stats(vals)
    days = [c.days_since_stroke for c in courses]
    return {
        "n": len(courses),
        "n_planned": n_sim,
        "n_published": arm.n,
        "therapy": arm.therapy,
        "policy": policy_name(arm),
        "sessions": arm.sessions,
        "sessions_per_week": arm.sessions_per_week,
        "start_week": arm.start_week,
        "practice_seconds_per_session": session_practice(arm),
        "fm_ue_baseline": _stats([c.fm_ue_baseline for c in courses]),
        "change": change,
        "screened_per_patient": float(np.mean([c.screened for c in courses])) if courses else None,
        "nonfitters": int(sum(c.nonfitter for c in courses)),
        "days_since_stroke": {
            "median": float(np.median(days)) if days else None,
            "range": [float(min(days)), float(max(days))] if days else None,
        },
    }


def _fmt(x: Any, digits: int = 2) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def _ci(pair: Sequence[Any] | None, digits: int = 2) -> str:
    if not pair or pair[0] is None:
        return "n/a"
    return f"[{pair[0]:.{digits}f}, {pair[1]:.{digits}f}]"


def replication_markdown(report: Mapping[str, Any]) -> str:
    """The reviewer's table of ``report`` (the content of ``replication.json``)."""
    cfg = report["config"]
    lo, hi = fm_ue_mcid()
    lines = [
        "# Virtual replications of published trials",
        "",
        f"Seed {cfg['seed']}; {cfg['blocks']} simulated block(s) of {cfg['block_duration']:g} s per session; "
        + ("each arm at its published n." if cfg["n"] is None else f"{cfg['n']} simulated patients per arm.")
        + " Simulated: the estimate with the central 95 % of the simulated trial's sampling distribution "
        "at the published n (normal, SE scaled to the published arm sizes). *Agrees*: the published estimate "
        "lies in that interval. Rows on the ARAT are compared by the standardized effect (the simulator "
        f"measures the FM-UE). MCID of the FM-UE: {lo:g}-{hi:g} points (Page, Fulk & Boyne 2012).",
        "",
    ]
    for p in report["protocols"]:
        role = "calibration (the model was tuned on it)" if p["role"] == "calibration" else "validation"
        lines += [f"## {p['name']} ({role})", "", p["citation"], ""]
        lines += ["| Row | Compared on | Published [95 % CI] | Simulated [95 % at published n] | Agrees | Direction |",
                  "|---|---|---|---|---|---|"]  # fmt: skip
        for r in p["rows"]:
            pub, sim = r["published"], r["simulated"]
            if r["compared_on"] == "points":
                pub_s = f"{_fmt(pub['value'])} {_ci(pub['ci'])}"
            elif r["compared_on"] == "finding":
                pub_s = f"finding: {pub['finding']}"
            else:
                pub_s = f"SMD {_fmt(pub['smd'])} {_ci(pub['smd_ci'])}"
            sim_s = f"{_fmt(sim['value'])} {_ci(sim['interval_at_published_n'])}"
            if r["compared_on"] == "finding":
                sim_s += f" ({sim.get('finding', 'n/a')})"
            agree = {True: "yes", False: "**no**", None: "n/a"}[r["agrees"]]
            direction = {True: "same", False: "**opposite**", None: "n/a"}[r["direction_agrees"]]
            unit = {"points": "FM-UE points", "finding": "finding (FM-UE points)"}.get(r["compared_on"], "SMD")
            lines.append(f"| {r['label']} | {unit} | {pub_s} | {sim_s} | {agree} | {direction} |")
        lines += ["", f"{p['agree']} of {p['rows_compared']} rows agree.", ""]
        lines += ["| Arm | Therapy | n (published) | Baseline FM-UE | Change (mean ± SD) by week | Non-fitters |",
                  "|---|---|---|---|---|---|"]  # fmt: skip
        for name, a in p["arms"].items():
            base = a["fm_ue_baseline"]
            change = "; ".join(f"wk {w}: {_fmt(s['mean'], 1)} ± {_fmt(s['sd'], 1)}" for w, s in a["change"].items())
            head = f"| {name} | {a['therapy']} ({a['policy']}) | {a['n']} ({a['n_published']}) | "
            lines.append(head + f"{_fmt(base['mean'], 1)} ± {_fmt(base['sd'], 1)} | {change} | {a['nonfitters']} |")
        notes = [f"- {r['label']}: {r['published']['source']}" for r in p["rows"]]
        lines += ["", "Sources of the published rows:", "", *notes, ""]
    run = report["run"]
    lines.append(f"{run['patients_run']} patients simulated in {run['wall_seconds']:.0f} s; "
                 f"{run['failed']} failed.")  # fmt: skip
    return "\n".join(lines) + "\n"


def _figure(path: Path, report: Mapping[str, Any]) -> None:
    """Published against simulated, one row per published result (points left, SMD right)."""
    import matplotlib  # noqa: PLC0415  (matplotlib is imported only to draw)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    rows = [(p["name"], p["role"], r) for p in report["protocols"] for r in p["rows"]]
    panels = [("points", "difference or change, FM-UE points"), ("smd", "standardized effect (SMD)")]
    rows = [(n, role, r) for n, role, r in rows if r["compared_on"] != "finding"]  # no number to draw
    present = [(k, t) for k, t in panels if any(r["compared_on"] == k for _, _, r in rows)]
    if not present:
        return
    height = max(2.8, 0.45 * max(sum(r["compared_on"] == k for _, _, r in rows) for k, _ in present) + 1.8)
    fig, axes = plt.subplots(1, len(present), figsize=(6.5 * len(present), height), squeeze=False)
    for ax, (kind, title) in zip(axes[0], present, strict=True):
        mine = [(n, role, r) for n, role, r in rows if r["compared_on"] == kind]
        for y, (_, _, r) in enumerate(mine):
            pub, sim = r["published"], r["simulated"]
            pv, pci = (pub["value"], pub["ci"]) if kind == "points" else (pub["smd"], pub["smd_ci"])
            sv, sci = sim["value"], sim["interval_at_published_n"]
            ax.errorbar([pv], [y + 0.15], xerr=[[pv - pci[0]], [pci[1] - pv]], fmt="s", color="black",
                        capsize=3, label="published" if y == 0 else None)  # fmt: skip
            if sv is not None and sci[0] is not None:
                color = "tab:blue" if r["agrees"] else "tab:red"
                ax.errorbar([sv], [y - 0.15], xerr=[[sv - sci[0]], [sci[1] - sv]], fmt="o", color=color,
                            capsize=3, label="simulated (95 % at published n)" if y == 0 else None)  # fmt: skip
        labels = [f"{name}{' (calibration)' if role == 'calibration' else ''}: {r['label'].rsplit(' (', 1)[0]}"
                  for name, role, r in mine]  # fmt: skip
        ax.set_yticks(range(len(mine)), labels, fontsize=8)
        ax.axvline(0.0, color="0.6", lw=0.8, zorder=0)
        ax.set_ylim(len(mine) - 0.5, -0.5)
        ax.set_xlabel(title)
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.suptitle("Virtual replications: published (black) vs simulated (blue agrees, red does not)", fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=130)
    plt.close(fig)


def write_report(
    directory: Path,
    config: Any,
    courses: Mapping[str, Mapping[str, Sequence[PatientCourse]]],
    outcomes: Sequence[TaskOutcome],
    *,
    wall_seconds: float,
    plots: bool = True,
) -> dict[str, Any]:
    """Write ``replication.json``, ``replication.md`` and (with ``plots``) ``replication.png`` to ``directory``."""
    protocols = []
    for protocol in config.protocols:
        arms = courses[protocol.name]
        rows = [compare_row(row, protocol, arms) for row in protocol.published]
        compared = [r for r in rows if r["agrees"] is not None]
        protocols.append(
            {
                "name": protocol.name,
                "citation": protocol.citation,
                "role": protocol.role,
                "path": str(protocol.path),
                "arms": {a.name: _arm_summary(protocol, a, arms[a.name], config.arm_n(a)) for a in protocol.arms},
                "rows": rows,
                "agree": sum(bool(r["agrees"]) for r in compared),
                "rows_compared": len(compared),
            }
        )
    failed = [o for o in outcomes if o.status == "failed"]
    report = {
        "config": config.as_dict(),
        "protocols": protocols,
        "run": {
            "patients_run": sum(o.status == "ok" for o in outcomes),
            "patients_skipped": sum(o.status == "skipped" for o in outcomes),
            "failed": len(failed),
            "failures": [{"key": o.key, "error": o.error} for o in failed],
            "wall_seconds": wall_seconds,
        },
    }
    (directory / "replication.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    (directory / "replication.md").write_text(replication_markdown(report), encoding="utf-8")
    if plots:
        _figure(directory / "replication.png", report)
    return report
