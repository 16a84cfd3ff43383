"""The outputs of a sensitivity study: ``sensitivity.json`` and the figure ``sensitivity.png``.

Neither holds a time or a path that changes between runs, so a resumed study writes the same bytes.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["figure", "write_report"]


def _label(name: str, space: Mapping[str, Any]) -> str:
    d = space[name]
    lo, hi = d["centre_range"]
    return f"{name.removeprefix('recovery.')}\n({d['centre']} {lo:.3g}-{hi:.3g})"


def figure(path: Path, report: Mapping[str, Any]) -> None:
    """Draw the indices with their bootstrap intervals (Morris: mu* and mu* vs sigma; Sobol': S1 and ST)."""
    import matplotlib  # noqa: PLC0415  (matplotlib is imported only to draw)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    params, space, q = report["parameters"], report["space"], report["question"]
    morris = report["method"] == "morris"
    key = "mu_star" if morris else "ST"
    order = sorted(params, key=lambda n: -(params[n][key] or 0.0))
    labels = [_label(n, space) for n in order]
    ys = list(range(len(order)))
    height = max(3.8, 0.6 * len(order) + 2.0)
    fig, axes = plt.subplots(1, 2, figsize=(12.0, height), squeeze=False)
    ax = axes[0][0]

    def bars(ax: Any, field: str, offset: float, color: str, label: str) -> None:
        vals = [params[n][field] or 0.0 for n in order]
        floor = 0.0 if field == "mu_star" else -np.inf  # mu* >= 0: its normal-approximation interval is cut at 0
        lo = [v - max(floor, params[n][f"{field}_ci"][0] if params[n][f"{field}_ci"][0] is not None else v)
              for n, v in zip(order, vals, strict=True)]  # fmt: skip
        hi = [(params[n][f"{field}_ci"][1] if params[n][f"{field}_ci"][1] is not None else v) - v
              for n, v in zip(order, vals, strict=True)]  # fmt: skip
        ax.barh([y + offset for y in ys], vals, height=0.38 if not morris else 0.6, color=color, label=label,
                xerr=[lo, hi], capsize=3, error_kw={"lw": 0.9})  # fmt: skip

    if morris:
        bars(ax, "mu_star", 0.0, "tab:blue", "mu* (95 % bootstrap interval)")
        ax.set_xlabel("mu*: FM-UE points of the contrast\nper full range of the population centre")
    else:
        bars(ax, "S1", -0.2, "tab:blue", "S1 (first order)")
        bars(ax, "ST", 0.2, "tab:orange", "ST (total)")
        ax.set_xlabel("Sobol' index (share of the contrast's variance)\nwith 95 % bootstrap intervals")
    ax.set_yticks(ys, labels, fontsize=7.5)
    ax.set_ylim(len(order) - 0.5, -0.5)
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.legend(fontsize=8, loc="lower right")
    ax2 = axes[0][1]
    if morris:
        top = max([params[n]["mu_star"] or 0.0 for n in order] + [1e-12])
        small = [n for n in order if (params[n]["mu_star"] or 0.0) < 0.05 * top]
        for n in order:
            p = params[n]
            ax2.scatter([p["mu_star"] or 0.0], [p["sigma"] or 0.0], color="tab:blue")
            if n not in small:
                ax2.annotate(n.removeprefix("recovery."), (p["mu_star"] or 0.0, p["sigma"] or 0.0), fontsize=7.5,
                             xytext=(4, 2), textcoords="offset points")  # fmt: skip
        if small:
            names = "\n".join(n.removeprefix("recovery.") for n in small)
            ax2.text(0.02, 0.97, f"mu* below 5 % of the largest:\n{names}", transform=ax2.transAxes, fontsize=7,
                     va="top", wrap=True)  # fmt: skip
        ax2.set_xlim(0.0, 1.3 * top)
        ax2.set_ylim(bottom=0.0, top=1.3 * max([params[n]["sigma"] or 0.0 for n in order] + [1e-12]))
        ax2.set_xlabel("mu* (importance)")
        ax2.set_ylabel("sigma (non-linearity or interactions)")
        ax2.set_title("Morris screening: mu* against sigma", fontsize=9)
    else:
        ax2.hist(report["answers"], bins=min(30, max(5, len(report["answers"]) // 4)), color="0.6")
        ax2.set_xlabel("contrast A - B at the parameter samples, FM-UE points")
        ax2.set_ylabel("samples")
        ax2.set_title("Spread of the answer over the design", fontsize=9)
    if "protocol" in q:  # on a replication protocol's patients and calendar
        who = (f"{q['patients']} patients of {q['protocol']}, arm {q['arm']}'s {q['sessions']} sessions, "
               f"to week {q['assessment_week']:g}")  # fmt: skip
    else:
        who = (f"{q['patients']} patients, {q['subgroup'] or 'all presets'}, {q['sessions']} sessions x "
               f"{q['blocks']} blocks")  # fmt: skip
    fig.suptitle(f"Sensitivity of the mean FM-UE change, {q['policies'][0]} minus {q['policies'][1]}\n"
                 f"({who}; {report['method']}, {report['n_samples']} samples)", fontsize=9.5)  # fmt: skip
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(path, dpi=130, metadata={"Software": None})
    plt.close(fig)


def write_report(directory: Path, report: Mapping[str, Any], *, plots: bool = True) -> None:
    """Write ``sensitivity.json`` and (with ``plots``) ``sensitivity.png`` to ``directory``."""
    (directory / "sensitivity.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    if plots:
        figure(directory / "sensitivity.png", report)
