"""The campaign's summary: statistics over the cohort, ``summary.md``, ``campaign.json`` and plots.

Intervals are two-sided Student-t intervals at 95 % over the evaluation cohort: for each policy's
mean return, and for the *paired* difference learned minus baseline (every policy met the same
patients with the same seeds, so differences per patient remove the between-patient spread). The
learned policy "beats" a baseline when the interval of the difference lies above 0, "loses" when it
lies below, and the comparison is "inconclusive" otherwise.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np
from scipy.stats import t as student_t

from high_layer.files import atomic_write_json, atomic_write_text
from sims.campaign.closed_loop import trial_lines
from sims.runtime.store import TaskOutcome

__all__ = ["t_interval", "write_campaign_report"]

LEVEL: Final = 0.95


def t_interval(x: Sequence[float], level: float = LEVEL) -> tuple[float, float, float, int]:
    """Mean and two-sided Student-t interval ``(mean, low, high, n)``; NaN bounds when ``n < 2``."""
    arr = np.asarray([v for v in x if v is not None and np.isfinite(v)], dtype=float)
    n = arr.size
    if n == 0:
        return float("nan"), float("nan"), float("nan"), 0
    mean = float(arr.mean())
    if n < 2:
        return mean, float("nan"), float("nan"), n
    half = float(student_t.ppf(0.5 + level / 2, n - 1) * arr.std(ddof=1) / np.sqrt(n))
    return mean, mean - half, mean + half, n


def _fmt(mean: float, lo: float, hi: float, digits: int = 3) -> str:
    if not np.isfinite(lo):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _policy_stats(per: Sequence[Mapping[str, float] | None]) -> dict[str, Any]:
    ok = [r for r in per if r is not None]
    m, lo, hi, n = t_interval([r["return"] for r in ok])
    return {
        "return_mean": m,
        "return_ci": [lo, hi],
        "n": n,
        "mean_reward": float(np.mean([r["mean_reward"] for r in ok])) if ok else float("nan"),
        "a0_switches_per_episode": float(np.mean([r["a0_switches"] for r in ok])) if ok else float("nan"),
        "a1_switches_per_episode": float(np.mean([r["a1_switches"] for r in ok])) if ok else float("nan"),
    }


def _paired(a: Sequence[Mapping[str, float] | None], b: Sequence[Mapping[str, float] | None]) -> dict[str, Any]:
    d = [x["return"] - y["return"] for x, y in zip(a, b, strict=True) if x is not None and y is not None]
    m, lo, hi, n = t_interval(d)
    if n >= 2 and lo > 0:
        verdict = "beats"
    elif n >= 2 and hi < 0:
        verdict = "loses"
    else:
        verdict = "inconclusive"
    return {"difference_mean": m, "difference_ci": [lo, hi], "n_pairs": n, "verdict": verdict}


def factorization_lines(factorization: Mapping[str, Any]) -> list[str]:
    """The summary's factorization table rows and verdict (``"not testable with this data"`` when df = 0)."""
    lines: list[str] = []
    for name in ("P0", "Ps", "P1"):
        f = factorization[name]
        lines.append(f"| {name} | {f['statistic']:.2f} | {f['df']} | {f['p_value']:.3g} | {f['violated']} |")
    broken = [n for n in ("P0", "Ps", "P1") if factorization[n]["violated"]]
    untestable = [n for n in ("P0", "Ps", "P1") if int(factorization[n]["df"]) == 0]
    lines.append("")
    if untestable:
        lines.append(
            f"Not testable with this data for {', '.join(untestable)}: the test had no degrees of freedom "
            "(every conditioning cell saw at most one outcome or one value of the other factors)."
        )
        lines.append("")
    if broken:
        lines.append(
            f"**The simulator does not respect Definition 1 for {', '.join(broken)}** (family-wise level "
            f"{factorization['alpha']:g}, {factorization['correction']}): the factored estimate is an approximation "
            "there, and the learned policy is only as good as that approximation -- hence the evaluation below "
            "in the simulator itself."
        )
    elif len(untestable) < 3:
        tested = ", ".join(n for n in ("P0", "Ps", "P1") if n not in untestable)
        lines.append(
            f"For {tested}, no next state was found to depend on more than its own parents "
            "(no evidence against Definition 1 at this level)."
        )
    return lines


def _label_groups(x: np.ndarray, y: np.ndarray, labels: np.ndarray) -> dict[tuple[float, float], list[float]]:
    """Points that coincide (same ``x``, ``y`` within 1 % of the y range) share one label listing their etas."""
    span = float(np.ptp(y)) if y.size and np.all(np.isfinite(y)) and np.ptp(y) > 0 else 1.0
    groups: dict[tuple[float, float], list[float]] = {}
    for xi, yi, li in zip(x, y, labels, strict=True):
        key = next((k for k in groups if k[0] == float(xi) and abs(k[1] - float(yi)) <= 0.01 * span), None)
        groups.setdefault(key or (float(xi), float(yi)), []).append(float(li))
    return groups


def _plots(out: Path, names: list[str], stats: Mapping[str, Any], tradeoff: list[dict[str, Any]]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(names)), 4))
    means = np.array([stats[k]["return_mean"] for k in names])
    los = np.array([stats[k]["return_ci"][0] for k in names])
    his = np.array([stats[k]["return_ci"][1] for k in names])
    err = np.nan_to_num(np.vstack([means - los, his - means]))
    colors = ["tab:green" if k == "learned" else "tab:gray" for k in names]
    ax.bar(range(len(names)), means, yerr=err, color=colors, capsize=4)
    ax.set_xticks(range(len(names)), names, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("discounted return in the simulator")
    ax.set_title(f"evaluation cohort: mean and {LEVEL:.0%} t-interval")
    fig.tight_layout()
    fig.savefig(out / "values.png", dpi=150)
    plt.close(fig)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    eta = np.array([r["eta"] for r in tradeoff])
    sim = np.array([r["sim_return_mean"] for r in tradeoff])
    lo = np.array([r["sim_return_ci"][0] for r in tradeoff])
    hi = np.array([r["sim_return_ci"][1] for r in tradeoff])
    sw_model = np.array([r["model_switches_a0"] for r in tradeoff])
    sw_sim = np.array([r["sim_a0_switches_per_episode"] for r in tradeoff])
    ax1.errorbar(sw_model, sim, yerr=np.nan_to_num(np.vstack([sim - lo, hi - sim])), fmt="o", capsize=3)
    ax1.margins(x=0.15, y=0.08)
    ax1.set_xlabel("patient (Agent0) policy switches while learning")
    ax1.set_ylabel("discounted return in the simulator")
    ax1.set_title(f"therapy-plan switches vs value over eta ({LEVEL:.0%} t-interval)", fontsize=9)
    left, right = ax1.get_xlim()
    for (x, y), etas in _label_groups(sw_model, sim, eta).items():
        inner = x > (left + right) / 2  # labels point to the middle of the panel, so none crosses its edge
        ax1.annotate("eta = " + ", ".join(f"{e:g}" for e in etas), (x, y), fontsize=7, xytext=(-5 if inner else 5, 4),
                     textcoords="offset points", ha="right" if inner else "left")  # fmt: skip
    # the eta grid includes 0, which no log axis can show: the grid's values are placed evenly and labelled
    pos = np.arange(eta.size)
    ax2.plot(pos, sw_model, "s-", label="Agent0 policy switches while learning (model)")
    ax2.plot(pos, sw_sim, "o-", label="strategy switches per episode (simulator)")
    ax2.set_xticks(pos, [f"{e:g}" for e in eta])
    ax2.set_xlim(-0.4, eta.size - 0.6)
    ax2.set_xlabel("relative eta (the grid's values, evenly spaced)")
    ax2.set_ylabel("switches")
    ax2.margins(y=0.1)
    fig.legend(*ax2.get_legend_handles_labels(), loc="outside lower right", fontsize=7, ncol=2)
    fig.savefig(out / "tradeoff.png", dpi=150)
    plt.close(fig)
    return ["values.png", "tradeoff.png"]


def write_campaign_report(
    out: Path,
    *,
    config: Any,
    solved: list[dict[str, Any]],
    evaluation: Any,
    trial: Mapping[str, Any] | None,
    factorization: Mapping[str, Any],
    n_transitions: int,
    outcomes: Sequence[TaskOutcome],
    ended_early: Sequence[str] = (),
    timings: Mapping[str, float],
    model_labels: Mapping[str, Sequence[str]],
    plots: bool = True,
) -> dict[str, Any]:
    """Compute the statistics and write ``campaign.json``, ``summary.md`` and (with episodes) the plots.

    Parameters
    ----------
    evaluation : sims.campaign.evaluate.EpisodeEvaluation or None
        The episode evaluation (``None`` when ``evaluate`` has no ``"episodes"``).
    trial : mapping or None
        The closed-loop trial's summary (:func:`sims.campaign.closed_loop.run_closed_loop`).
    plots : bool
        Write the figures (``campaign.json`` lists the ones written).
    """
    learned = next(s for s in solved if s["eta"] == config.eta_learned)
    failed = [o for o in outcomes if o.status == "failed"]
    counts = {s: sum(o.status == s for o in outcomes) for s in ("ok", "skipped", "failed")}
    report: dict[str, Any] = {
        "config": config.as_dict(),
        "interval": f"two-sided Student-t, {LEVEL:.0%}, over the "
        f"{'evaluation cohort' if evaluation is not None else 'trial cohort'} (paired for differences)",
        "n_transitions": n_transitions,
        "factorization": dict(factorization),
        "learned": {"eta": learned["eta"], "pi0": learned["pi0"], "pi1": learned["pi1"], "key": learned["key"]},
        "labels": {k: list(v) for k, v in model_labels.items()},
    }
    tradeoff = []
    if evaluation is not None:
        returns, baselines = evaluation.returns, evaluation.baselines
        stats = {"learned": _policy_stats(returns[learned["key"]])}
        for b in baselines:
            stats[b] = _policy_stats(returns[b])
        report["policies"] = stats
        report["comparisons"] = {b: _paired(returns[learned["key"]], returns[b]) for b in baselines}
        for s in solved:
            st = _policy_stats(returns[s["key"]])
            tradeoff.append(
                {
                    "eta": s["eta"],
                    "eta_abs": s["eta_abs"],
                    "outcome": s["outcome"],
                    "model_switches_a0": s["model_switches_a0"],
                    "model_value": s["model_value"],
                    "sim_return_mean": st["return_mean"],
                    "sim_return_ci": st["return_ci"],
                    "sim_a0_switches_per_episode": st["a0_switches_per_episode"],
                    "pi0": s["pi0"],
                    "pi1": s["pi1"],
                }
            )
    else:
        tradeoff = [{k: s[k] for k in ("eta", "eta_abs", "outcome", "model_switches_a0", "model_value", "pi0", "pi1")}
                    for s in solved]  # fmt: skip
    report["tradeoff"] = tradeoff
    if trial is not None:
        report["trial"] = dict(trial)
    report |= {
        "tasks": counts,
        "failures": [{"key": o.key, "attempts": o.attempts, "error": o.error} for o in failed],
        "ended_early": list(ended_early),
        "timings_s": dict(timings),
    }
    report["plots"] = (
        _plots(out, list(report["policies"]), report["policies"], tradeoff) if evaluation and plots else []
    )
    atomic_write_json(out / "campaign.json", json.loads(json.dumps(report, default=float)))

    judged = []
    if evaluation is not None:
        judged.append(f"evaluation cohort: {config.eval_patients} patients (independent draw), same patients and "
                      "seeds for every policy")  # fmt: skip
    if trial is not None:
        judged.append(f"held-out trial: {trial['config']['patients']} patients, on recovery")
    lines = [
        "# Campaign summary",
        "",
        f"{config.episodes} exploration episodes ({config.exploration}) x {config.blocks} blocks of "
        f"{config.block_duration:g} s, simulator `{config.simulator}`, abstraction `{config.abstraction}`, seed "
        f"{config.seed}: {n_transitions} transitions. Judged by: {'; '.join(judged)}. Intervals: {report['interval']}.",
        "",
        "## Factorization test (Definition 1) on the exploration data",
        "",
        "| factor | G | df | p-value | violated |",
        "| --- | ---: | ---: | ---: | --- |",
    ]
    lines += factorization_lines(factorization)
    if evaluation is not None:
        lines += _episode_lines(learned, report["policies"], report["comparisons"], tradeoff)
    else:
        lines += ["", f"Learned policy: Revised PI for the patient, relative eta = {learned['eta']:g} "
                  f"({learned['outcome']}, value {learned['model_value']:.3f} on the estimate)."]  # fmt: skip
    if trial is not None:
        lines += ["", *trial_lines(trial)]
    lines += [
        "",
        f"Tasks: {counts['ok']} run, {counts['skipped']} resumed (already finished), {counts['failed']} failed.",
    ]
    for o in failed:
        lines.append(f"- failed: `{o.key}` after {o.attempts} attempt(s): {o.error}")
    if ended_early:
        lines.append(f"Exploration episodes ended early (too many diverged blocks): {', '.join(ended_early)}.")
    if plots:
        figures = "`values.png`, `tradeoff.png`, " if evaluation is not None else ""
        lines += ["", f"Plots: {figures}`estimate/` (estimated factors, coverage, factored vs joint)"
                  + (", `trial/` (recovery curves, comparisons)." if trial is not None else ".")]  # fmt: skip
    else:
        lines += ["", "Plots: none (run without figures)."]
    atomic_write_text(out / "summary.md", "\n".join(lines) + "\n")
    return report


def _episode_lines(
    learned: Mapping[str, Any],
    stats: Mapping[str, Any],
    comparisons: Mapping[str, Any],
    tradeoff: Sequence[Mapping[str, Any]],
) -> list[str]:
    """The summary's tables of the episode evaluation (policies, paired differences, eta trade-off)."""
    lines = [
        "",
        f"## Policies in the simulator (learned: Revised PI for the patient, relative eta = {learned['eta']:g})",
        "",
        "| policy | discounted return [95% CI] | mean block reward | strategy switches / episode | n |",
        "| --- | --- | ---: | ---: | ---: |",
    ]
    for name, st in stats.items():
        lines.append(
            f"| {name} | {_fmt(st['return_mean'], *st['return_ci'])} | {st['mean_reward']:.3f} | "
            f"{st['a0_switches_per_episode']:.2f} | {st['n']} |"
        )
    lines += ["", "## Learned policy against each baseline (paired differences)", ""]
    lines += ["| baseline | learned - baseline [95% CI] | verdict |", "| --- | --- | --- |"]
    for b, c in comparisons.items():
        lines.append(f"| {b} | {_fmt(c['difference_mean'], *c['difference_ci'])} | **{c['verdict']}** |")
    lines += ["", "## Switches against value over eta (measured in the simulator)", ""]
    lines += [
        "| eta (rel) | co-adaptation | Agent0 switches while learning | model value | "
        "simulator return [95% CI] | strategy switches / episode |",
        "| ---: | --- | ---: | ---: | --- | ---: |",
    ]
    for r in tradeoff:
        lines.append(
            f"| {r['eta']:g} | {r['outcome']} | {r['model_switches_a0']} | {r['model_value']:.3f} | "
            f"{_fmt(r['sim_return_mean'], *r['sim_return_ci'])} | {r['sim_a0_switches_per_episode']:.2f} |"
        )
    return lines
