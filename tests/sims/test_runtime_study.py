"""One study's run: open or resume under the lock, the study's checks, the start recorded, the tasks run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sims.runtime.directory import input_digests, open_study
from sims.runtime.study import StudyRun, run_study
from sims.runtime.tasks import Task


class ToyError(Exception):
    """The toy study's error."""


def _square(x: int) -> dict[str, int]:
    return {"x": x, "square": x * x}


def _tasks(n: int = 3) -> list[Task]:
    return [Task(f"{k:04d}", _square, k) for k in range(n)]


def _run(out: Path, **kw):
    args = dict(study="toy", error=ToyError, config={"n": 3}, inputs={}, resume=False, unit="task", tasks=_tasks(),
                progress=False)  # fmt: skip
    return run_study(out, **(args | kw))


def test_a_study_runs_its_tasks_records_its_start_and_holds_the_lock_until_its_report(tmp_path):
    out = tmp_path / "study"
    spec = tmp_path / "spec.json"
    spec.write_text("{}")
    inputs = input_digests({"spec": spec}, error=ToyError)
    with _run(out, inputs=inputs, on_start=lambda store: {"samples": 3}) as run:
        assert isinstance(run, StudyRun) and run.wall_seconds >= 0.0
        assert [o.status for o in run.outcomes] == ["ok"] * 3
        assert run.store.load("0002") == {"x": 2, "square": 4}
        busy = r"another toy \(pid \d+\) is running in this directory"
        with pytest.raises(ToyError, match=busy), open_study(out, study="toy", error=ToyError, check=lambda s: None):
            pass
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"] == {"n": 3} and manifest["samples"] == 3
    assert manifest["inputs"]["spec"]["sha256"] == inputs["spec"]["sha256"]
    assert not (out / "toy.lock").exists()  # released once the block ended
    # the same study resumed: every task is reused
    with _run(out, inputs=inputs, resume=True) as run:
        assert [o.status for o in run.outcomes] == ["skipped"] * 3


def test_the_shared_checks_and_the_study_own_refuse_before_anything_is_created(tmp_path):
    out = tmp_path / "study"

    def refuse(store):
        raise ToyError(f"{store.directory}: not this one")

    with pytest.raises(ToyError, match="not this one"), _run(out, check=refuse):
        pass
    assert not out.exists()
    with _run(out):
        pass
    with pytest.raises(ToyError, match="already holds a toy; pass --resume"), _run(out):
        pass
    other = r"cannot resume with a different config \(differs in n\)"
    with pytest.raises(ToyError, match=other), _run(out, config={"n": 4}, resume=True):
        pass


def test_the_lock_is_released_when_the_report_fails(tmp_path):
    out = tmp_path / "study"
    with pytest.raises(RuntimeError, match="report failed"), _run(out):
        raise RuntimeError("report failed")
    assert not (out / "toy.lock").exists()
    with _run(out, resume=True) as run:  # and the finished tasks are kept
        assert [o.status for o in run.outcomes] == ["skipped"] * 3
