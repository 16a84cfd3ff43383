"""``benchmarks/mc_convergence.py`` re-analyses a robust trial on nested subsets and reproduces it at full size."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

from sims.trial.robust import robust_comparison

ROOT = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("mc_convergence", ROOT / "benchmarks" / "mc_convergence.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _trial(tmp_path: Path, n: int = 4, draws: int = 3) -> tuple[Path, list[list[float]]]:
    rng = np.random.default_rng(5)
    ea, eb = rng.normal(0.3, 0.2, n * draws), rng.normal(0.1, 0.2, n * draws)
    per = {
        name: [{"index": j, "endpoint": float(e[j])} for j in range(n * draws)]
        for name, e in {"a": ea, "b": eb}.items()
    }
    report = {
        "endpoint": "fm_proxy_change",
        "config": {"patients": n, "uncertainty": draws, "policies": ["a", "b"]},
        "policies": {name: {"per_patient": rows} for name, rows in per.items()},
        "robust": {"comparisons": [{"overall": {"mcid": 4.25}}]},
    }
    (tmp_path / "trial.json").write_text(json.dumps(report))
    rows = [[float(ea[d * n + j] - eb[d * n + j]) for j in range(n)] for d in range(draws)]
    return tmp_path, rows


def test_the_full_subset_is_the_trial_s_own_comparison(tmp_path, capsys):
    path, rows = _trial(tmp_path)
    assert _script().main([str(path)]) == 0
    out = capsys.readouterr().out
    rc = robust_comparison("a", "b", rows, mcid=4.25)
    last = [line for line in out.splitlines() if line.split()[:2] == ["3", "4"]]
    assert len(last) == 1 and f"{rc.diff:+8.4f}" in last[0] and f"{rc.mcse['diff']:8.4f}" in last[0]
    assert "3 physiology draws x 4 patients" in out and "draws for an MCSE of 0.01" in out


def test_a_report_that_is_not_a_robust_trial_is_refused_in_one_line(tmp_path, capsys):
    (tmp_path / "trial.json").write_text(json.dumps({"config": {}}))
    assert _script().main([str(tmp_path)]) == 2
    assert "is not a robust trial" in capsys.readouterr().err
    assert _script().main([str(tmp_path / "nowhere")]) == 2
    assert "cannot read a trial report" in capsys.readouterr().err
