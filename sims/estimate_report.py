"""The estimation report: ``report.json`` and plots of the estimated factors, their uncertainty and coverage.

Written by ``camdp estimate --report DIR`` and by campaigns. Plots use matplotlib's Agg backend.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from high_layer.estimation.estimator import FactoredEstimate
from high_layer.estimation.factorization import FactorizationReport
from high_layer.estimation.study import EstimatorComparison, compare_estimators
from high_layer.files import atomic_write_text
from high_layer.limits import DENSE_MAX_STATES

__all__ = ["comparison_dict", "estimate_dict", "write_estimate_report"]

_FACTORS: Final = ("P0", "Ps", "P1")
#: Largest number of (action, state) rows drawn as individual bar panels; beyond it, heatmaps.
_MAX_PANELS: Final = 12
#: Mean-TV errors at which the report states how many transitions each estimator needs.
_TARGETS: Final = (0.1, 0.05, 0.02)


def _row_labels(est: FactoredEstimate, name: str) -> list[str]:
    lab = est.model.labels
    if name == "P0":
        return [f"{a} | {s}" for a in lab.A0 for s in lab.S0]
    if name == "Ps":
        return [f"{a},{b} | {s}" for a in lab.A0 for b in lab.A1 for s in lab.Ss]
    return [f"{b} | {s}" for b in lab.A1 for s in lab.S1]


def _next_labels(est: FactoredEstimate, name: str) -> tuple[str, ...]:
    lab = est.model.labels
    return {"P0": lab.S0, "Ps": lab.Ss, "P1": lab.S1}[name]


def estimate_dict(est: FactoredEstimate) -> dict[str, Any]:
    """JSON-ready counts, visits, estimates and credible intervals per factor."""
    out: dict[str, Any] = {}
    for k, name in enumerate(_FACTORS):
        out[name] = {
            "estimate": getattr(est.model, name).tolist(),
            "lower": est.lower[k].tolist(),
            "upper": est.upper[k].tolist(),
            "counts": est.counts.counts[k].tolist(),
            "visits": est.visits[k].tolist(),
            "unvisited_rows": int(est.unvisited[k].sum()),
            "rows": int(est.unvisited[k].size),
        }
    return out


def comparison_dict(cmp: EstimatorComparison) -> dict[str, Any]:
    """JSON-ready factored-versus-joint comparison, with the transitions each needs at a few error targets."""
    need = {}
    for target in _TARGETS:
        fac, joint = cmp.samples_for_error(target)
        need[str(target)] = {
            "factored": fac if np.isfinite(fac) else None,
            "joint": joint if np.isfinite(joint) else None,
        }
    return {
        "n": cmp.n.tolist(),
        "factored_error": cmp.factored_error.tolist(),
        "joint_error": cmp.joint_error.tolist(),
        "factored_sd": cmp.factored_sd.tolist(),
        "joint_sd": cmp.joint_sd.tolist(),
        "interval_coverage": cmp.coverage.tolist(),
        "credibility": cmp.credibility,
        "repeats": cmp.repeats,
        "error_metric": "mean total variation over joint rows (a0, a1, s)",
        "transitions_needed": need,
    }


#: Resolution of every report figure (print quality).
_DPI: Final = 150


def _short(label: str) -> str:
    """A long label cut at its first colon (``"NIHSS-like 2: some effort ..."`` -> ``"NIHSS-like 2"``)."""
    return label.split(":", 1)[0] if len(label) > 18 and ":" in label else label


def _text_color(rgba: Any) -> str:
    """Black or white, whichever reads better on a cell of colour ``rgba`` (relative luminance)."""
    r, g, b = rgba[:3]
    return "k" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.45 else "w"


def _action_labels(est: FactoredEstimate, name: str) -> list[str]:
    lab = est.model.labels
    if name == "P0":
        return list(lab.A0)
    if name == "Ps":
        return [f"{a}, {b}" for a in lab.A0 for b in lab.A1]
    return list(lab.A1)


def _factor_heatmaps(
    est: FactoredEstimate, name: str, P: NDArray[np.float64], width: NDArray[np.float64], visits: NDArray[Any]
) -> Any:
    """One small ``state x next state`` heatmap per action: estimates above, credible-interval widths below.

    Parameters
    ----------
    P, width : ndarray, shape (n_actions, S, S)
        Posterior mean and credible-interval width per action, from-state and next state.
    visits : ndarray, shape (n_actions, S)
        Visits of each (action, from-state) row.
    """
    import matplotlib.pyplot as plt

    n_act, S, _ = P.shape
    states = [_short(s) for s in _next_labels(est, name)]
    ticks = states if S <= 8 else [str(j) for j in range(S)]
    actions = _action_labels(est, name)
    ncol = min(4, n_act)
    nrow = -(-n_act // ncol)
    cell = 0.42 if S <= 8 else 0.2
    side = max(2.6, cell * S + 1.6)
    fig, axes = plt.subplots(2 * nrow, ncol, figsize=(side * ncol + 1.6, (side + 0.3) * 2 * nrow + 0.8), squeeze=False,
                             layout="constrained")  # fmt: skip
    images = {}
    for part, (data, cmap) in enumerate(((P, "viridis"), (width, "magma"))):
        block = axes[part * nrow : (part + 1) * nrow]
        for i, ax in enumerate(block.ravel()):
            if i >= n_act:
                ax.axis("off")
                continue
            im = ax.imshow(data[i], vmin=0, vmax=1, cmap=cmap, interpolation="nearest")
            images[part] = (im, block)
            ax.set_title(actions[i], fontsize=8)
            ax.set_xticks(range(S), ticks, fontsize=7, rotation=30, ha="right", rotation_mode="anchor")
            rows = [f"{t} (n={v})" for t, v in zip(ticks, visits[i], strict=True)] if part == 0 else ticks
            ax.set_yticks(range(S), rows if i % ncol == 0 else [""] * S, fontsize=7)
            if S <= 6:
                for (r, c), v in np.ndenumerate(data[i]):
                    ax.text(
                        c, r, f"{v:.2f}", ha="center", va="center", fontsize=6, color=_text_color(im.cmap(im.norm(v)))
                    )
            if i % ncol == 0:
                ax.set_ylabel("from state", fontsize=8)
            if i >= n_act - ncol:
                ax.set_xlabel("next state", fontsize=8)
    cred = f"{est.credibility:.0%}"
    for part, label in ((0, "posterior mean P(next | action, state)"), (1, f"{cred} credible interval width")):
        im, block = images[part]
        bar = fig.colorbar(im, ax=block.ravel().tolist(), shrink=0.8, aspect=30)
        bar.set_label(label, fontsize=8)
        bar.ax.tick_params(labelsize=7)
    fig.suptitle(
        f"{name}: estimated transition probabilities per action (top) and their {cred} credible interval widths "
        "(bottom); n = visits of the row",
        fontsize=10,
    )
    return fig


def _plot_factor(est: FactoredEstimate, k: int, name: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P = getattr(est.model, name)
    S = P.shape[-1]
    flat = P.reshape(-1, S)
    lo, hi = est.lower[k].reshape(-1, S), est.upper[k].reshape(-1, S)
    visits = est.visits[k].reshape(-1)
    rows = _row_labels(est, name)
    nxt = _next_labels(est, name)
    ticks = [_short(s) for s in nxt] if S <= 6 else [str(j) for j in range(S)]
    if flat.shape[0] <= _MAX_PANELS:
        ncol = min(4, flat.shape[0])
        nrow = -(-flat.shape[0] // ncol)
        fig, axes = plt.subplots(
            nrow, ncol, figsize=(3.2 * ncol, 2.7 * nrow + 0.6), squeeze=False, sharey=True, layout="constrained"
        )
        x = np.arange(S)
        for i, ax in enumerate(axes.ravel()):
            if i >= flat.shape[0]:
                ax.axis("off")
                continue
            yerr = np.vstack([flat[i] - lo[i], hi[i] - flat[i]])
            ax.bar(x, flat[i], color="tab:blue" if visits[i] else "tab:gray", alpha=0.75)
            ax.errorbar(x, flat[i], yerr=np.maximum(yerr, 0), fmt="none", ecolor="k", capsize=2, lw=1)
            action, state = rows[i].split(" | ")
            state = _short(state)
            ax.set_title(f"{action}\nfrom {state} (n = {visits[i]})", fontsize=8)
            ax.set_xticks(x, ticks, fontsize=7, rotation=30, ha="right", rotation_mode="anchor")
            ax.set_ylim(0, 1)
            ax.tick_params(axis="y", labelsize=7)
            if i % ncol == 0:
                ax.set_ylabel("P(next state)", fontsize=8)
        fig.suptitle(
            f"{name}: posterior mean and {est.credibility:.0%} credible interval (gray: unvisited row)", fontsize=10
        )
    else:
        fig = _factor_heatmaps(est, name, P.reshape(-1, S, S), (hi - lo).reshape(-1, S, S), visits.reshape(-1, S))
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _plot_coverage(est: FactoredEstimate, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.layout_engine import ConstrainedLayoutEngine
    from matplotlib.ticker import MaxNLocator

    lab = est.model.labels
    panels: list[tuple[str, NDArray[Any], list[str], tuple[str, ...], str, str]] = [
        ("P0: visits per (a0, s0)", est.visits.P0, list(lab.A0), lab.S0, "a0", "s0"),
        ("Ps: visits per (a0 a1, ss)", est.visits.Ps.reshape(-1, est.visits.Ps.shape[-1]),
         [f"{a}, {b}" for a in lab.A0 for b in lab.A1], lab.Ss, "a0, a1", "ss"),
        ("P1: visits per (a1, s1)", est.visits.P1, list(lab.A1), lab.S1, "a1", "s1"),
    ]  # fmt: skip
    tall = max(len(p[2]) for p in panels)
    layout = ConstrainedLayoutEngine(w_pad=0.15, wspace=0.06)
    fig, axes = plt.subplots(1, 3, figsize=(14, max(4.2, 0.3 * tall + 2.8)), layout=layout)
    for ax, (title, data, ylab, xlab, yname, xname) in zip(axes, panels, strict=True):
        im = ax.imshow(data, aspect="auto", cmap="viridis", interpolation="nearest", vmin=0)
        ax.set_title(title, fontsize=9)
        ax.set_yticks(range(len(ylab)), ylab if len(ylab) <= 24 else [""] * len(ylab), fontsize=7)
        short = [_short(x) for x in xlab]
        ax.set_xticks(
            range(len(xlab)), short if len(xlab) <= 8 else [""] * len(xlab), fontsize=7, rotation=30, ha="right",
            rotation_mode="anchor",
        )  # fmt: skip
        ax.set_xlabel(xname, fontsize=8)
        ax.set_ylabel(yname, fontsize=8)
        if data.size <= 160:
            for (i, j), v in np.ndenumerate(data):
                ax.text(j, i, str(int(v)), ha="center", va="center", fontsize=7, color=_text_color(im.cmap(im.norm(v))))
        # under its own panel, labelled: a colorbar at the panel's right would sit beside the next panel's y label
        bar = fig.colorbar(im, ax=ax, orientation="horizontal", location="bottom", shrink=0.8, aspect=30, pad=0.02)
        bar.locator = MaxNLocator(integer=True)
        bar.update_ticks()
        bar.set_label(f"visits of ({yname}; {xname})", fontsize=8)
        bar.ax.tick_params(labelsize=7)
    fig.suptitle(f"Data coverage: visits per (action, state) row, {est.n_transitions} transitions", fontsize=10)
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def _plot_comparison(cmp: EstimatorComparison, path: Path, note: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    ax.errorbar(cmp.n, cmp.factored_error, yerr=cmp.factored_sd, marker="o", label="factored (P0, Ps, P1)")
    ax.errorbar(cmp.n, cmp.joint_error, yerr=cmp.joint_sd, marker="s", label="joint (unfactored)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("transitions")
    ax.set_ylabel("mean total-variation error of joint P")
    ax.set_title(f"factored vs joint estimate ({note})", fontsize=9)
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    ax2.plot(cmp.n, cmp.coverage, marker="o")
    ax2.axhline(cmp.credibility, color="k", ls="--", label=f"nominal {cmp.credibility:.0%}")
    ax2.set_xscale("log")
    ax2.set_ylim(0, 1.02)
    ax2.set_xlabel("transitions")
    ax2.set_ylabel("fraction of true probabilities inside interval")
    ax2.set_title("credible-interval coverage", fontsize=9)
    ax2.legend()
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)


def write_estimate_report(
    directory: str | os.PathLike[str],
    est: FactoredEstimate,
    factorization: FactorizationReport,
    *,
    inputs: list[str] | None = None,
    model_path: str | None = None,
    compare: bool = True,
    compare_sizes: tuple[int, ...] = (100, 300, 1000, 3000, 10_000, 30_000),
    seed: int = 0,
    plots: bool = True,
) -> dict[str, Any]:
    """Write ``report.json`` and the plots into ``directory``; return the report dict.

    Parameters
    ----------
    directory : path-like
    est : FactoredEstimate
    factorization : FactorizationReport
    inputs : list of str, optional
        The files the table came from.
    model_path : str, optional
        Where the estimated model was saved.
    compare : bool
        Run the factored-versus-joint study. Its known truth is the estimated model itself (data of
        the estimate's sizes are drawn from it with uniformly random actions), so the figure shows what
        the factored structure buys at these sizes. Skipped when the joint model is too big to be dense.
    compare_sizes : tuple of int
        Sample sizes of the study.
    seed : int
        Seed of the study.
    plots : bool
        Write the figures (``report.json`` lists what was written; the numbers are the same without).
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    lab = est.model.labels
    report: dict[str, Any] = {
        "inputs": inputs or [],
        "model": model_path,
        "n_transitions": est.n_transitions,
        "sizes": dict(zip(("S0", "Ss", "S1", "A0", "A1"), est.sizes, strict=True)),
        "labels": lab.as_dict(),
        "prior_alpha": est.alpha,
        "interval_prior_alpha": est.interval_prior,
        "credibility": est.credibility,
        "unvisited_rule": (
            "transition rows never visited are uniform (posterior mean under alpha > 0; with alpha = 0 set uniform "
            "and flagged); an unvisited (s, a, s') reward is its row's mean reward, else the factor's global mean"
        ),
        "factorization": factorization.as_dict(),
        "factors": estimate_dict(est),
        "plots": ["P0.png", "Ps.png", "P1.png", "coverage.png"] if plots else [],
    }
    if plots:
        for k, name in enumerate(_FACTORS):
            _plot_factor(est, k, name, out / f"{name}.png")
        _plot_coverage(est, out / "coverage.png")
    if compare and est.model.n_states <= min(DENSE_MAX_STATES, 400):
        cmp = compare_estimators(est.model, compare_sizes, alpha=max(est.alpha, 0.5), repeats=3, seed=seed)
        report["comparison"] = comparison_dict(cmp) | {"truth": "the estimated model (simulation study)"}
        if plots:
            _plot_comparison(cmp, out / "comparison.png", "truth = this estimate, uniform random actions")
            report["plots"].append("comparison.png")
    else:
        report["comparison"] = None
    atomic_write_text(out / "report.json", json.dumps(report, indent=1) + "\n")
    return report
