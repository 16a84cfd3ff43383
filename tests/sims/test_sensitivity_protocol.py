"""``camdp sensitivity --protocol FILE``: the question on a replication protocol's patients and calendar."""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from sims.cli.main import main
from sims.runtime.store import ResultStore
from sims.sensitivity.config import SensitivityConfig, SensitivityError
from sims.sensitivity.runner import parse_policies
from sims.sensitivity.space import ParameterSpace
from sims.sensitivity.tasks import iter_protocol_tasks, protocol_course_config, run_protocol_course

pytestmark = [pytest.mark.filterwarnings("ignore::ResourceWarning")]

AAN, TRANSPARENT = "fixed:assist_as_needed,active", "fixed:transparent,active"

#: A protocol small enough for a test: two sessions of 100 reaches in week 1, assessed at week 1.
PROTOCOL = """
[trial]
name = "tinyprot"
citation = "A made-up trial (tests only)"
role = "validation"

[population]
n = 4
days_since_stroke = [180, 3650]
fm_ue_baseline = [5, 60]

[[arm]]
name = "control"
n = 2
therapy = "none"

[[arm]]
name = "robot"
n = 2
therapy = "fixed:assist_as_needed,active"
sessions = 2
sessions_per_week = 3
repetitions_per_session = 100

[[outcome]]
measure = "fm_ue"
weeks = [1]

[[published]]
contrast = ["robot", "control"]
week = 1
measure = "fm_ue"
diff = 1.0
ci = [-1.0, 3.0]
source = "made up"
"""


@pytest.fixture(scope="module")
def protocol_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("prot") / "tinyprot.toml"
    path.write_text(PROTOCOL)
    return path


def _args(protocol: Path, *extra: str) -> list[str]:
    return ["sensitivity", "--policies", AAN, TRANSPARENT, "--patients", "2", "--protocol", str(protocol),
            "--blocks", "1", "--block-duration", "4", "--method", "morris", "--budget", "2", "--parameters",
            "session_gain", "error_scale", "--resamples", "50", "--no-progress", *extra]  # fmt: skip


def test_the_arm_is_the_first_with_sessions_and_can_be_named(protocol_file: Path) -> None:
    cfg = SensitivityConfig(policies=(AAN, TRANSPARENT), method="morris", budget=2, protocol=str(protocol_file))
    protocol, arm = cfg.schedule()
    assert protocol.name == "tinyprot" and protocol.arms[arm].name == "robot"  # "control" has no sessions
    assert "protocol_arm" not in cfg.as_dict() and cfg.as_dict()["protocol"] == str(protocol_file)
    assert "protocol" not in SensitivityConfig(policies=(AAN, TRANSPARENT), method="morris", budget=2).as_dict()
    with pytest.raises(SensitivityError, match="--protocol-arm: arm 'control' of .* has no therapy sessions"):
        SensitivityConfig(policies=(AAN, TRANSPARENT), method="morris", budget=2, protocol=str(protocol_file),
                          protocol_arm="control")  # fmt: skip
    with pytest.raises(SensitivityError, match="--protocol-arm: .* has no arm 'sham' \\(its arms: control, robot\\)"):
        SensitivityConfig(policies=(AAN, TRANSPARENT), method="morris", budget=2, protocol=str(protocol_file),
                          protocol_arm="sham")  # fmt: skip
    with pytest.raises(SensitivityError, match="--subgroup: not with --protocol"):
        SensitivityConfig(policies=(AAN, TRANSPARENT), method="morris", budget=2, protocol=str(protocol_file),
                          subgroup="mild")  # fmt: skip


def test_both_policies_meet_the_same_screened_patient_on_the_arms_calendar(protocol_file: Path) -> None:
    cfg = SensitivityConfig(policies=(AAN, TRANSPARENT), method="morris", budget=2, patients=2, blocks=1,
                            block_duration=3.0, parameters=("session_gain",), protocol=str(protocol_file))  # fmt: skip
    protocol, arm = cfg.schedule()
    course = protocol_course_config(protocol, arm, patients=2, seed=0, blocks=1, block_duration=3.0, retries=0)
    assert course.sessions == 2 and course.hours_between_sessions == pytest.approx(56.0)  # 3 a week
    assert course.session_practice == pytest.approx(200.0)  # 100 reaches of 2 s
    space = ParameterSpace(cfg.parameters)
    x = np.array([[-1.0], [1.0]])
    tasks = [t for t in iter_protocol_tasks(protocol, arm, course, cfg.policies, space, x, parse_policies(cfg), 2)
             if t.payload.course.slot == 0]  # fmt: skip
    assert [(t.payload.sample, t.payload.course.policy_name) for t in tasks] == [
        (0, AAN), (0, TRANSPARENT), (1, AAN), (1, TRANSPARENT)]  # fmt: skip
    out = [run_protocol_course(t.payload) for t in tasks[:2]]
    a, b = out
    # the same candidate kept by the same screening: the same baseline, to the last bit
    assert a["fm_ue_true_baseline"] == b["fm_ue_true_baseline"] and a["screened"] == b["screened"]
    assert a["week"] == 1.0 and a["practice_blocks"] == 2 and b["practice_blocks"] == 2
    assert a["fm_ue_true_change"] == pytest.approx(a["fm_ue_true_post"] - a["fm_ue_true_baseline"])
    # a population further from the card moves the recovery parameters, not the patient's quantiles
    p0, p1 = (t.payload.course.population for t in (tasks[0], tasks[2]))
    assert p0 != p1
    back = pickle.loads(pickle.dumps(tasks[2].payload))  # it travels to process workers
    assert back.course.population == p1 and back.course.arm == tasks[2].payload.course.arm


def test_the_study_asks_the_question_on_the_protocol_and_resumes_identically(
    protocol_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    own = tmp_path / protocol_file.name  # a copy of the protocol, changed at the end
    own.write_text(protocol_file.read_text())
    out = tmp_path / "study"
    assert main([*_args(own), "--out", str(out)]) == 0
    report = json.loads((out / "sensitivity.json").read_text())
    q = report["question"]
    assert q["protocol"] == "tinyprot" and q["arm"] == "robot" and q["assessment_week"] == 1.0
    assert q["sessions"] == 2 and q["inclusion"]["fm_ue_baseline"] == [5.0, 60.0]
    assert "week 1 of tinyprot" in q["endpoint"] and "subgroup" not in q
    assert report["n_runs"] == 6 * 2 * 2 and all(math.isfinite(v) for v in report["answers"])
    manifest = json.loads((out / "manifest.json").read_text())
    assert "--protocol" in manifest["inputs"]
    store = ResultStore(out)
    first = store.load(next(iter(manifest["tasks"])))
    assert first["week"] == 1.0 and first["screened"] >= 1
    before = (out / "sensitivity.json").read_bytes()
    assert main([*_args(own), "--out", str(out), "--resume"]) == 0
    assert (out / "sensitivity.json").read_bytes() == before
    # the protocol's content is part of the study: changed since the start, a resume is refused naming it
    assert "repetitions_per_session = 100" in PROTOCOL
    own.write_text(PROTOCOL.replace("repetitions_per_session = 100", "repetitions_per_session = 90"))
    capsys.readouterr()
    assert main([*_args(own), "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "--protocol" in err and "changed" in err
    assert (out / "sensitivity.json").read_bytes() == before  # the refused resume changed nothing


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--sessions", "2"], "--sessions: not with --protocol"),
        (["--protocol-arm", "sham"], "--protocol-arm: "),
        (["--subgroup", "mild"], "--subgroup: not with --protocol"),
    ],
)
def test_bad_protocol_options_are_refused_before_anything_is_created(
    protocol_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    out = tmp_path / "never"
    assert main([*_args(protocol_file, *extra), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists()


def test_a_missing_protocol_file_and_a_missing_schedule_are_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "never"
    assert main([*_args(tmp_path / "nope.toml"), "--out", str(out)]) == 2
    assert "--protocol: " in capsys.readouterr().err and not out.exists()
    without = _args(tmp_path / "nope.toml")
    i = without.index("--protocol")
    del without[i : i + 2]  # neither --protocol nor --sessions
    assert main([*without, "--out", str(out)]) == 2
    assert "--sessions: required (or --protocol FILE)" in capsys.readouterr().err and not out.exists()
