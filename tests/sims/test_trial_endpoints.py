"""The trial's primary endpoint from a registry: built-in endpoints, a study's own, the option's errors."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from course_values import course as made_up_course

from sims.cli.main import main
from sims.trial.config import TrialConfig, TrialError
from sims.trial.endpoints import DEFAULT_ENDPOINT, ENDPOINTS, Endpoint, EndpointError, endpoint, register_endpoint
from sims.trial.runner import run_trial

pytestmark = [
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
    pytest.mark.filterwarnings("ignore:.*(multi-threaded|fork).*:DeprecationWarning"),
]


def _tiny(**kw: Any) -> TrialConfig:
    base: dict[str, Any] = dict(patients=2, sessions=1, blocks=1, block_duration=2.0, rest_between_blocks=0.0,
                                policies=("fixed:assist_as_needed,active", "none"), retries=0)  # fmt: skip
    return TrialConfig(**(base | kw))


def test_the_built_in_endpoints_and_the_default():
    assert DEFAULT_ENDPOINT == "fm_proxy_change" == TrialConfig().endpoint
    assert set(ENDPOINTS) >= {"fm_proxy_change", "fm_ue_true_change", "fm_ue_change"}
    course = made_up_course(rested=(40.0, 41.5), true=(38.5, 39.0), fm_ue=(37, 41))
    assert endpoint("fm_proxy_change").value(course) == 1.5
    assert endpoint("fm_ue_true_change").value(course) == 0.5
    assert endpoint("fm_ue_change").value(course) == 4.0
    # a default trial's manifest keeps the config it always had; another endpoint is part of it
    assert "endpoint" not in TrialConfig().as_dict()
    assert TrialConfig(endpoint="fm_ue_change").as_dict()["endpoint"] == "fm_ue_change"


def test_unknown_and_malformed_endpoints_are_refused_naming_the_option():
    with pytest.raises(TrialError, match=r"--endpoint: unknown endpoint 'fm'; known: fm_proxy_change, fm_ue_change"):
        TrialConfig(endpoint="fm")
    with pytest.raises(EndpointError, match="already registered"):
        register_endpoint(Endpoint("fm_ue_change", "again", "FM-UE", lambda c: 0.0))
    with pytest.raises(EndpointError, match="expected an identifier"):
        Endpoint("fm ue", "spaces", "FM-UE", lambda c: 0.0)
    with pytest.raises(EndpointError, match="value must be callable"):
        Endpoint("fm_x", "no function", "FM-UE", 3.0)  # type: ignore[arg-type]


def test_a_trial_reports_the_endpoint_it_was_given(tmp_path: Path):
    out = tmp_path / "t"
    res = run_trial(_tiny(endpoint="fm_ue_true_change"), out, progress=False, record=False, plots=True)
    report = json.loads((out / "trial.json").read_text())
    assert report["endpoint"] == "fm_ue_true_change"
    assert report["endpoint_description"] == ENDPOINTS["fm_ue_true_change"].description
    assert report["analysis_plan"]["plan"]["primary_endpoint"]["name"] == "fm_ue_true_change"
    for courses in res.courses.values():
        for c in courses:
            assert c.endpoint == pytest.approx(c.post.fm_ue_true - c.baseline.fm_ue_true)
    assert "| policy | endpoint (error-free FM-UE points) |" in (out / "summary.md").read_text()
    # resuming it under another endpoint is refused: the endpoint is part of the config
    with pytest.raises(TrialError, match="endpoint"):
        run_trial(_tiny(endpoint="fm_ue_change"), out, resume=True, progress=False, record=False, plots=False)


def test_the_command_line_takes_and_refuses_an_endpoint(tmp_path: Path, capsys):
    code = main(["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--endpoint", "grip",
                 "--out", str(tmp_path / "x")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "--endpoint" in err and "'grip'" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()
    out = tmp_path / "y"
    code = main(["trial", "--patients", "2", "--sessions", "1", "--blocks", "1", "--block-duration", "4",
                 "--rest", "0", "--policies", "none", "fixed:transparent,active", "--endpoint", "fm_ue_change",
                 "--no-plots", "--no-record", "--no-progress", "--out", str(out)])  # fmt: skip
    assert code == 0
    assert json.loads((out / "trial.json").read_text())["endpoint"] == "fm_ue_change"
    assert "endpoint (rated FM-UE points)" in capsys.readouterr().out
