"""Robust trials: p_better, p_mcid and sign_flips on cases whose answer is known, then ``--uncertainty`` end to end."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from course_values import course as made_up_course
from scipy import stats

from low_layer.patient.recovery.population import physiology_draw
from sims.cli.main import main
from sims.trial.config import TrialConfig, TrialError
from sims.trial.results import CourseResult
from sims.trial.robust import RobustError, conclusion_words, robust_comparison
from sims.trial.robust_report import phase, recommendations, robust_comparisons
from sims.trial.runner import run_trial, trial_patient

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore:.*(multi-threaded|fork).*:DeprecationWarning"),
]


def test_point_posteriors_make_the_share_of_draws() -> None:
    # every patient of a draw differs by the same amount: each draw's mean is known exactly, so the
    # probabilities are shares of the draws and the interval's ends are draw means
    diffs = [[1.0, 1.0], [1.0, 1.0, 1.0], [-1.0, -1.0], [2.0, 2.0]]
    rc = robust_comparison("a", "b", diffs, mcid=1.5)
    assert rc.p_better == pytest.approx(0.75)
    assert rc.p_mcid == pytest.approx(0.25)  # only the draw at +2 exceeds 1.5
    assert rc.p_mcid_b == 0.0
    assert rc.diff == pytest.approx(0.75)
    assert rc.ci[0] == pytest.approx(-1.0, abs=1e-8) and rc.ci[1] == pytest.approx(2.0, abs=1e-8)
    assert rc.sign_flips and (rc.draws_favouring_a, rc.draws_favouring_b) == (3, 1)
    assert rc.patients == 9 and rc.draws == 4
    assert robust_comparison("a", "b", diffs, mcid=0.5).p_mcid_b == pytest.approx(0.25)


def test_a_tie_counts_one_half() -> None:
    rc = robust_comparison("a", "b", [[0.0, 0.0], [0.0, 0.0, 0.0]], mcid=4.25)
    assert rc.p_better == 0.5 and rc.p_mcid == 0.0 and rc.p_mcid_b == 0.0
    assert not rc.sign_flips  # no draw leans either way


def test_symmetric_draws_give_one_half() -> None:
    rc = robust_comparison("a", "b", [[-1.0, 1.0, -2.0, 2.0], [-3.0, 3.0, 0.5, -0.5]], mcid=1.0)
    assert rc.p_better == pytest.approx(0.5, abs=1e-12)
    assert rc.p_mcid == pytest.approx(rc.p_mcid_b, abs=1e-12)
    assert rc.ci[0] == pytest.approx(-rc.ci[1], abs=1e-8)


def test_each_draw_is_the_one_sided_t_test() -> None:
    # Under the reference prior, P(mu > c | x) is the p-value of the one-sided t-test of "mean >= c"
    # against "mean < c" (scipy's ttest_1samp, alternative="less"): an independent oracle per draw.
    rng = np.random.default_rng(7)
    draws = [rng.normal(0.8, 2.0, 6), rng.normal(-0.2, 1.0, 9), rng.normal(1.5, 3.0, 4)]
    rc = robust_comparison("a", "b", [list(d) for d in draws], mcid=1.0)
    want = np.mean([stats.ttest_1samp(d, 0.0, alternative="less").pvalue for d in draws])
    want_mcid = np.mean([stats.ttest_1samp(d, 1.0, alternative="less").pvalue for d in draws])
    want_b = np.mean([stats.ttest_1samp(d, -1.0, alternative="greater").pvalue for d in draws])
    assert rc.p_better == pytest.approx(want, rel=1e-10)
    assert rc.p_mcid == pytest.approx(want_mcid, rel=1e-10)
    assert rc.p_mcid_b == pytest.approx(want_b, rel=1e-10)
    assert rc.diff == pytest.approx(np.mean([d.mean() for d in draws]))
    assert rc.mcse["diff"] == pytest.approx(np.std([d.mean() for d in draws], ddof=1) / math.sqrt(3))


def test_the_interval_is_the_mixture_of_both_uncertainties() -> None:
    # Monte-Carlo oracle: sample the mixture (a draw at random, then its t posterior) and compare quantiles.
    rng = np.random.default_rng(11)
    draws = [rng.normal(m, 1.0, 8) for m in (-1.0, 0.5, 2.0, 3.0)]
    rc = robust_comparison("a", "b", [list(d) for d in draws], mcid=2.0)
    n = 400_000
    pick = rng.integers(0, len(draws), n)
    means = np.array([d.mean() for d in draws])[pick]
    ses = np.array([d.std(ddof=1) / math.sqrt(len(d)) for d in draws])[pick]
    sample = means + ses * rng.standard_t(7, n)
    lo, hi = np.quantile(sample, [0.025, 0.975])
    assert rc.ci[0] == pytest.approx(lo, abs=0.03) and rc.ci[1] == pytest.approx(hi, abs=0.03)
    assert rc.p_better == pytest.approx(np.mean(sample > 0), abs=0.005)
    assert rc.p_mcid == pytest.approx(np.mean(sample > 2.0), abs=0.005)
    # wider than the pooled t interval that treats every patient as from one population
    pooled = np.concatenate(draws)
    t_half = stats.t.ppf(0.975, len(pooled) - 1) * pooled.std(ddof=1) / math.sqrt(len(pooled))
    assert rc.ci[1] - rc.ci[0] > 2 * t_half


@pytest.mark.parametrize(("k", "against", "flips"), [(10, 1, True), (20, 1, False), (20, 2, True), (5, 0, False)])
def test_the_sign_flip_rule(k: int, against: int, flips: bool) -> None:
    diffs = [[-1.0, -1.0]] * against + [[1.0, 1.0]] * (k - against)
    assert robust_comparison("a", "b", diffs, mcid=4.0).sign_flips is flips


def test_unfinished_patients_and_draws_are_left_out() -> None:
    rc = robust_comparison("a", "b", [[1.0, None, 1.0], [None, 2.0], [3.0, 3.0]], mcid=1.0)
    assert rc.draws == 2 and rc.patients == 4 and rc.per_draw == [1.0, 3.0]


@pytest.mark.parametrize(
    ("diffs", "mcid", "message"),
    [
        ([[1.0, float("nan")], [1.0, 2.0]], 1.0, "draw 0, patient 1: expected a finite number"),
        ([[1.0, 2.0], [1.0]], 1.0, "1 draw(s) with at least two finished patients"),
        ([[1.0, 2.0], [1.0, 3.0]], 0.0, "mcid: expected a positive finite number"),
        ([[1.0, 2.0], [1.0, 3.0]], float("inf"), "mcid: expected a positive finite number"),
    ],
)
def test_bad_differences_are_refused(diffs: Any, mcid: float, message: str) -> None:
    with pytest.raises(RobustError, match=message.replace("(", r"\(").replace(")", r"\)")):
        robust_comparison("a", "b", diffs, mcid=mcid)


def test_conclusions_in_words() -> None:
    sure = robust_comparison("AAN", "transparent", [[2.0, 2.0], [3.0, 3.0]], mcid=2.5)
    assert conclusion_words(sure).startswith("AAN is better than transparent with probability 1.00; by at least")
    assert "with probability 0.50" in conclusion_words(sure) and "2 of 2 draws agree" in conclusion_words(sure)
    reverse = robust_comparison("AAN", "transparent", [[-2.0, -2.0], [-3.0, -3.0]], mcid=2.5)
    assert conclusion_words(reverse).startswith("transparent is better than AAN with probability 1.00")
    unsure = robust_comparison("AAN", "transparent", [[1.0, 1.0], [-1.0, -1.0], [1.0, 1.0]], mcid=2.5)
    assert conclusion_words(unsure).startswith("no conclusion: AAN is better with probability 0.67 only")
    assert "the sign changes across physiology draws (1 of 3 draws favour the other policy)" in conclusion_words(unsure)


def test_phases_after_stroke() -> None:
    assert [phase(d) for d in (2, 7, 89.9, 90, 179, 180, 4000)] == [
        "acute", "early subacute", "early subacute", "late subacute", "late subacute", "chronic", "chronic",
    ]  # fmt: skip


def test_the_config_takes_two_draws_or_none() -> None:
    assert TrialConfig().cohort_size == TrialConfig().patients and "uncertainty" not in TrialConfig().as_dict()
    cfg = TrialConfig(patients=5, uncertainty=3)
    assert cfg.cohort_size == 15 and cfg.draws == 3 and cfg.as_dict()["uncertainty"] == 3
    for bad in (1, -2, 1001, 2.5, True, "3"):
        with pytest.raises(TrialError, match="--uncertainty: expected an integer >= 2 up to 1000"):
            TrialConfig(uncertainty=bad)


def test_each_draw_has_its_own_population_and_new_patients() -> None:
    cfg = TrialConfig(patients=3, uncertainty=2, seed=5)
    first = [trial_patient(cfg, k)[1] for k in range(3)]
    second = [trial_patient(cfg, k)[1] for k in range(3, 6)]
    assert physiology_draw(cfg.cohort_seed, 0) != physiology_draw(cfg.cohort_seed, 1)
    assert all(a.session_gain != b.session_gain for a, b in zip(first, second, strict=True))
    assert trial_patient(cfg, 4)[1] == trial_patient(TrialConfig(patients=3, uncertainty=5, seed=5), 4)[1]
    assert trial_patient(cfg, 4)[0].name != trial_patient(cfg, 1)[0].name  # new bodies too (keyed by the index)


def _robust_config(**kw: Any) -> TrialConfig:
    base: dict[str, Any] = dict(patients=2, sessions=1, blocks=1, block_duration=2.0, rest_between_blocks=0.0,
                                policies=("fixed:assist_as_needed,active", "fixed:transparent,active"),
                                uncertainty=3, seed=4)  # fmt: skip
    return TrialConfig(**(base | kw))


def _stable(report: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in report.items() if k not in ("run", "figures")}


def test_a_robust_trial_reports_and_resumes_identically(tmp_path) -> None:  # noqa: ANN001
    cfg = _robust_config()
    first = run_trial(cfg, tmp_path / "t", progress=False, record=False, plots=False)
    assert not first.failed and len(first.outcomes) == 12  # 3 draws x 2 patients x 2 policies
    (cmp,) = first.report["comparisons"]
    for key in ("p_better", "p_mcid", "p_mcid_b"):
        assert 0.0 <= cmp[key] <= 1.0
    assert isinstance(cmp["sign_flips"], bool) and cmp["mcid"] == 4.25  # a chronic cohort
    lo, hi = cmp["robust_ci"]
    assert lo <= cmp["robust_diff"] <= hi
    (rob,) = first.report["robust"]["comparisons"]
    assert rob["overall"]["draws"] == 3 and set(rob["subgroups"]) == {"severity", "time since stroke"}
    summary = (tmp_path / "t" / "summary.md").read_text()
    assert "## Robust conclusions over 3 physiology draws" in summary and "| all patients |" in summary
    # a course lost, then resumed: the same report
    (tmp_path / "t" / "results" / "course" / "fixed-transparent-active" / "0004.json").unlink()
    again = run_trial(cfg, tmp_path / "t", resume=True, progress=False, record=False, plots=False)
    assert sum(o.status == "ok" for o in again.outcomes) == 1
    saved = json.loads((tmp_path / "t" / "trial.json").read_text())
    assert _stable(saved) == _stable(json.loads(json.dumps(first.report)))
    with pytest.raises(TrialError, match="config"):
        run_trial(_robust_config(uncertainty=4), tmp_path / "t", resume=True, progress=False, record=False)


def test_the_command_refuses_a_bad_uncertainty_before_any_work(tmp_path, capsys) -> None:  # noqa: ANN001
    out = tmp_path / "u"
    code = main(["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--policies", "none",
                 "--out", str(out), "--uncertainty", "1"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "--uncertainty: expected an integer >= 2 up to 1000, got 1" in err and not out.exists()
    assert len(err.strip().splitlines()) <= 3  # argparse's usage line and the message, no traceback


def _course(j: int, preset: str, days: float, endpoint: float) -> CourseResult:
    return made_up_course(index=j, patient=f"{preset}#{j}", days=days, endpoint=endpoint)


def test_recommendations_on_a_constructed_cohort() -> None:
    # 2 draws x 4 patients: mild chronic patients gain 10 points more under "a"; severe subacute ones
    # 1 point more under "b" in one draw and 1 point less in the other: "a" is recommended for the mild
    # beyond the MCID; for the severe no policy beats the other by it, and the draws disagree.
    cfg = TrialConfig(patients=4, uncertainty=2, policies=("a", "b"))
    cells = [("mild", 400.0), ("mild", 500.0), ("severe", 30.0), ("severe", 40.0)] * 2
    a, b = [], []
    for j, (preset, days) in enumerate(cells):
        base = float(j)
        a.append(_course(j, preset, days, base + (10.0 if preset == "mild" else (-1.0 if j < 4 else 1.0))))
        b.append(_course(j, preset, days, base))
    recs = recommendations(cfg, {"a": a, "b": b})
    by_cell = {(r["severity"], r["time since stroke"]): r for r in recs}
    mild = by_cell[("mild", "chronic")]
    assert mild["best"] == "a" and mild["next"] == "b" and mild["patients"] == 4
    assert mild["comparison"]["p_better"] == 1.0 and mild["comparison"]["p_mcid"] == 1.0
    assert mild["comparison"]["mcid"] == 4.25 and mild["means"]["a"] - mild["means"]["b"] == pytest.approx(10.0)
    severe = by_cell[("severe", "early subacute")]
    assert severe["comparison"]["mcid"] == 9.0  # the subacute MCID
    assert severe["comparison"]["p_better"] == 0.5 and severe["comparison"]["sign_flips"]
    (cmp,) = robust_comparisons(cfg, {"a": a, "b": b})
    assert set(cmp["subgroups"]["time since stroke"]) == {"early subacute", "chronic"}
    assert cmp["overall"]["mcid"] == 9.0  # a mixed group takes the largest MCID of its phases


def test_the_answer_command_reads_robust_trials(tmp_path, capsys) -> None:  # noqa: ANN001
    cfg = TrialConfig(patients=4, uncertainty=2, policies=("a", "b"))
    cells = [("mild", 400.0)] * 8
    a = [_course(j, p, d, 10.0 + j) for j, (p, d) in enumerate(cells)]
    b = [_course(j, p, d, float(j)) for j, (p, d) in enumerate(cells)]
    robust = {"draws": 2, "recommendations": recommendations(cfg, {"a": a, "b": b})}
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "trial.json").write_text(json.dumps({"robust": robust}))
    sens = {
        "method": "morris",
        "parameters": {"recovery.session_gain": {"mu_star": 0.5}, "recovery.x": {"mu_star": 0.1}},
    }
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "sensitivity.json").write_text(json.dumps(sens))
    out = tmp_path / "answer.md"
    assert (
        main(["answer", str(tmp_path / "t"), "--sensitivity", str(tmp_path / "s"), "--top", "1", "--out", str(out)])
        == 0
    )
    text = out.read_text()
    assert "| mild | chronic | a | b | 1.00 | 1.00 (MCID 4.25) | 8 (2) |" in text
    assert "session_gain (mu_star 0.5)" in text and "recovery.x" not in text and "`camdp answer " in text
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "trial.json").write_text(json.dumps({"comparisons": []}))
    assert main(["answer", str(tmp_path / "plain")]) == 2
    assert "is not a robust trial (run camdp trial with --uncertainty K)" in capsys.readouterr().err
