"""The ``camdp`` command as a user meets it: one-line errors, exit 2, nothing left behind, no traceback."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from high_layer.examples import paper_example, random_camdp
from high_layer.policy_io import load_policy
from high_layer.spec import load_camdp, save_camdp
from sims.cli import main as cli_main
from sims.cli.main import main

SPEC = Path(__file__).resolve().parents[2] / "sims" / "data" / "rehab_camdp.json"
POLICY = Path(__file__).resolve().parents[2] / "sims" / "data" / "default_policy.json"
COLUMNS = ["episode", "block", "s0", "ss", "s1", "a0", "a1", "s0_next", "ss_next", "s1_next", "r0", "rs", "r1"]


def _tree(path: Path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


def _one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    """Run ``camdp argv``: exit 2, one line on stderr naming ``needles``, nothing on stdout."""
    code = main(argv)
    cap = capsys.readouterr()
    err = cap.err
    assert code == 2, (code, err)
    assert err.count("\n") == 1 and err.startswith(f"camdp {argv[0]}: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err
    assert cap.out == ""
    return err


@pytest.fixture
def files(tmp_path: Path) -> Path:
    """A directory with good and bad inputs; tests check that nothing new appears in it."""
    (tmp_path / "afile").write_text("x")
    (tmp_path / "adir").mkdir()
    (tmp_path / "gone").symlink_to(tmp_path / "nowhere")  # a dangling link
    save_camdp(paper_example(), tmp_path / "paper.json")
    (tmp_path / "deep.json").write_text("[" * 5000 + "]" * 5000)
    pol = json.loads(POLICY.read_text())
    pol["pi0"][0][0] = 1e300
    (tmp_path / "huge.json").write_text(json.dumps(pol))
    pol["pi0"][0][0] = 2**63
    (tmp_path / "huge2.json").write_text(json.dumps(pol))
    pol["pi0"] = json.loads("[" * 900 + "1" + "]" * 900)
    (tmp_path / "deep900.json").write_text(json.dumps(pol))
    (tmp_path / "deep.jsonl").write_text('{"a":' * 3000 + "1" + "}" * 3000 + "\n")
    row = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.5, 0.5, 0.5]
    pd.DataFrame([[0, 0, 3000, *row[3:]]], columns=COLUMNS).to_csv(tmp_path / "s0big.csv", index=False)
    pd.DataFrame([[0, 0, 0, 100000, *row[4:]]], columns=COLUMNS).to_csv(tmp_path / "ssbig.csv", index=False)
    return tmp_path


# -- the command itself ------------------------------------------------------------------------
def test_version_and_help(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("camdp ")
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "rehabilitation" in text and "sims.cli" not in text and "``" not in text
    for name in cli_main.COMMANDS:
        assert name in text


@pytest.mark.parametrize("command", ["solve", "paper", "episode", "estimate", "campaign"])
def test_every_option_has_help_and_shows_its_default(command, capsys):
    parser = cli_main._build_parser(command)
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    for action in sub._actions:
        if action.dest in ("help",):
            continue
        assert action.help, f"{command} {action.option_strings}: no help"
        shown = sub.formatter_class(prog="x")._get_help_string(action)
        if action.option_strings and action.default not in (None, False) and action.default is not True:
            assert "default" in shown, f"{command} {action.option_strings}: default not shown"


def test_default_block_duration_is_the_episode_configs():
    from sims.cli.episode import DEFAULT_BLOCK_DURATION
    from sims.episode.config import EpisodeConfig

    assert EpisodeConfig().block_duration == DEFAULT_BLOCK_DURATION


def test_an_internal_error_is_reported_as_a_bug(monkeypatch, capsys, tmp_path):
    from sims.cli import solve

    def boom(args):
        raise ZeroDivisionError("division by zero in a solver")

    monkeypatch.setattr(solve, "run", boom)
    monkeypatch.setattr(cli_main.tempfile, "gettempdir", lambda: str(tmp_path))
    assert main(["solve", str(SPEC)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error (ZeroDivisionError" in err and "please report" in err
    logs = list(tmp_path.glob("camdp-solve-*.log"))
    assert len(logs) == 1 and "Traceback" in logs[0].read_text() and "boom" in logs[0].read_text()
    assert main(["--debug", "solve", str(SPEC)]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_a_plain_value_error_is_a_bug_not_bad_input(monkeypatch, capsys, tmp_path):
    from sims.cli import solve

    def numpy_like(args):
        raise ValueError("operands could not be broadcast together")

    monkeypatch.setattr(solve, "run", numpy_like)
    monkeypatch.setattr(cli_main.tempfile, "gettempdir", lambda: str(tmp_path))
    assert main(["solve", str(SPEC)]) == 1
    assert "internal error (ValueError" in capsys.readouterr().err


def test_messages_are_one_line_and_cut_huge_words():
    assert cli_main._one_line("a\nb  c") == "a b c"
    text = cli_main._one_line("got " + "[" * 900 + "1" + "]" * 900)
    assert len(text) < 100 and text.startswith("got [[[[") and "..." in text


@pytest.mark.skipif(shutil.which("camdp") is None, reason="console script not installed")
def test_broken_pipe_is_a_quiet_exit(tmp_path):
    big = tmp_path / "big.json"  # --all prints ~200 kB: more than a pipe holds, so head's exit breaks it
    save_camdp(random_camdp((12, 12, 12, 2, 2), seed=1), big)
    proc = subprocess.run(
        f"camdp solve {big} --all | head -1; echo status=${{PIPESTATUS[0]}}",
        shell=True,
        executable="/bin/bash",
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.stderr == ""
    assert proc.stdout.startswith("CaMDP: |S0|=12") and proc.stdout.strip().endswith("status=141")


# -- camdp episode: everything checked before the header ------------------------------------------
@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--seed", "-1"], ["--seed: expected a non-negative integer up to 4294967295, got -1"]),
        (["--episode", "-2"], ["--episode: expected a non-negative integer"]),
        (["--blocks", "0"], ["--blocks: expected a positive integer, got 0"]),
        (["--blocks", "1.5"], ["--blocks: expected an integer, got '1.5'"]),
        (["--block-duration", "inf"], ["--block-duration", "got inf"]),
        (["--block-duration", "nan"], ["--block-duration", "got nan"]),
        (["--block-duration", "1e-9"], ["--block-duration", "seconds from 4 to 3600", "got 1e-9"]),
        (["--block-duration", "1e9"], ["--block-duration", "3600"]),
        (["--schedule", "fixed:onlyone"], ["--schedule", "expected fixed:CONTROLLER,STRATEGY"]),
        (["--schedule", "fixed:warp_drive,active"], ["unknown controller 'warp_drive'", "transparent"]),
        (["--schedule", "fixed:transparent,flying"], ["unknown strategy 'flying'", "active, passive"]),
        (["--schedule", "sometimes"], ["--schedule 'sometimes'"]),
        (["--schedule", "fixed:transparent,guarded"], ["'guarded' is not an action of the spec", "active, passive"]),
        (["--spec", "{d}/paper.json"], ["--spec", "paper.json", "2 x 2 x 2", "3 x 5 x 3"]),
        (["--spec", "{d}/deep.json"], ["deep.json", "nested too deep"]),
        (["--spec", "{d}/afile"], ["afile", "invalid JSON"]),
        (["--spec", "{d}/adir"], ["--spec", "adir", "is a directory"]),
        (["--spec", "{d}/missing.json"], ["--spec", "missing.json: no such file"]),
        (["--policy", "{d}/missing.json"], ["--policy", "missing.json: no such file"]),
        (["--policy", "{d}/deep.json"], ["deep.json", "nested too deep"]),
        (["--policy", "{d}/huge.json"], ["huge.json", "pi0[0][0]", "1e+300"]),
        (["--policy", "{d}/huge2.json"], ["huge2.json", "pi0[0][0]", str(2**63)]),
        (["--policy", "{d}/deep900.json"], ["deep900.json", "pi0[0][0]"]),
        (["--out", "{d}/adir"], ["--out", "adir: is a directory"]),
        (["--out", "{d}/afile/sub/ep.rrd"], ["--out", "afile is a file, not a directory"]),
        (["--out", "{d}/gone/ep.rrd"], ["--out", "gone is a symbolic link to", "nowhere, which does not exist"]),
        (["--out", "{d}"], ["--out"]),
    ],
)
def test_episode_bad_input_is_one_line_before_anything(files, capsys, args, needles):
    before = _tree(files)
    args = [a.format(d=files) for a in args]
    _one_line_error(
        capsys, ["episode", "--abstraction", "nihss", "--blocks", "1", "--block-duration", "4", *args], *needles
    )
    assert _tree(files) == before


def test_episode_prints_each_block_as_it_finishes(tmp_path, capsys, monkeypatch):
    from sims.cli import episode as cmd

    seen: list[str] = []
    real = cmd._print_block

    def spy(outcome):
        seen.append(capsys.readouterr().out)  # what was printed before this block's line
        real(outcome)

    monkeypatch.setattr(cmd, "_print_block", spy)
    out = tmp_path / "new" / "ep.rrd"
    argv = ["episode", "--blocks", "2", "--block-duration", "4", "--schedule", "fixed:assist_as_needed,active"]
    assert main([*argv, "--out", str(out)]) == 0
    rest = capsys.readouterr().out
    assert "episode 0: 2 blocks x 4 s" in seen[0] and "strategy" in seen[0]  # header before block 0 ended
    assert "    0  active" in seen[1]  # block 0's line printed before block 1 ended
    assert "    1  active" in rest and "2 transitions" in rest and f"rerun {out}" in rest
    assert out.exists()
    monkeypatch.undo()
    assert main(["episode", "--blocks", "1", "--block-duration", "4", "--no-record"]) == 0
    text = capsys.readouterr().out
    assert "1 block x 4 s" in text and "1 transition," in text


def test_fixed_schedule_is_controller_then_strategy_and_the_other_order_is_refused_with_a_hint(capsys):
    from sims.cli.episode import parse_schedule
    from sims.cli.options import UsageError

    model = load_camdp(SPEC)
    a = parse_schedule("fixed:assist_as_needed,active", model)
    assert (a.controller, a.strategy) == ("assist_as_needed", "active")
    with pytest.raises(UsageError, match=r"the order is fixed:CONTROLLER,STRATEGY: fixed:assist_as_needed,active$"):
        parse_schedule("fixed:active,assist_as_needed", model)
    code = main(["episode", "--no-record", "--schedule", "fixed:active,assist_as_needed"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "fixed:assist_as_needed,active" in err


@pytest.mark.skipif(shutil.which("camdp") is None or not Path("/proc/self/status").exists(), reason="camdp, /proc")
def test_a_billion_blocks_start_promptly_in_flat_memory():
    """``--blocks 10**9``: the first block's line comes at once, and memory stays that of one block."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PYTHONUNBUFFERED": "1"}
    argv = ["camdp", "episode", "--blocks", str(10**9), "--block-duration", "4", "--no-record"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert proc.stdout is not None
        header = proc.stdout.readline()
        assert header.startswith("episode 0: 1000000000 blocks x 4 s")
        lines = [proc.stdout.readline() for _ in range(4)]  # column names, rule, blocks 0 and 1
        assert lines[2].startswith("    0  ") and lines[3].startswith("    1  ")
        status = Path(f"/proc/{proc.pid}/status").read_text().splitlines()
        rss_kb = next(int(x.split()[1]) for x in status if x.startswith("VmRSS"))
        assert rss_kb < 1_000_000, f"{rss_kb} kB after two blocks"
    finally:
        proc.kill()
        proc.communicate(timeout=60)


# -- camdp estimate ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("inputs", "extra", "needles"),
    [
        (["{d}/s0big.csv"], [], ["s0big.csv", "s0 goes up to 3000", "--spec"]),
        (["{d}/ssbig.csv"], [], ["ssbig.csv", "ss goes up to 100000", "--spec"]),
        (["{d}/deep.jsonl"], [], ["deep.jsonl", "line 1", "nested too deep"]),
        (["{d}/no1.csv", "{d}/no2.csv"], [], ["2 of 2 inputs", "no1.csv: no such file", "no2.csv: no such file"]),
        (["{d}/s0big.csv"], ["--prior", "-1"], ["--prior: expected a number >= 0, got -1"]),
        (["{d}/s0big.csv"], ["--gamma", "1.5"], ["--gamma"]),
        (["{d}/s0big.csv"], ["--credibility", "1"], ["--credibility"]),
        (["{d}/s0big.csv"], ["--report", "{d}/afile"], ["--report", "afile: is a file"]),
        (["{d}/s0big.csv"], ["--out", "{d}/adir"], ["--out", "adir: is a directory"]),
        (["{d}/s0big.csv"], ["--out", "{d}/afile/m.json"], ["--out", "afile is a file"]),
    ],
)
def test_estimate_bad_input(files, capsys, inputs, extra, needles):
    before = _tree(files)
    argv = ["estimate", *[i.format(d=files) for i in inputs]]
    if "--out" not in extra:
        argv += ["--out", str(files / "m.json")]
    _one_line_error(capsys, argv + [e.format(d=files) for e in extra], *needles)
    assert _tree(files) == before


def test_estimate_with_spec_takes_its_sizes(files, capsys):
    out = files / "m.json"
    code = main(["estimate", str(files / "s0big.csv"), "--out", str(out), "--spec", str(SPEC)])
    assert code == 2 and "s0" in capsys.readouterr().err  # 3000 is outside the spec's S0 = 3
    assert not out.exists()


def test_estimate_says_not_testable_when_df_is_zero(tmp_path, capsys):
    table = pd.DataFrame([[0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.5, 0.5, 0.5]], columns=COLUMNS)
    table.to_csv(tmp_path / "one.csv", index=False)
    assert main(["estimate", str(tmp_path / "one.csv"), "--out", str(tmp_path / "m.json")]) == 0
    text = capsys.readouterr().out
    assert text.count("not testable with this data (df = 0)") == 3 and "factorization ok" not in text


# -- camdp solve -------------------------------------------------------------------------------
def test_solve_bad_input(files, capsys):
    before = _tree(files)
    _one_line_error(capsys, ["solve", str(files / "missing.json")], "missing.json: no such file")
    _one_line_error(capsys, ["solve", str(files / "deep.json")], "deep.json", "nested too deep")
    _one_line_error(capsys, ["solve", str(SPEC), "--starts", "0"], "--starts: expected a positive integer, got 0")
    _one_line_error(capsys, ["solve", str(SPEC), "--seed", "-1"], "--seed")
    _one_line_error(capsys, ["solve", str(SPEC), "--policy-out", str(files / "adir")], "--policy-out", "directory")
    _one_line_error(capsys, ["solve", str(SPEC), "--policy-out", str(files / "afile" / "p.json")], "afile is a file")
    assert _tree(files) == before


def test_solve_counts_are_powers_and_big_tables_are_summarized(tmp_path, capsys):
    path = tmp_path / "big.json"
    save_camdp(random_camdp((12, 12, 12, 2, 2), seed=1), path)
    assert main(["solve", str(path)]) == 0
    text = capsys.readouterr().out
    assert "2^144 x 2^144 (about 10^87) joint policies" in text
    assert "1696 more joint states (--all prints them" in text and len(text.splitlines()) < 200
    assert main(["solve", str(path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["decentralized"]["n_policies"] == "2^144 * 2^144"
    assert obj["decentralized"]["log10_n_policies"] == pytest.approx(288 * np.log10(2))
    assert np.shape(obj["centralized"]["V"]) == (12, 12, 12)
    assert main(["solve", str(path), "--all"]) == 0
    assert len(capsys.readouterr().out.splitlines()) > 2 * 1728


def test_solve_columns_are_aligned(capsys):
    assert main(["solve", str(SPEC)]) == 0
    lines = capsys.readouterr().out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("Centralized optimum"))
    head, rule, first = lines[start + 1], lines[start + 2], lines[start + 3]
    columns = [i for i, ch in enumerate(rule) if ch == "-" and (i == 0 or rule[i - 1] == " ")]
    for name, col in zip(["s0", "ss", "s1", "a0", "a1"], columns, strict=False):
        assert head[col : col + len(name)] == name
        assert first[col] != " " and first[col - 1] == " "
    assert "passive_tracking" not in head and "assist_as_needed" in "\n".join(lines)


def test_solve_policy_out_is_a_policy_file(tmp_path, capsys):
    out = tmp_path / "p" / "policy.json"
    spec = tmp_path / "paper.json"
    save_camdp(paper_example(), spec)
    assert main(["solve", str(spec), "--policy-out", str(out)]) == 0
    assert "policy file:" in capsys.readouterr().out
    pol = load_policy(out, load_camdp(spec))
    assert pol.pi0.tolist() == [[0, 0], [0, 0]] and pol.pi1.tolist() == [[1, 1], [0, 0]]  # No.13 [0000][1100]


@pytest.mark.skipif(shutil.which("camdp") is None, reason="console script not installed")
def test_the_loop_closes_from_the_command_line(tmp_path):
    """episode -> estimate -> solve --policy-out -> episode --policy, exactly as a user types it."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    readme = (Path(__file__).resolve().parents[2] / "docs" / "tutorials" / "estimate-loop.md").read_text(
        encoding="utf-8"
    )
    block = readme[readme.index("The loop closes from the command line") :].split("```bash\n", 1)[1].split("```")[0]
    steps = [
        ln.split("#")[0].strip() for ln in block.splitlines() if ln.split("#")[0].strip()
    ]  # as the tutorial has them
    assert len(steps) == 4 and steps[2] == "camdp solve est.json --policy-out policy.json"
    for cmd in steps:
        proc = subprocess.run(cmd.split(), cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, (cmd, proc.stderr)
        assert "Traceback" not in proc.stderr
    assert (
        "sizes and labels from the spec stored in ep.rrd"
        in subprocess.run(
            ["camdp", "estimate", "ep.rrd", "--out", "est2.json"], cwd=tmp_path, env=env, capture_output=True, text=True
        ).stdout
    )
    assert load_camdp(tmp_path / "est.json").sizes == load_camdp(SPEC).sizes
    assert (tmp_path / "ep2.rrd").exists()


def test_python_m_entry_point():
    proc = subprocess.run(
        [sys.executable, "-m", "sims.cli.main", "solve", "/nonexistent.json"], capture_output=True, text=True
    )
    assert proc.returncode == 2 and proc.stderr.strip() == "camdp solve: error: /nonexistent.json: no such file"


def test_campaign_summary_never_claims_definition_1_without_degrees_of_freedom():
    from sims.campaign.report import factorization_lines

    def test(df, violated=False):
        return {"statistic": 0.0 if df == 0 else 5.0, "df": df, "p_value": 1.0, "violated": violated}

    none = factorization_lines({"P0": test(0), "Ps": test(0), "P1": test(0), "alpha": 0.01, "correction": "bonferroni"})
    text = "\n".join(none)
    assert "Not testable with this data for P0, Ps, P1" in text and "Definition 1 holds" not in text
    assert "no evidence against" not in text
    some = "\n".join(
        factorization_lines({"P0": test(4), "Ps": test(0), "P1": test(3), "alpha": 0.01, "correction": "bonferroni"})
    )
    assert "Not testable with this data for Ps" in some and "For P0, P1, no next state" in some


def test_numeric_warnings_never_precede_an_error_and_follow_output(monkeypatch, capsys):
    from high_layer.errors import HighLayerError
    from sims.cli import solve

    def fails(args):
        _ = np.float64(1e308) * 10  # overflow RuntimeWarning on the way to a user error
        raise HighLayerError("x.json: rewards too large")

    monkeypatch.setattr(solve, "run", fails)
    assert main(["solve", "x.json"]) == 2
    assert capsys.readouterr().err == "camdp solve: error: x.json: rewards too large\n"

    def works(args):
        for _ in range(3):
            _ = np.float64(1e308) * 10
        print("table")
        return 0

    monkeypatch.setattr(solve, "run", works)
    assert main(["solve", "x.json"]) == 0
    cap = capsys.readouterr()
    assert cap.out == "table\n"
    assert cap.err.count("\n") == 1 and cap.err.startswith("camdp solve: warning: overflow encountered")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--episodes", "0"], "--episodes: expected a positive integer"),
        (["--seed", "-1"], "--seed: expected a non-negative integer up to 4294967295, got -1"),
        (["--block-duration", "inf"], "--block-duration"),
        (["--block-duration", "1e-9"], "--block-duration"),
        (["--epsilon", "2"], "--epsilon: expected a number from 0 to 1, got 2"),
        (["--prior", "-1"], "--prior"),
        (["--eta", "nan"], "--eta"),
        (["--etas", "0", "-1"], "--etas"),
        (["--workers", "0"], "--workers: expected a positive integer"),
        (["--scheduler", "notaurl://x"], "--scheduler: expected an address like tcp://"),
        (["--eval-patients", "0"], "--eval-patients"),
    ],
)
def test_campaign_options_are_checked_before_anything(tmp_path, capsys, args, needle):
    out = tmp_path / "camp"
    argv = ["campaign", "--episodes", "2", "--out", str(out), "--simulator", "model", *args]
    if args[0] == "--episodes":
        argv = ["campaign", "--out", str(out), "--simulator", "model", *args]
    _one_line_error(capsys, argv, needle)
    assert not out.exists()


def _unwritable_dir() -> Path | None:
    """A directory no one can create files in, even root (``/proc``), if this system has one."""
    import tempfile

    for cand in (Path("/proc"), Path("/sys")):
        if cand.is_dir():
            try:
                with tempfile.NamedTemporaryFile(dir=cand):
                    pass
            except OSError:
                return cand
    return None


@pytest.mark.skipif(_unwritable_dir() is None, reason="no unwritable directory here")
@pytest.mark.parametrize(
    "argv",
    [
        ["episode", "--blocks", "1", "--block-duration", "4", "--out", "{u}/ep.rrd"],
        ["episode", "--blocks", "1", "--block-duration", "4", "--out", "{u}/new/sub/ep.rrd"],
        ["solve", str(SPEC), "--policy-out", "{u}/p.json"],
        ["estimate", "{d}/one.csv", "--out", "{u}/e.json"],
        ["estimate", "{d}/one.csv", "--out", "{d}/e.json", "--report", "{u}/rep"],
        ["paper", "--out", "{u}/paper"],
    ],
)
def test_an_unwritable_output_is_named_before_anything_runs(tmp_path, capsys, argv):
    u = _unwritable_dir()
    pd.DataFrame([[0] * 10 + [0.5] * 3], columns=COLUMNS).to_csv(tmp_path / "one.csv", index=False)
    argv = [a.format(u=u, d=tmp_path) for a in argv]
    option = next(a for a in argv if str(u) in a)
    flag = argv[argv.index(option) - 1]
    _one_line_error(capsys, argv, f"{flag} {option}: cannot write in {u}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.csv"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["campaign", "--episodes", "1", "--out", ""], "--out: expected a directory name"),
        (["episode", "--out", ""], "--out: expected a file name, got ''"),
        (["episode", "--spec", "", "--no-record"], "--spec: expected a file name, got ''"),
        (["solve", ""], "expected a file name, got ''"),
        (["estimate", "", "--out", "m.json"], "an input: expected a file name, got ''"),
        (["paper", "--out", ""], "--out: expected a directory name"),
    ],
)
def test_an_empty_path_is_refused_not_taken_as_the_current_directory(tmp_path, monkeypatch, capsys, argv, needle):
    monkeypatch.chdir(tmp_path)
    _one_line_error(capsys, argv, needle)
    assert list(tmp_path.iterdir()) == []
