"""The trial's report: ``trial.json``, ``summary.md`` and the figures, from the course results.

The **endpoint** is the trial's (:class:`endpoint <sims.trial.config.TrialConfig>`, a name in
:data:`sims.trial.endpoints.ENDPOINTS`); by default the change of the Fugl-Meyer-like probe proxy (0-66,
:func:`low_layer.outcomes.probe_score.fugl_meyer_proxy`) from the baseline probe (start of session
1) to the post-course probe (rested, one interval after the last session: the trial's
post-treatment assessment). Per policy: its mean with a 95 % t interval over patients, the
per-patient values, the recovery curve (change from baseline at the start of every session and at
the post-course probe), dose (active repetitions and active minutes, as the recovery model counts
them), fatigue, safety stops. Between every pair of policies: the paired difference with its t and
bootstrap intervals, the paired t-test and the patients needed for 80 % power
(:mod:`sims.trial.stats`).
"""

from __future__ import annotations

import itertools
import json
import math
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np

from high_layer.files import atomic_write_json, atomic_write_text
from low_layer.outcomes.fugl_meyer import fm_ue_mcid
from sims.runtime.store import TaskOutcome
from sims.trial.ancova import AncovaError, ancova
from sims.trial.config import TrialConfig
from sims.trial.endpoints import endpoint
from sims.trial.plan import PLAN_FILE, plan_digest
from sims.trial.policies import course_key, policy_key
from sims.trial.results import CourseResult, CourseTotals
from sims.trial.robust import SIGN_FLIP_SHARE
from sims.trial.robust_report import robust_section, robust_summary
from sims.trial.stats import interval, paired_difference, spread

__all__ = [
    "assessment_labels",
    "policy_colors",
    "recovery_curve",
    "short_labels",
    "write_report",
]

Courses = Mapping[str, Sequence[CourseResult | None]]


def assessment_labels(sessions: int) -> list[str]:
    """``["baseline", "session 2", ..., "session S", "post"]``: the rested probes of a course."""
    return ["baseline"] + [f"session {s + 1}" for s in range(1, sessions)] + ["post"]


def recovery_curve(per: Sequence[CourseResult | None]) -> list[dict[str, Any]]:
    """Mean change from baseline (95 % t interval) at each rested assessment, over the finished courses."""
    rows = [np.asarray(c.rested_fm_proxy()) - c.baseline.fm_proxy for c in per if c is not None]
    if not rows:
        return []
    arr = np.vstack(rows)
    return [interval(arr[:, j].tolist()).as_dict() for j in range(arr.shape[1])]


def _end_curve(per: Sequence[CourseResult | None]) -> list[dict[str, Any]]:
    rows = [[s.end().fm_proxy - c.baseline.fm_proxy for s in c.sessions] for c in per if c]
    if not rows:
        return []
    arr = np.asarray(rows)
    return [interval(arr[:, j].tolist()).as_dict() for j in range(arr.shape[1])]


def _total(per: Sequence[CourseResult | None], value: Callable[[CourseTotals], float]) -> list[float | None]:
    return [None if c is None else float(value(c.totals)) for c in per]


def _fm_ue(per: Sequence[CourseResult | None], key: str) -> list[float | None]:
    return [None if c is None else float(getattr(c, key)) for c in per]


def _policy_report(name: str, per: Sequence[CourseResult | None], describe: Any) -> dict[str, Any]:
    endpoint = [None if c is None else float(c.endpoint) for c in per]
    controllers: Counter[str] = Counter(b.label for c in per if c is not None for b in c.blocks)
    slots = sum(controllers.values())
    stops = [c.totals.counts.safety_stops for c in per if c is not None]
    return {
        "key": policy_key(name),
        "describe": describe,
        "endpoint": interval(endpoint).as_dict(),
        "fm_ue": {
            "baseline": spread(_fm_ue(per, "fm_ue_baseline")).as_dict(),
            "post": spread(_fm_ue(per, "fm_ue_post")).as_dict(),
            "change": interval(_fm_ue(per, "fm_ue_change")).as_dict(),
        },
        "per_patient": [
            None
            if c is None
            else {
                "index": c.index,
                "patient": c.patient,
                "endpoint": c.endpoint,
                "baseline": c.baseline.fm_proxy,
                "post": c.post.fm_proxy,
                "baseline_nihss": c.baseline.nihss_motor_arm,
                "post_nihss": c.post.nihss_motor_arm,
                "fm_ue_baseline": c.fm_ue_baseline,
                "fm_ue_post": c.fm_ue_post,
                "fm_ue_change": c.fm_ue_change,
                "trajectory": c.rested_fm_proxy(),
                "active_repetitions": c.totals.counts.active_repetitions,
                "active_minutes": c.totals.active_minutes,
                "practice_blocks": c.totals.counts.practice_blocks,
                "rests": c.totals.counts.rests,
                "safety_stops": c.totals.counts.safety_stops,
                "diverged": c.totals.counts.diverged,
                "mean_fatigue": c.totals.mean_fatigue,
                "final_strength": list(c.totals.final_strength),
            }
            for c in per
        ],
        "curve": recovery_curve(per),
        "end_of_session": _end_curve(per),
        "dose": {
            "active_repetitions": spread(_total(per, lambda t: t.counts.active_repetitions)).as_dict(),
            "active_minutes": spread(_total(per, lambda t: t.active_minutes)).as_dict(),
            "practice_blocks": spread(_total(per, lambda t: t.counts.practice_blocks)).as_dict(),
            "rests": spread(_total(per, lambda t: t.counts.rests)).as_dict(),
        },
        "fatigue": {
            "mean": spread(_total(per, lambda t: t.mean_fatigue)).as_dict(),
            "max": spread(_total(per, lambda t: t.max_fatigue)).as_dict(),
        },
        "safety_stops": {"total": int(sum(stops)), "per_patient": spread(stops).as_dict()},
        "diverged": int(sum(c.totals.counts.diverged for c in per if c is not None)),
        "actions": {k: v / slots for k, v in sorted(controllers.items())} if slots else {},
    }


def _mcse(iv: Mapping[str, Any]) -> float | None:
    """Monte-Carlo SE of a mean over ``n`` virtual patients, ``sd / sqrt(n)`` (None below two)."""
    sd, n = iv.get("sd"), iv.get("n", 0)
    return None if sd is None or n < 2 else float(sd) / math.sqrt(n)


def _flow(
    config: TrialConfig, courses: Courses, outcomes: Sequence[TaskOutcome], comparisons: Sequence[Mapping[str, Any]]
) -> dict[str, Any]:
    """CONSORT-style flow: enrolled, allocated, completed, lost to simulation failures, analysed, per arm."""
    failed = {o.key for o in outcomes if o.status == "failed"}
    arms = {}
    for name, per in courses.items():
        done = sum(c is not None for c in per)
        lost = sum(course_key(name, j) in failed for j in range(len(per)))
        arms[name] = {
            "allocated": len(per),
            "completed": done,
            "lost_to_simulation_failure": lost,
            "not_run": len(per) - done - lost,
            "analysed": done,
            "diverged_blocks": int(sum(c.totals.counts.diverged for c in per if c is not None)),
        }
    return {
        "enrolled": config.cohort_size,
        "allocation": "every patient to every arm (paired design)",
        "arms": arms,
        "paired_analysed": {f"{c['a']} vs {c['b']}": c["n"] for c in comparisons},
        "lost": sorted(failed),
    }


def _flow_lines(report: Mapping[str, Any]) -> list[str]:
    flow = report["flow"]
    lines = [
        "",
        "## Flow (CONSORT)",
        "",
        f"Enrolled {flow['enrolled']} virtual patients; allocation: {flow['allocation']}.",
        "",
        "| arm | allocated | completed | lost to simulation failures | not run | analysed | endpoint MCSE |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, a in flow["arms"].items():
        se = report["policies"][name]["endpoint"].get("mcse")
        lines.append(
            f"| {name} | {a['allocated']} | {a['completed']} | {a['lost_to_simulation_failure']} | {a['not_run']} "
            f"| {a['analysed']} | {'n/a' if se is None else f'{se:.3f}'} |"
        )
    pairs = ", ".join(f"{k}: {n}" for k, n in flow["paired_analysed"].items())
    lines += ["", f"Pairs analysed (finished in both arms): {pairs}."]
    plan = report.get("analysis_plan")
    if plan:
        lines += [f"Analysis plan `{plan['file']}` (sha256 `{plan['sha256'][:16]}`), written {plan['written']}."]
    return lines


def _fmt(iv: Mapping[str, Any], digits: int = 2) -> str:
    m, (lo, hi) = iv.get("mean", iv.get("diff")), iv["ci"]
    if m is None:
        return "n/a"
    if lo is None:
        return f"{m:.{digits}f}"
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _fmt_spread(sp: Mapping[str, Any], digits: int = 0) -> str:
    """``median (min-max)`` of a :class:`~sims.trial.stats.Spread` dict; one value when all are equal."""
    med, (lo, hi) = sp["median"], sp["range"]
    if med is None:
        return "n/a"
    if lo == hi:
        return f"{med:.{digits}f}"
    return f"{med:.{digits}f} ({lo:.{digits}f}-{hi:.{digits}f})"


def _mcid_words(an: Mapping[str, Any], mcid_low: float) -> str:
    """Whether an ANCOVA difference reaches the MCID, in words a reader can act on."""
    if an["ci_beyond_mcid"]:
        return f"yes: the whole interval lies beyond {mcid_low:g} points"
    if an["reaches_mcid"]:
        return f"the estimate does ({mcid_low:g} points) but the interval does not exclude smaller differences"
    lo, hi = an["ci"]
    if lo is not None and -mcid_low < lo and hi < mcid_low:
        return f"no: the interval excludes a difference of {mcid_low:g} points either way"
    return f"no: the estimate is below {mcid_low:g} points (the interval does not rule the MCID out)"


def _summary(report: Mapping[str, Any]) -> str:
    cfg = report["config"]
    lines = [
        "# Virtual trial summary",
        "",
        ("" if not cfg.get("uncertainty") else f"{cfg['uncertainty']} physiology draws x ")
        + f"{cfg['patients']} patients x {len(cfg['policies'])} policies x {cfg['sessions']} sessions x "
        f"{cfg['blocks']} blocks of {cfg['block_duration']:g} s (seed {cfg['seed']}; each block stands for "
        f"{cfg['session_practice'] / cfg['blocks']:.0f} s of practice; {cfg['rest_between_blocks']:g} s supported "
        f"rest between blocks; sessions {cfg['hours_between_sessions']:g} h apart)"
        + ("." if cfg.get("arm", "arm_exo") == "arm_exo" else f", on the arm-exo model `{cfg['arm']}`."),
        "",
        f"Endpoint `{report['endpoint']}`: {report['endpoint_description']}. Endpoint intervals: two-sided "
        "Student-t 95 % over patients; differences are paired (same patients, same seeds). Dose, fatigue and rests "
        "are per-patient totals shown as median (min-max) over patients, never an interval below 0.",
        "",
        f"| policy | endpoint ({endpoint(report['endpoint']).quantity}) | n | active repetitions | active minutes "
        "| mean fatigue MF "
        "| safety stops | rests |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, p in report["policies"].items():
        lines.append(
            f"| {name} | {_fmt(p['endpoint'])} | {p['endpoint']['n']} "
            f"| {_fmt_spread(p['dose']['active_repetitions'])} | {_fmt_spread(p['dose']['active_minutes'], 1)} "
            f"| {_fmt_spread(p['fatigue']['mean'], 3)} | {p['safety_stops']['total']} "
            f"| {_fmt_spread(p['dose']['rests'], 1)} |"
        )
    lines += [
        "",
        "## Paired differences (a - b)",
        "",
        "| a | b | difference [95 % t CI] | bootstrap 95 % CI | p (paired t) | d_z | patients for 80 % power |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in report["comparisons"]:
        bl, bh = c["bootstrap_ci"]
        boot = "n/a" if bl is None else f"[{bl:.2f}, {bh:.2f}]"
        p = "n/a" if c["p_value"] is None else f"{c['p_value']:.3g}"
        dz = "n/a" if c["effect_size"] is None else f"{c['effect_size']:.2f}"
        n80 = c["n_for_80_power"] if c["n_for_80_power"] is not None else "> 100000 or none"
        lines.append(f"| {c['a']} | {c['b']} | {_fmt(c)} | {boot} | {p} | {dz} | {n80} |")
    fm = report["fm_ue"]
    lo, hi = fm["mcid"]
    lines += [
        "",
        "## Fugl-Meyer upper extremity (0-66, as rated)",
        "",
        f"{fm['description']}. Differences: {fm['analysis']}. Judged against the minimal clinically important "
        f"difference {lo:g}-{hi:g} points ({fm['mcid_source']}).",
        "",
        "| policy | baseline, median (min-max) | change [95 % t CI] | n |",
        "| --- | --- | --- | --- |",
    ]
    for name, p in report["policies"].items():
        f = p["fm_ue"]
        lines.append(f"| {name} | {_fmt_spread(f['baseline'])} | {_fmt(f['change'])} | {f['change']['n']} |")
    lines += [
        "",
        "| a | b | ANCOVA difference a - b [95 % CI] | p | reaches the MCID? |",
        "| --- | --- | --- | --- | --- |",
    ]
    for c in report["comparisons"]:
        an = c["fm_ue_ancova"]
        if "error" in an:
            lines.append(f"| {c['a']} | {c['b']} | n/a ({an['error']}) | n/a | n/a |")
            continue
        lines.append(f"| {c['a']} | {c['b']} | {_fmt(an)} | {an['p_value']:.3g} | {_mcid_words(an, lo)} |")
    lines += ["", "## Recovery curves (change from baseline at each rested probe)", ""]
    labels = report["assessments"]
    lines.append("| policy | " + " | ".join(labels) + " |")
    lines.append("| --- |" + " --- |" * len(labels))
    for name, p in report["policies"].items():
        lines.append(f"| {name} | " + " | ".join(_fmt(x) for x in p["curve"]) + " |")
    lines += ["", "## What each policy did (share of block slots)", ""]
    for name, p in report["policies"].items():
        acts = ", ".join(f"{k} {v:.0%}" for k, v in p["actions"].items()) or "no blocks"
        lines.append(f"- **{name}**: {acts}")
    lines += robust_summary(report)
    lines += _flow_lines(report)
    run = report["run"]
    lines += [
        "",
        f"Run: {run['courses_ok']} of {run['courses']} courses finished ({run['courses_run']} in this run), "
        f"{run['blocks_simulated']} blocks and {run['probes']} probes simulated, {run['cpu_seconds']:.0f} CPU s in "
        f"courses; wall time of this run {run['wall_seconds']:.0f} s.",
    ]
    if run["failed"]:
        lines.append("")
        lines.append("Failed courses: " + ", ".join(f"`{f['key']}` ({f['error']})" for f in run["failed"]))
    return "\n".join(lines) + "\n"


#: Abbreviations of controller names in the figures' labels.
_SHORT: Final = {"assist_as_needed": "AAN", "passive_tracking": "tracking"}


def short_labels(names: Sequence[str]) -> dict[str, str]:
    """A short, unique figure label for every policy name (a file path becomes its stem).

    ``fixed:assist_as_needed,active`` -> ``AAN/active``, ``sims/data/default_policy.json`` ->
    ``default_policy``, ``clinical:PATH`` -> ``clinical STEM``; the built-in names stay. A label two
    policies would share falls back to their full names.
    """
    out = {}
    for name in names:
        if name.startswith("fixed:") and "," in name:
            controller, strategy = name[len("fixed:") :].split(",", 1)
            out[name] = f"{_SHORT.get(controller, controller)}/{strategy}"
        elif name.startswith("clinical:"):
            out[name] = "clinical " + Path(name[len("clinical:") :]).stem
        elif "/" in name or "\\" in name or name.lower().endswith(".json"):
            out[name] = Path(name).stem
        else:
            out[name] = name
    counts = Counter(out.values())
    return {n: (lab if counts[lab] == 1 else n) for n, lab in out.items()}


#: Colour-blind-safe colours (Okabe-Ito, then Tol's muted) for policies; no yellow, which vanishes on white.
_POLICY_COLORS: Final = (
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#000000", "#E69F00", "#56B4E9", "#882255", "#117733", "#999933",
)  # fmt: skip
#: Colours of the patient presets (mild to severe).
_PRESET_COLORS: Final = ("#0072B2", "#E69F00", "#882255", "#009E73", "#CC79A7", "#555555")
_MARKERS: Final = "osD^vP*X"
_LINESTYLES: Final = ("-", "--", "-.", ":")


def policy_colors(names: Sequence[str]) -> dict[str, str]:
    """A distinct colour (``"#rrggbb"``) per policy, in order; the figures and the trial recording share them."""
    return {n: _POLICY_COLORS[i % len(_POLICY_COLORS)] for i, n in enumerate(names)}


def _preset_order(presets: set[str]) -> list[str]:
    rank = {"mild": 0, "moderate": 1, "severe": 2}
    return sorted(presets, key=lambda p: (rank.get(p, 3), p))


def _plots(out: Path, report: Mapping[str, Any], courses: Courses) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(report["policies"])
    color = policy_colors(names)
    label = short_labels(names)
    primary = endpoint(report["endpoint"])
    measure = primary.label
    labels = report["assessments"]
    x = np.arange(len(labels))
    tick_rot: dict[str, Any] = {"rotation": 30, "ha": "right"} if len(labels) > 5 else {}
    n_patients = report["config"]["patients"]
    written = []

    # 1. recovery curves: mean with 95 % CI as capped error bars, policies side by side at each probe
    fig, ax = plt.subplots(figsize=(8.5, 4.6), constrained_layout=True)
    width = min(0.6, 0.12 * len(names))
    for i, name in enumerate(names):
        curve = report["policies"][name]["curve"]
        if not curve:
            continue
        m = np.array([c["mean"] for c in curve], float)
        lo = np.array([np.nan if c["ci"][0] is None else c["ci"][0] for c in curve], float)
        hi = np.array([np.nan if c["ci"][1] is None else c["ci"][1] for c in curve], float)
        dx = (i - (len(names) - 1) / 2) * width / max(len(names) - 1, 1)
        style: dict[str, Any] = {"marker": _MARKERS[i % len(_MARKERS)], "ls": _LINESTYLES[i % len(_LINESTYLES)]}
        ax.errorbar(x + dx, m, yerr=[m - lo, hi - m], color=color[name], label=label[name], capsize=3, lw=1.4,
                    elinewidth=1, ms=5, **style)  # fmt: skip
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xticks(x, labels, **tick_rot)
    ax.set_xlabel("rested assessment (unassisted probe at the start of each session; post: after the course)")
    ax.set_ylabel("FM-proxy change from baseline (points)")
    ax.set_title(f"Recovery per policy (mean and 95 % t CI over n = {n_patients} patients)", fontsize=10)
    fig.legend(fontsize=8, loc="outside right upper", title="policy", title_fontsize=8)
    fig.savefig(out / "recovery_curves.png", dpi=150)
    plt.close(fig)
    written.append("recovery_curves.png")

    # 2. per-patient trajectories, one panel per policy, one legend for all
    cols = min(len(names), 3)
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.1 * rows + 0.6), sharey=True, squeeze=False,
                             constrained_layout=True)  # fmt: skip
    presets = _preset_order({c.preset for per in courses.values() for c in per if c})
    pcolor = {p: _PRESET_COLORS[i % len(_PRESET_COLORS)] for i, p in enumerate(presets)}
    for ax, name in zip(axes.ravel(), names, strict=False):
        for c in courses[name]:
            if c is None:
                continue
            fm = np.asarray(c.rested_fm_proxy()) - c.baseline.fm_proxy
            ax.plot(x, fm, "-", color=pcolor[c.preset], lw=1.1, alpha=0.85)
        ax.axhline(0, color="0.5", lw=0.6)
        ax.set_title(label[name], fontsize=9)
        ax.set_xticks(x, labels, fontsize=8, **tick_rot)
    for ax in axes[:, 0]:
        ax.set_ylabel("FM-proxy change (points)")
    for ax in axes.ravel()[len(names) :]:
        fig.delaxes(ax)
    handles = [plt.Line2D([], [], color=pcolor[p], lw=2, label=p) for p in presets]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(presets), fontsize=9, title="patient preset",
               title_fontsize=9)  # fmt: skip
    fig.suptitle("Per-patient trajectories: FM-proxy change from baseline at the rested probes", fontsize=10)
    fig.savefig(out / "trajectories.png", dpi=150)
    plt.close(fig)
    written.append("trajectories.png")

    # 3. gain against dose: hollow markers, largest first, so coinciding points stay visible
    fig, ax = plt.subplots(figsize=(8.5, 4.6), constrained_layout=True)
    for i, name in enumerate(names):
        pts = [(c.totals.counts.active_repetitions, c.endpoint) for c in courses[name] if c is not None]
        if pts:
            d, g = np.array(pts).T
            size = 110 - 80 * i / max(len(names) - 1, 1)
            ax.scatter(d, g, s=size, facecolors="none", edgecolors=color[name], linewidths=1.4, label=label[name],
                       marker=_MARKERS[i % len(_MARKERS)], zorder=2 + i)  # fmt: skip
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("active repetitions over the course (dose)")
    ax.set_ylabel(f"{measure} {primary.what}, baseline to post ({primary.unit})")
    ax.set_title("Gain against dose (one point per patient and policy)", fontsize=10)
    fig.legend(fontsize=8, loc="outside right upper", title="policy", title_fontsize=8)
    fig.savefig(out / "gain_vs_dose.png", dpi=150)
    plt.close(fig)
    written.append("gain_vs_dose.png")

    # 4. paired differences (forest plot), largest difference on top, "favours" cue under the axis
    comps = sorted((c for c in report["comparisons"] if c["diff"] is not None), key=lambda c: c["diff"])
    if comps:
        fig, ax = plt.subplots(figsize=(7.5, 0.32 * len(comps) + 1.7), constrained_layout=True)
        y = np.arange(len(comps))
        for yi, c in zip(y, comps, strict=True):
            lo, hi = c["ci"]
            if lo is not None:
                ax.plot([lo, hi], [yi, yi], color="k", lw=1.5, solid_capstyle="butt")
            ax.plot([c["diff"]], [yi], "o", color="k", ms=4)
        ax.axvline(0, color="0.5", lw=0.8)
        ax.set_yticks(y, [f"{label[c['a']]}  vs  {label[c['b']]}" for c in comps], fontsize=8)
        ax.set_ylim(-0.7, len(comps) - 0.3)
        lim = max(abs(v) for c in comps for v in (c["diff"], *(b for b in c["ci"] if b is not None)))
        ax.set_xlim(-1.1 * lim, 1.1 * lim)
        ax.set_xlabel(f"endpoint difference, first minus second ({primary.quantity}; 95 % t CI)")
        ax.annotate("\u2190 favours the second", (0.49, 1.0), xycoords="axes fraction", xytext=(0, 4),
                    textcoords="offset points", ha="right", va="bottom", fontsize=8, color="0.3")  # fmt: skip
        ax.annotate("favours the first \u2192", (0.51, 1.0), xycoords="axes fraction", xytext=(0, 4),
                    textcoords="offset points", ha="left", va="bottom", fontsize=8, color="0.3")  # fmt: skip
        ax.set_title(f"Paired comparisons (n = {n_patients} patients; higher endpoint is better)", fontsize=10,
                     pad=16)  # fmt: skip
        fig.savefig(out / "comparisons.png", dpi=150)
        plt.close(fig)
        written.append("comparisons.png")
    return written


def write_report(
    out: Path,
    config: TrialConfig,
    courses: Courses,
    outcomes: Sequence[TaskOutcome],
    *,
    wall_seconds: float,
    plots: bool = True,
    courses_run: int = 0,
    plan: Mapping[str, Any] | None = None,
    plan_written: str = "before the first course",
) -> dict[str, Any]:
    """Write ``trial.json``, ``summary.md`` and (``plots``) the PNG figures to ``out``; return the report.

    ``plan`` is the analysis plan written before the first course (:mod:`sims.trial.plan`): copied
    into ``trial.json`` with its digest and ``plan_written``, when it was written.
    """
    primary = endpoint(config.endpoint)
    names = list(config.policies)
    describe = {}
    for name in names:
        done = [c for c in courses[name] if c is not None]
        describe[name] = done[0].describe if done else None
    policies = {name: _policy_report(name, courses[name], describe[name]) for name in names}
    comparisons = []
    mcid = fm_ue_mcid(chronic=True)
    for i, (a, b) in enumerate(itertools.combinations(names, 2)):
        ea = [None if c is None else c.endpoint for c in courses[a]]
        eb = [None if c is None else c.endpoint for c in courses[b]]
        row = paired_difference(a, ea, b, eb, seed=config.seed + i).as_dict()
        try:
            row["fm_ue_ancova"] = ancova(
                _fm_ue(courses[a], "fm_ue_baseline"),
                _fm_ue(courses[a], "fm_ue_post"),
                _fm_ue(courses[b], "fm_ue_baseline"),
                _fm_ue(courses[b], "fm_ue_post"),
                a=a,
                b=b,
                mcid=mcid,
            ).as_dict()
        except AncovaError as exc:  # too few finished courses in an arm: said, not guessed
            row["fm_ue_ancova"] = {"error": str(exc)}
        comparisons.append(row)
    robust = robust_section(config, courses) if config.uncertainty else None
    for row, rob in zip(
        comparisons, robust["comparisons"] if robust else [], strict=False
    ):  # the headline numbers on the comparison itself
        overall = rob["overall"]
        for key in ("p_better", "p_mcid", "p_mcid_b", "sign_flips", "mcid"):
            row[key] = overall.get(key)
        row["robust_diff"], row["robust_ci"] = overall.get("diff"), overall.get("ci", [None, None])
    done = [c for per in courses.values() for c in per if c is not None]
    failed = [{"key": o.key, "error": o.error} for o in outcomes if o.status == "failed"]
    report: dict[str, Any] = {
        "endpoint": primary.name,
        "endpoint_description": primary.description,
        "config": config.as_dict(),
        "assessments": assessment_labels(config.sessions),
        "statistics": {
            "interval": "two-sided Student-t, 95 %, over patients (scipy.stats.t)",
            "comparison": "paired differences a - b per patient (same patients, same seeds); t interval, "
            "percentile bootstrap interval (9999 resamples), paired t-test",
            "sample_size": "patients for a two-sided paired t-test at alpha 0.05 to reach 80 % power against the "
            "observed mean difference and SD (exact noncentral t)",
        },
        "fm_ue": {
            "description": "Fugl-Meyer upper extremity (0-66) as a rater records it at the baseline and post-course "
            "probes (low_layer.outcomes.fugl_meyer; rater error with the card's SEM); change = post - baseline",
            "analysis": "ANCOVA of the change on arm and centred baseline (statsmodels OLS), t interval "
            "(sims.trial.ancova); each arm's patients taken as an independent group, as in a parallel-group trial",
            "mcid": list(mcid),
            "mcid_source": "chronic stroke; Page, Fulk & Boyne 2012, Phys Ther 92:791",
        },
        "policies": policies,
        "comparisons": comparisons,
        "sample_size": {
            "alpha": 0.05,
            "power": 0.8,
            "per_comparison": {f"{c['a']} vs {c['b']}": c["n_for_80_power"] for c in comparisons},
        },
        "run": {
            "courses": len(outcomes),
            "courses_ok": len(done),
            "courses_run": courses_run,
            "failed": failed,
            "wall_seconds": wall_seconds,
            "cpu_seconds": float(sum(c.cpu_seconds for c in done)),
            "blocks_simulated": int(sum(c.totals.counts.practice_blocks + c.totals.counts.diverged for c in done)),
            "probes": int(sum(2 * len(c.sessions) + 1 for c in done)),
            "timing": {
                k: float(sum(c.timing[k] for c in done))
                for k in ("blocks", "rests", "probes", "dose", "recovery", "abstraction")
            },
        },
    }
    report["flow"] = _flow(config, courses, outcomes, comparisons)
    for p in policies.values():  # Monte-Carlo SE of every mean over virtual patients (ADEMP)
        p["endpoint"]["mcse"] = _mcse(p["endpoint"])
    for row in comparisons:
        row["mcse"] = _mcse(row)
    if plan is not None:
        report["analysis_plan"] = {
            "file": PLAN_FILE,
            "sha256": plan_digest(dict(plan)),
            "written": plan_written,
            "plan": dict(plan),
        }
    if robust is not None:
        report["robust"] = {
            "draws": config.uncertainty,
            "method": "per draw, the posterior of the population mean difference a - b under the reference "
            "prior (Student-t on its patients); over draws, their equal-weight mixture: p_better = P(> 0), "
            "p_mcid = P(> MCID), p_mcid_b = P(< -MCID), the mixture's mean and central 95 % interval; "
            f"sign_flips when at least {SIGN_FLIP_SHARE:.0%} of the draws' means have the minority sign; Monte-Carlo "
            "standard errors over draws (sims.trial.robust)",
            **robust,
        }
    report["figures"] = _plots(out, report, courses) if plots and done else []
    atomic_write_json(out / "trial.json", json.loads(json.dumps(report)))
    atomic_write_text(out / "summary.md", _summary(report))
    return report
