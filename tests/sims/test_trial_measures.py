"""Outcome measures from a registry: each one's change is an endpoint, signed so that positive is better."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
from course_values import course as made_up_course
from course_values import probe

from sims.trial.config import TrialConfig, TrialError
from sims.trial.endpoints import ENDPOINTS, EndpointError, endpoint, register_endpoint
from sims.trial.measures import MEASURES, Measure, MeasureError, measure, register_measure
from sims.trial.runner import run_trial

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore:.*(multi-threaded|fork).*:DeprecationWarning"),
]


def _course(baseline, post):
    return dataclasses.replace(made_up_course(), baseline=baseline, post=post)


def test_every_measure_is_an_endpoint_and_the_fm_ones_keep_their_names_and_values():
    for m in MEASURES.values():
        ep = endpoint(m.endpoint_name)
        assert ep.label == m.label and ep.unit == m.unit and ep.probes == m.probes
    assert {"fm_proxy_change", "fm_ue_true_change", "nihss_motor_arm_reduction", "hold_drift_reduction",
            "sparc_change", "work_area_ratio_change"} <= set(ENDPOINTS)  # fmt: skip
    course = made_up_course(rested=(40.0, 41.5), true=(38.5, 39.0))
    assert endpoint("fm_proxy_change").value(course) == 1.5
    assert endpoint("fm_ue_true_change").value(course) == 0.5
    assert endpoint("fm_proxy_change").fm_scale and not endpoint("sparc_change").fm_scale


def test_a_measure_where_lower_is_better_is_an_endpoint_of_its_reduction():
    base = dataclasses.replace(probe(40.0, nihss=3), hold_drift=0.30)
    post = dataclasses.replace(probe(41.0, nihss=1), hold_drift=0.10)
    course = _course(base, post)
    assert endpoint("nihss_motor_arm_reduction").value(course) == 2.0  # baseline 3, post 1: better by 2
    assert endpoint("hold_drift_reduction").value(course) == pytest.approx(0.20)
    assert endpoint("hold_drift_reduction").what == "reduction"
    assert endpoint("hold_drift_reduction").quantity == "hold drift, rad"
    assert endpoint("fm_proxy_change").quantity == "FM-proxy points"


def test_a_measure_the_probe_did_not_give_is_refused_naming_the_probe():
    course = _course(probe(40.0), probe(41.0))  # planar probes: no work area, no smoothness recorded
    where = r"post-course probe: the planar probe does not measure 'work_area_ratio' \(it is measured by the 3d probe\)"
    with pytest.raises(MeasureError, match=where):
        endpoint("work_area_ratio_change").value(course)
    with pytest.raises(MeasureError, match=r"post-course probe: 'sparc' was not measured"):
        endpoint("sparc_change").value(_course(dataclasses.replace(probe(40.0), sparc=-1.6), probe(41.0)))


def test_a_trial_refuses_an_endpoint_its_arm_cannot_measure_and_a_robust_trial_one_off_the_fm_scale():
    with pytest.raises(TrialError, match=r"--endpoint: 'sparc_change' is not measured by the 3d probe"):
        TrialConfig(arm="arm4", endpoint="sparc_change")
    with pytest.raises(TrialError, match=r"--endpoint: 'work_area_ratio_change' is not measured by the planar"):
        TrialConfig(endpoint="work_area_ratio_change")
    TrialConfig(arm="arm4", endpoint="work_area_ratio_change")
    with pytest.raises(TrialError, match=r"--uncertainty: .* 'hold_drift_reduction' is not on the FM-UE scale"):
        TrialConfig(endpoint="hold_drift_reduction", uncertainty=2)


def test_malformed_and_repeated_measures_are_refused():
    with pytest.raises(MeasureError, match="already registered"):
        register_measure(Measure("fm_proxy", "again", "FM-proxy", "points", lambda p: p.fm_proxy))
    with pytest.raises(MeasureError, match="expected an identifier"):
        Measure("peak speed", "spaces", "speed", "m/s", lambda p: p.peak_speed)
    with pytest.raises(MeasureError, match="read must be callable"):
        Measure("x", "no function", "x", "points", 3.0)  # type: ignore[arg-type]
    with pytest.raises(MeasureError, match="probes must be some of"):
        Measure("x", "no such probe", "x", "points", lambda p: 0.0, probes=("hand",))
    with pytest.raises(MeasureError, match="better must be"):
        Measure("x", "no direction", "x", "points", lambda p: 0.0, better="up")  # type: ignore[arg-type]
    with pytest.raises(MeasureError, match=r"measure: unknown measure 'grip'; known: fm_proxy"):
        measure("grip")
    with pytest.raises(EndpointError, match="already registered"):  # a measure's endpoint is taken
        register_endpoint(dataclasses.replace(endpoint("sparc_change"), description="again"))


def test_a_study_registers_a_measure_and_runs_a_trial_on_its_change(tmp_path: Path):
    """A measure of the study's own (the planar joints' worst range of motion): its change is the endpoint."""
    if "worst_rom" not in MEASURES:
        register_measure(Measure("worst_rom", "the smallest joint's range-of-motion share", "worst ROM", "fraction",
                                 lambda p: min(p.rom_fraction), probes=("planar",)))  # fmt: skip
    out = tmp_path / "t"
    cfg = TrialConfig(patients=2, sessions=1, blocks=1, block_duration=2.0, rest_between_blocks=0.0,
                      policies=("fixed:assist_as_needed,active", "none"), retries=0,
                      endpoint="worst_rom_change")  # fmt: skip
    res = run_trial(cfg, out, progress=False, record=False, plots=False)
    report = json.loads((out / "trial.json").read_text())
    assert report["endpoint"] == "worst_rom_change"
    assert report["endpoint_description"].startswith("change of the smallest joint's range-of-motion share")
    for courses in res.courses.values():
        for c in courses:
            assert c.endpoint == pytest.approx(min(c.post.rom_fraction) - min(c.baseline.rom_fraction))
    assert "| policy | endpoint (worst ROM, fraction) |" in (out / "summary.md").read_text()
