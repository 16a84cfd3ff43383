"""A built wheel, installed outside the repository, is the whole project.

An editable install maps whole folders and hides a package that the wheel leaves out; only a wheel
installed in a fresh virtual environment and run from a directory outside the source tree shows it.
The fresh environment gets the project from the wheel alone; its third-party dependencies come from
the environment running the tests (one plain ``.pth`` line naming its site-packages, so none of that
environment's ``.pth`` hooks, the editable install's among them, is processed).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("high_layer", "low_layer", "sims")


def _source_modules() -> list[str]:
    """Every importable module of the source tree, as dotted names."""
    names = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if "__pycache__" in parts:
                continue
            names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    # Built from a copy without build/ or *.egg-info: a stale build/lib would hide a missing package.
    source = tmp_path_factory.mktemp("source") / "src"
    ignore = shutil.ignore_patterns("build", "*.egg-info", ".git", "__pycache__", "runs", ".venv", "venv")
    source.mkdir()
    for name in ("pyproject.toml", "setup.py", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, source / name)
    for folder in (*PACKAGES, "assets"):
        shutil.copytree(ROOT / folder, source / folder, ignore=ignore)
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(source)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    (built,) = out.glob("camdp_rehab-*.whl")
    return built


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh venv (outside the repository) holding the wheel; returns its ``bin`` folder."""
    env_dir = tmp_path_factory.mktemp("venv")
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"
    done = subprocess.run(
        [str(python), "-m", "pip", "install", "--no-deps", "--no-index", "-q", str(wheel)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    target = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    deps = sysconfig.get_paths()["purelib"]
    Path(target, "_test_dependencies.pth").write_text(deps + "\n")
    return env_dir / "bin"


def _run(bin_dir: Path, cwd: Path, *args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["MUJOCO_GL"] = env.get("MUJOCO_GL", "egl")
    return subprocess.run(list(args), cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def test_wheel_lists_every_package_and_data_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for module in _source_modules():
        path = module.replace(".", "/")
        assert f"{path}.py" in names or f"{path}/__init__.py" in names, f"{module} is not in the wheel"
    for needed in (
        "low_layer/assets/arm_exo/arm_exo.xml",
        "low_layer/assets/arm_exo/scene.xml",
        "low_layer/assets/arm_exo/README.md",
        "sims/data/rehab_camdp.json",
        "sims/data/default_policy.json",
        "sims/data/clinical_camdp.json",
        "sims/data/clinical_policy.json",
        "sims/data/protocols/lo2010.toml",
        "sims/data/protocols/lang2016.toml",
        "sims/data/protocols/kahn2006.toml",
        "sims/data/protocols/dromerick2021.toml",
        "sims/data/protocols/README.md",
    ):
        assert needed in names, needed
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names), "the wheel carries no LICENSE"


@pytest.mark.slow
def test_installed_wheel_imports_every_module_from_itself(installed, tmp_path):
    modules = _source_modules()
    code = (
        "import importlib, json, sys\n"
        f"mods = {modules!r}\n"
        "files = {m: importlib.import_module(m).__file__ for m in mods}\n"
        "from sims.replication.protocol import load_protocol, shipped_protocols\n"
        "files['protocols'] = [str(load_protocol(p.stem).path) for p in shipped_protocols()]\n"
        "print(json.dumps(files))\n"
    )
    done = _run(installed, tmp_path, str(installed / "python"), "-c", code)
    assert done.returncode == 0, done.stderr[-3000:]
    files = json.loads(done.stdout)
    protocols = files.pop("protocols")
    assert len(protocols) == 4, protocols  # the shipped protocols load by name from the installed wheel
    site = str(installed.parent)
    assert all(p.startswith(site) for p in protocols), protocols
    outside = {m: f for m, f in files.items() if not str(f).startswith(site)}
    assert not outside, f"modules imported from outside the installed wheel: {outside}"


@pytest.mark.slow
def test_installed_wheel_runs_the_console_commands(installed, tmp_path):
    camdp = str(installed / "camdp")
    version = _run(installed, tmp_path, camdp, "--version")
    assert version.returncode == 0, version.stderr
    assert version.stdout.startswith("camdp "), version.stdout

    episode = _run(installed, tmp_path, camdp, "episode", "--blocks", "1", "--no-progress")
    assert episode.returncode == 0, episode.stdout[-2000:] + episode.stderr[-2000:]
    assert (tmp_path / "runs" / "episode.rrd").stat().st_size > 0

    trial = _run(
        installed,
        tmp_path,
        camdp,
        "trial",
        "--patients", "2", "--sessions", "1", "--blocks", "1", "--block-duration", "4",
        "--policies", "none", "heuristic", "--out", "tr", "--no-progress",
    )  # fmt: skip
    assert trial.returncode == 0, trial.stdout[-2000:] + trial.stderr[-2000:]
    report = json.loads((tmp_path / "tr" / "trial.json").read_text())
    assert report["comparisons"], "the installed trial compared nothing"

    paper = _run(installed, tmp_path, camdp, "paper", "--out", "paper")
    assert paper.returncode == 0, paper.stdout[-2000:] + paper.stderr[-2000:]
    assert (tmp_path / "paper" / "report.json").is_file()


def test_the_repository_tracks_no_symbolic_link():
    """A link committed by accident (a local ``runs -> /somewhere``) would dangle in every user's clone.

    ``camdp episode`` writes ``runs/episode.rrd`` by default: through a dangling ``runs`` link the
    quick start fails on a fresh machine while passing on the machine that made the link.
    """
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    listed = subprocess.run(["git", "ls-files", "-s"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    links = [line.split("\t", 1)[1] for line in listed.splitlines() if line.startswith("120000 ")]
    assert not links, f"tracked symbolic links: {links}"
