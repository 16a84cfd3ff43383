"""Sensitivity analysis: the indices against closed forms (Ishigami, a linear function), the physiology
draw (reproducible, patients nested, the population rule, common random numbers), the study on a
stand-in model (exact Morris effects, resume after an interruption gives the same output), and a tiny
real ``camdp sensitivity`` end to end (JSON, plot, ``--resume`` identical, bad options refused)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from low_layer.patient.recovery.card import CardError, load_card
from low_layer.patient.recovery.params import RecoveryParams, population_patient, sample_recovery_params
from low_layer.patient.recovery.population import (
    NOT_PHYSIOLOGY,
    Population,
    physiology_draw,
    physiology_names,
    shifted,
)
from sims.cli.main import main
from sims.sensitivity.analysis import indices
from sims.sensitivity.config import SensitivityConfig, SensitivityError
from sims.sensitivity.runner import parse_policies, run_sensitivity
from sims.sensitivity.sampling import design
from sims.sensitivity.space import ParameterSpace
from sims.sensitivity.tasks import SensitivityTask, iter_tasks

pytestmark = [pytest.mark.filterwarnings("ignore::ResourceWarning")]

AAN, TRANSPARENT = "fixed:assist_as_needed,active", "fixed:transparent,active"


# ---------------------------------------------------------------- the indices against closed forms


def test_sobol_indices_of_ishigami_match_the_closed_form() -> None:
    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-math.pi, math.pi]] * 3}
    x = design(problem, "sobol", 4096, seed=0)
    assert x.shape == (4096 * 5, 3)
    y = np.sin(x[:, 0]) + 7.0 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])
    got = indices(problem, "sobol", x, y, seed=0, resamples=200)
    s1, st = (0.3139, 0.4424, 0.0), (0.5576, 0.4424, 0.2437)  # a = 7, b = 0.1 (Ishigami & Homma 1990)
    for name, a, b in zip(problem["names"], s1, st, strict=True):
        assert got[name]["S1"] == pytest.approx(a, abs=0.02)
        assert got[name]["ST"] == pytest.approx(b, abs=0.02)
        assert got[name]["S1_ci"][0] <= a <= got[name]["S1_ci"][1]
        assert got[name]["ST_ci"][0] <= b <= got[name]["ST_ci"][1]


def test_morris_effects_of_a_linear_function_are_its_slopes_times_the_range() -> None:
    problem = {"num_vars": 3, "names": ["a", "b", "c"], "bounds": [[-1.0, 1.0]] * 3}
    x = design(problem, "morris", 6, seed=3)
    assert x.shape == (6 * 4, 3)
    got = indices(problem, "morris", x, 3.0 * x[:, 0] - 0.5 * x[:, 2], seed=3, resamples=100)
    assert got["a"]["mu_star"] == pytest.approx(6.0)  # slope 3 over a range of 2
    assert got["b"]["mu_star"] == pytest.approx(0.0, abs=1e-12)
    assert got["c"]["mu_star"] == pytest.approx(1.0)
    assert got["a"]["sigma"] == pytest.approx(0.0, abs=1e-12)
    assert got["a"]["mu_star_ci"] == pytest.approx([6.0, 6.0])


# ---------------------------------------------------------------- the physiology draw


def test_sample_recovery_params_without_population_is_the_card_draw_in_field_order() -> None:
    section = load_card().section("recovery")
    names = [f.name for f in dataclasses.fields(RecoveryParams)]
    rng = np.random.default_rng(11)
    columns = {n: section[n].draw(rng, 4) for n in names}
    expected = tuple(RecoveryParams(**{n: float(columns[n][k]) for n in names}) for k in range(4))
    assert sample_recovery_params(np.random.default_rng(11), 4) == expected
    assert sample_recovery_params(np.random.default_rng(11), 4, population=None) == expected


def test_physiology_draws_are_reproducible_and_patients_nested() -> None:
    names = physiology_names()
    assert "session_gain" in names and not set(names) & set(NOT_PHYSIOLOGY)
    d0, d1 = physiology_draw(5, 0), physiology_draw(5, 1)
    assert physiology_draw(5, 0) == d0 and d0 != d1 and physiology_draw(6, 0) != d0
    assert set(d0.positions) == set(names) and all(-1.0 <= u <= 1.0 for u in d0.positions.values())
    # patient k of a draw depends on (seed, draw, k) and the population only
    cohort = [population_patient(5, 0, k, d0) for k in range(4)]
    assert population_patient(5, 0, 2, d0) == cohort[2]
    assert cohort[1] != cohort[2] and population_patient(5, 1, 2, d0) != cohort[2]
    # the same patient in another population: same quantiles, only the population moved
    other = population_patient(5, 0, 2, d1)
    assert other.fitter_draw == cohort[2].fitter_draw and other.days_since_stroke == cohort[2].days_since_stroke
    du = d1.positions["session_gain"] - d0.positions["session_gain"]
    assert other.session_gain / cohort[2].session_gain == pytest.approx(1.65**du)


def test_population_rule_keeps_each_centre_within_one_patient_level_spread() -> None:
    section = load_card().section("recovery")
    sg, sf, es = section["session_gain"], section["spontaneous_fraction"], section["error_scale"]
    median, gsd = sg.args  # the card's (calibrated) median, whatever it is now
    assert shifted(sg, 1.0).args == pytest.approx((median * gsd, gsd))
    assert shifted(sg, -1.0).args == pytest.approx((median / gsd, gsd))
    assert shifted(sf, -1.0).args == pytest.approx((0.6, 0.1))
    assert shifted(es, 1.0).args == pytest.approx((0.225, 0.4))  # half the range, at its top
    assert shifted(es, -1.0).args == pytest.approx((0.05, 0.225))
    draws = [population_patient(1, 0, k, Population({"error_scale": 1.0})).error_scale for k in range(40)]
    assert min(draws) >= 0.225 and max(draws) <= 0.4
    with pytest.raises(CardError, match="population: days_since_stroke is not a physiology parameter"):
        Population({"days_since_stroke": 0.5})
    with pytest.raises(CardError, match=r"position of session_gain: expected a number in \[-1, 1\]"):
        Population({"session_gain": 1.5})


# ---------------------------------------------------------------- the study on a stand-in model


def stand_in_course(task: SensitivityTask) -> dict[str, Any]:
    """A model whose answer is known: A's change is ``log(session_gain) / log(1.65)``, B's is 0."""
    course = task.course
    change = math.log(course.recovery.session_gain) / math.log(1.65) if course.policy_name == AAN else 0.0
    return {"sample": task.sample, "policy": course.policy_name, "index": course.index,
            "patient": course.patient.name, "fitter_draw": course.recovery.fitter_draw,
            "fm_ue_true_change": change}  # fmt: skip


def failing_on_sample_2(task: SensitivityTask) -> dict[str, Any]:
    """The stand-in, except that every course of sample 2 fails (an interrupted study)."""
    if task.sample == 2:
        raise RuntimeError("worker lost")
    return stand_in_course(task)


def _config(**kw: Any) -> SensitivityConfig:
    base = {"policies": (AAN, TRANSPARENT), "method": "morris", "budget": 3, "patients": 3, "sessions": 1,
            "blocks": 1, "block_duration": 1.0, "parameters": ("session_gain", "error_scale"), "resamples": 50,
            "retries": 0}  # fmt: skip
    return SensitivityConfig(**(base | kw))


def test_common_random_numbers_across_samples() -> None:
    config = _config()
    space = ParameterSpace(config.parameters)
    x = design(space.problem(), "morris", 3, seed=0)
    tasks = list(iter_tasks(config.trial_config(), space, x, parse_policies(config)))
    assert len(tasks) == len(x) * 3 * 2 and len({t.key for t in tasks}) == len(tasks)
    by = {(t.payload.sample, t.payload.course.policy_name, t.payload.course.index): t.payload.course for t in tasks}
    for k in range(3):
        first = by[0, AAN, k]
        for i in range(len(x)):
            for name in (AAN, TRANSPARENT):
                c = by[i, name, k]
                assert c.patient == first.patient and c.config == first.config  # same body, same block seeds
                assert c.recovery.fitter_draw == first.recovery.fitter_draw  # same quantiles
                assert not c.session_probes  # fixed policies: only the two probes the question reads
            ratio = by[i, AAN, k].recovery.session_gain / first.recovery.session_gain
            assert ratio == pytest.approx(1.65 ** (x[i, 0] - x[0, 0]))


def test_study_gives_the_exact_morris_effects_and_resumes_identically(tmp_path: Path) -> None:
    config = _config()
    whole = run_sensitivity(config, tmp_path / "whole", progress=False, plots=False, course_fn=stand_in_course)
    params = whole.report["parameters"]
    assert params["recovery.session_gain"]["mu_star"] == pytest.approx(2.0)  # answer = const + u
    assert params["recovery.error_scale"]["mu_star"] == pytest.approx(0.0, abs=1e-12)
    assert whole.report["n_runs"] == 3 * 3 * 3 * 2
    # interrupted: sample 2 failed, no report; the resume runs only what is missing
    cut = tmp_path / "cut"
    first = run_sensitivity(config, cut, progress=False, plots=False, course_fn=failing_on_sample_2)
    assert first.report is None and len(first.failed) == 6 and not (cut / "sensitivity.json").exists()
    again = run_sensitivity(config, cut, resume=True, progress=False, plots=False, course_fn=stand_in_course)
    assert sum(o.status == "ok" for o in again.outcomes) == 6
    assert (cut / "sensitivity.json").read_bytes() == (tmp_path / "whole" / "sensitivity.json").read_bytes()
    with pytest.raises(SensitivityError, match="cannot resume with a different config"):
        run_sensitivity(_config(budget=4), cut, resume=True, progress=False, course_fn=stand_in_course)


# ---------------------------------------------------------------- camdp sensitivity, end to end

TINY = ["sensitivity", "--policies", AAN, TRANSPARENT, "--patients", "2", "--sessions", "1", "--blocks", "1",
        "--block-duration", "4", "--method", "morris", "--budget", "2", "--parameters", "session_gain",
        "error_scale", "--resamples", "50", "--no-progress"]  # fmt: skip


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sens") / "study"
    assert main([*TINY, "--out", str(out)]) == 0
    return out


def test_cli_writes_the_indices_and_the_plot(tiny_study: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report = json.loads((tiny_study / "sensitivity.json").read_text())
    assert report["method"] == "morris" and report["n_samples"] == 2 * 3 and report["n_runs"] == 6 * 2 * 2
    assert report["question"]["policies"] == [AAN, TRANSPARENT]
    assert set(report["parameters"]) == {"recovery.session_gain", "recovery.error_scale"}
    for p in report["parameters"].values():
        assert p["mu_star"] >= 0.0 and p["sigma"] >= 0.0
        assert p["mu_star_ci"][0] <= p["mu_star"] <= p["mu_star_ci"][1]
    assert len(report["answers"]) == 6 and all(math.isfinite(a) for a in report["answers"])
    png = (tiny_study / "sensitivity.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_cli_resume_gives_identical_output(tiny_study: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = {n: (tiny_study / n).read_bytes() for n in ("sensitivity.json", "sensitivity.png")}
    assert main([*TINY, "--out", str(tiny_study), "--resume"]) == 0
    assert {n: (tiny_study / n).read_bytes() for n in before} == before
    assert main([*TINY, "--out", str(tiny_study)]) == 2  # without --resume: refused
    assert "already holds a sensitivity; pass --resume" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"--budget": "6", "--method": "sobol"}, "--budget: Sobol' sampling needs a power of 2"),
        ({"--parameters": "days_since_stroke"}, "--parameters: days_since_stroke is not a physiology parameter"),
        ({"--parameters": "session_gainz"}, "--parameters: 'session_gainz' is not a distributed recovery entry"),
        ({"--policies": AAN}, "--policies: expected 2 arguments"),
        ({"--subgroup": "tiny"}, "--subgroup: invalid choice"),
        ({"--levels": "3"}, "--levels: Morris needs an even number of levels"),
        ({"--policies": [AAN, "fixed:nope,active"]}, "--policies 'fixed:nope,active'"),
        ({"--policies": [AAN, AAN]}, "--policies: A and B are the same policy"),
    ],
)
def test_bad_options_are_refused_in_one_line_before_anything_is_created(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: dict[str, Any], message: str
) -> None:
    args = list(TINY)
    for option, value in change.items():
        i = args.index(option) if option in args else None
        values = value if isinstance(value, list) else [value]
        if option in ("--policies", "--parameters"):
            end = next(j for j in range(i + 1, len(args)) if args[j].startswith("--"))
            args[i + 1 : end] = values
        elif i is None:
            args += [option, *values]
        else:
            args[i + 1] = values[0]
    out = tmp_path / "never"
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists()
