"""The trial's figures and summary read as a paper would print them (no simulation: synthetic courses)."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from course_values import course as made_up_course
from figure_checks import assert_legible, saved_figures  # noqa: F401  (the fixture "saved")
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure

from sims.runtime.store import TaskOutcome
from sims.trial.config import TrialConfig
from sims.trial.policies import policy_key
from sims.trial.recording import _rgba, write_trial_recording
from sims.trial.report import policy_colors, short_labels, write_report
from sims.trial.results import CourseResult
from sims.trial.stats import spread

POLICIES = ("heuristic", "fixed:assist_as_needed,active", "none", "sims/data/default_policy.json")
PRESETS = ("mild", "moderate", "severe")
#: FM-UE points the second policy gains over every other one (well past the chronic MCID, 4.25).
FM_UE_GAIN = 10


def _course(k: int, policy: int, sessions: int, blocks: int, rng: np.random.Generator) -> CourseResult:
    """A course with the numbers the report reads; ``none`` practises nothing."""
    base = 40.0 + 5 * k
    gain = (0.0 if POLICIES[policy] == "none" else 0.3 * policy + 0.2) + 0.2 * rng.standard_normal()
    fms = [base + gain * s / sessions for s in range(sessions + 1)]
    reps = 0.0 if POLICIES[policy] == "none" else float(rng.choice([0.0, 0.0, 4000.0]) + 10 * k)
    fm_base = 30 + 2 * k
    fm_post = fm_base + (FM_UE_GAIN if policy == 1 else 0) + int(rng.integers(-1, 2))
    return made_up_course(index=k, patient=f"{PRESETS[k % 3]}#{k}", policy=POLICIES[policy], rested=fms,
                          session_ends=[fms[0] + 0.1] * sessions, fm_ue=(fm_base, fm_post),
                          blocks_per_session=blocks, repetitions=reps, rests=int(k == 0),
                          fatigue=(0.01 * (reps > 0), 0.02 * (reps > 0)))  # fmt: skip


@pytest.fixture
def trial(tmp_path, saved):
    cfg = TrialConfig(patients=6, sessions=3, blocks=2, block_duration=2.0, policies=POLICIES)
    rng = np.random.default_rng(5)
    courses = {n: [_course(k, i, 3, 2, rng) for k in range(6)] for i, n in enumerate(POLICIES)}
    outcomes = [TaskOutcome(key=f"{n}/{k}", status="ok", attempts=1) for n in POLICIES for k in range(6)]
    report = write_report(tmp_path, cfg, courses, outcomes, wall_seconds=1.0)
    return tmp_path, report, saved, cfg, courses


def test_short_labels():
    got = short_labels(["heuristic", "fixed:assist_as_needed,active", "sims/data/default_policy.json",
                        "clinical:sims/data/clinical_policy.json", "a/x.json", "b/x.json"])  # fmt: skip
    assert got["heuristic"] == "heuristic"
    assert got["fixed:assist_as_needed,active"] == "AAN/active"
    assert got["sims/data/default_policy.json"] == "default_policy"
    assert got["clinical:sims/data/clinical_policy.json"] == "clinical clinical_policy"
    assert got["a/x.json"] == "a/x.json" and got["b/x.json"] == "b/x.json"  # a shared stem keeps the full names


def test_spread_of_counts_stays_within_the_values():
    sp = spread([0, 0, 0, 5000, None]).as_dict()
    assert sp["range"] == [0.0, 5000.0] and sp["median"] == 0.0 and sp["n"] == 4
    assert sp["quartiles"][0] >= 0 and sp["mean"] == 1250.0
    assert spread([]).as_dict()["median"] is None


def test_summary_shows_counts_as_ranges_never_below_zero(trial):
    out, report, *_ = trial
    table = (out / "summary.md").read_text().split("## Paired differences")[0]
    rows = [ln for ln in table.splitlines() if ln.startswith("| ") and ln[2:].split(" ")[0] in POLICIES]
    assert len(rows) == len(POLICIES)
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        dose = " ".join(cells[3:])  # repetitions, minutes, fatigue, stops, rests
        assert "[" not in dose, f"a t interval on a count: {row}"
        assert not re.search(r"\(-|--", dose), f"a negative bound: {row}"
    reps = report["policies"]["heuristic"]["dose"]["active_repetitions"]
    assert reps["range"][0] >= 0 and "ci" not in reps


def _colors_of(ax) -> list[tuple[float, float, float]]:
    return [to_rgb(ln.get_color()) for ln in ax.lines]


def _is_yellow(rgb: tuple[float, float, float]) -> bool:
    r, g, b = rgb
    return r > 0.8 and g > 0.8 and b < 0.4


def _outside_axes(fig: Figure, legend) -> bool:
    renderer = fig._test_renderer
    box = legend.get_window_extent(renderer)
    return not any(box.overlaps(ax.get_window_extent(renderer)) for ax in fig.axes if ax.get_visible())


def test_recovery_curves_have_an_x_label_and_separate_intervals(trial):
    _, _, figs, *_ = trial
    fig = figs["recovery_curves.png"]
    ax = fig.axes[0]
    assert ax.get_xlabel()
    assert not ax.collections or all(c.get_alpha() is None or c.get_alpha() > 0.5 for c in ax.collections)
    caps = {round(float(np.asarray(seg)[0, 0]), 3) for c in ax.collections for seg in c.get_segments()}
    assert len(caps) == len(POLICIES) * 4  # every policy's interval at its own x at each of the 4 probes
    assert fig.legends and _outside_axes(fig, fig.legends[0])
    assert_legible(fig, "recovery_curves.png")


def test_trajectories_share_one_legend_no_yellow_readable_ticks(trial):
    _, report, figs, *_ = trial
    fig = figs["trajectories.png"]
    assert len(fig.legends) == 1 and not any(ax.get_legend() for ax in fig.axes)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == list(PRESETS)
    for ax in fig.axes:
        assert not any(_is_yellow(c) for c in _colors_of(ax))
        if ax.get_visible():
            assert [t.get_text() for t in ax.get_xticklabels()] == report["assessments"]
    assert_legible(fig, "trajectories.png")


def test_gain_vs_dose_legend_off_the_data_markers_hollow(trial):
    _, _, figs, *_ = trial
    fig = figs["gain_vs_dose.png"]
    assert fig.legends and _outside_axes(fig, fig.legends[0])
    sizes = []
    for coll in fig.axes[0].collections:
        assert len(coll.get_facecolors()) == 0 or coll.get_facecolors()[:, 3].max() == 0, "filled markers hide others"
        sizes.append(coll.get_sizes()[0])
    assert sizes == sorted(sizes, reverse=True)  # drawn largest first: a later, smaller marker sits inside
    assert_legible(fig, "gain_vs_dose.png")


def test_comparisons_short_labels_ordered_with_a_favours_cue(trial):
    _, report, figs, *_ = trial
    fig = figs["comparisons.png"]
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert not any("/" in lab.replace("AAN/active", "") or ".json" in lab for lab in labels)
    assert "default_policy  vs  none" in labels or "none  vs  default_policy" in labels
    diffs = [ln.get_xdata()[0] for ln in ax.lines if len(ln.get_xdata()) == 1 and ln.get_marker() == "o"]
    assert diffs == sorted(diffs) and len(diffs) == len(report["comparisons"])  # bottom to top: rising
    texts = " ".join(t.get_text() for t in ax.texts)
    assert "favours the first" in texts and "favours the second" in texts
    lo, hi = ax.get_xlim()
    assert lo == pytest.approx(-hi)  # zero in the middle, under the cue's split
    assert_legible(fig, "comparisons.png")


def test_figures_are_written(trial):
    out, report, *_ = trial
    assert report["figures"] == ["recovery_curves.png", "trajectories.png", "gain_vs_dose.png", "comparisons.png"]
    for name in report["figures"]:
        assert Path(out, name).stat().st_size > 10_000


def test_trial_recording_colours_each_policy_and_dims_its_interval(trial):
    from rerun.chunk import RrdReader

    out, report, _, cfg, courses = trial
    path = write_trial_recording(out / "trial.rrd", cfg, courses, report)
    table = RrdReader(path).stream().collect().reader(index=None).to_pandas()

    def colours(entity: str) -> list[list[int]]:  # packed 0xRRGGBBAA -> [r, g, b, a] per line
        packed = [int(c) for c in np.asarray(table[f"{entity}:SeriesLines:colors"].iloc[0]).ravel()]
        return [[(c >> shift) & 0xFF for shift in (24, 16, 8, 0)] for c in packed]

    def widths(entity: str) -> np.ndarray:
        return np.asarray(table[f"{entity}:SeriesLines:widths"].iloc[0], float).ravel()

    palette = policy_colors(POLICIES)
    means = {n: colours(f"/trial/{policy_key(n)}/mean")[0] for n in POLICIES}
    assert len({tuple(c) for c in means.values()}) == len(POLICIES), "two policies share a colour"
    assert all(c == _rgba(palette[n]) for n, c in means.items())
    for n in POLICIES:
        lo, hi = colours(f"/trial/{policy_key(n)}/ci")
        assert lo == hi and lo != means[n]
        assert all(d >= m for d, m in zip(lo[:3], means[n][:3], strict=True))  # the mean's colour, lighter
        assert widths(f"/trial/{policy_key(n)}/ci").max() < widths(f"/trial/{policy_key(n)}/mean").min()
    text = str(np.asarray(table["/meta:TextDocument:text"].iloc[0])[0])
    assert "## Paired comparisons" in text and "```" not in text


def test_fm_ue_differences_by_ancova_are_judged_against_the_mcid(trial):
    out, report, *_ = trial
    assert report["fm_ue"]["mcid"] == [4.25, 7.25]
    rows = {(c["a"], c["b"]): c["fm_ue_ancova"] for c in report["comparisons"]}
    big = rows[("heuristic", "fixed:assist_as_needed,active")]
    assert big["diff"] == pytest.approx(-FM_UE_GAIN, abs=1.5)
    assert big["reaches_mcid"] and big["ci_beyond_mcid"]
    small = rows[("heuristic", "none")]
    assert abs(small["diff"]) < 1.5 and not small["reaches_mcid"]
    text = (out / "summary.md").read_text()
    assert "## Fugl-Meyer upper extremity (0-66, as rated)" in text
    assert (
        "| heuristic | fixed:assist_as_needed,active |" in text and "yes: the whole interval lies beyond 4.25" in text
    )
    assert "| heuristic | none |" in text and "no:" in text
