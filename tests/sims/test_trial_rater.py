"""The rater's error of a policy file's arm comes from the file's content, not from how its path is spelled."""

from __future__ import annotations

import json
import os
import shutil
import zlib

import pytest

from sims.episode.setup import default_policy_path
from sims.trial.config import TrialConfig, TrialError
from sims.trial.course import run_course
from sims.trial.policies import policy_rater
from sims.trial.runner import make_tasks


def test_the_rater_stream_follows_the_content_of_a_policy_file(tmp_path, monkeypatch):
    shutil.copy(default_policy_path(), tmp_path / "camdp.json")
    monkeypatch.chdir(tmp_path)
    absolute = str(tmp_path / "camdp.json")
    (tmp_path / "sub").mkdir()
    os.symlink(tmp_path / "camdp.json", tmp_path / "sub" / "linked.json")
    assert policy_rater("camdp.json") == policy_rater(absolute) == policy_rater("./sub/../camdp.json")
    assert policy_rater("sub/linked.json") == policy_rater(absolute)
    # built-in policies keep the stream of their name
    for name in ("none", "heuristic", "random", "fixed:transparent,active"):
        assert policy_rater(name) == zlib.crc32(name.encode())
    # another content, another rater
    data = json.loads((tmp_path / "camdp.json").read_text())
    data["comment"] = "a copy with one more key"
    (tmp_path / "other.json").write_text(json.dumps(data))
    assert policy_rater("other.json") != policy_rater(absolute)
    (tmp_path / "dir.json").mkdir()
    with pytest.raises(TrialError, match="dir.json"):
        policy_rater("dir.json")


def test_a_policy_file_named_two_ways_is_rated_the_same(tmp_path, monkeypatch):
    shutil.copy(default_policy_path(), tmp_path / "camdp.json")
    monkeypatch.chdir(tmp_path)
    courses = []
    for name in ("camdp.json", str(tmp_path / "camdp.json")):
        cfg = TrialConfig(patients=2, sessions=1, blocks=1, block_duration=3.0, policies=(name,))
        task = make_tasks(cfg)[0]
        assert task.payload.rater == policy_rater(name)
        courses.append(run_course(task.payload))
    a, b = courses
    assert a.baseline == b.baseline
    assert (a.fm_ue_baseline, a.fm_ue_post, a.fm_ue_change) == (b.fm_ue_baseline, b.fm_ue_post, b.fm_ue_change)
    assert [s.fm_ue_start for s in a.sessions] == [s.fm_ue_start for s in b.sessions]
