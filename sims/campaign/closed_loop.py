"""The closed loop: the policy a campaign learned, judged on recovery in a held-out virtual trial.

With ``"trial"`` in :class:`CampaignConfig.evaluate <sims.campaign.config.CampaignConfig>`, after exploring, estimating
and solving, the campaign runs a virtual trial (:func:`sims.trial.runner.run_trial`, in ``DIR/trial``) of its learned
policy (the solve at ``eta_learned``, written to ``DIR/trial/learned_policy.json`` and named
:data:`LEARNED` in the trial) against the
clinician heuristic, always assist-as-needed, always transparent (both with the patient's
``baseline_strategy``), random and ``none``, on the trial's probe endpoint (change of the FM proxy
from the baseline probe to the rested post-course probe), with paired 95 % t intervals, the paired
t-test and the patients needed for 80 % power (:mod:`sims.trial.stats`). A policy learned in the
``clinical`` abstraction runs as ``clinical:PATH`` (:mod:`sims.clinical.policy`: its own abstraction
rates the trial's blocks, its ``rest`` is a supported rest); one learned in the ``nihss``
abstraction as a policy file on the spec (:class:`sims.schedules.PolicySchedule`). The trial always
runs the MuJoCo low layer with the recovery model, also after a ``model``-simulator campaign: the
endpoint exists only there.

**Held-out seeds.** Every random draw of a campaign and of a trial derives from a numpy
``SeedSequence`` whose first entropy word is the root of its stream: the exploration cohort and
episodes ``seed`` (patient ``k``: ``[seed, k]``, episode ``k``: ``[seed, k]`` spawned), the episode
evaluation ``seed + EVAL_SEED_OFFSET``, the trial ``trial_seed + COHORT_SEED_OFFSET`` (patient
``k``: ``[root, k]``, its recovery ``[root, k, 1]``, every block, rest and probe ``[root, k, session,
slot, tag]``). Two sequences with different first words are different sequences, so the trial's
patients and noise are disjoint from the campaign's exactly when its root differs from the
campaign's roots; :func:`check_held_out` also refuses the roots of the shipped clinical estimate's
exploration (:data:`sims.exploration.EXPLORATION_SEED <sims.exploration.design.EXPLORATION_SEED>` and its warm design,
``+ 4``), so that no estimate the project ships has seen a trial patient either. The trial's seed is fixed by the
config, before anything is learned.

Resume: the trial's courses are results of its own store (``DIR/trial/results``, one atomically
written file each, digests in ``DIR/trial/manifest.json``); a resumed campaign resumes its trial,
skipping finished courses. The campaign's manifest records the trial's config, the learned policy
file's digest and ``trial.json``'s digest; a resume whose solve gives another learned policy than
the one the trial started with is refused.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, Final

from high_layer.model import CaMDP
from high_layer.policy_io import save_policy
from high_layer.spec import load_camdp
from sims.campaign.config import CampaignConfig, CampaignError
from sims.campaign.evaluate import EVAL_SEED_OFFSET
from sims.exploration import EXPLORATION_SEED
from sims.runtime.files import sha256_file
from sims.runtime.store import ResultStore, TaskOutcome
from sims.trial.config import COHORT_SEED_OFFSET, TrialConfig, TrialError
from sims.trial.policies import parse_policy
from sims.trial.runner import run_trial

__all__ = [
    "BASELINE_LABELS",
    "LEARNED",
    "TRIAL_DIR",
    "check_held_out",
    "learned_trial_policy",
    "run_closed_loop",
    "seed_streams",
    "trial_config",
    "trial_lines",
    "trial_policies",
]

#: The trial's folder inside the campaign directory.
TRIAL_DIR: Final = "trial"
#: Label of the learned policy in the campaign's report.
LEARNED: Final = "learned"
#: Labels of the baselines in the campaign's report, by trial policy name (``{strategy}``: ``baseline_strategy``).
BASELINE_LABELS: Final = {
    "heuristic": "heuristic",
    "fixed:assist_as_needed,{strategy}": "always_assist_as_needed",
    "fixed:transparent,{strategy}": "always_transparent",
    "random": "random",
    "none": "none",
}


def _trial_seed(config: CampaignConfig) -> int:
    return config.seed if config.trial_seed is None else int(config.trial_seed)


def seed_streams(config: CampaignConfig) -> dict[str, int]:
    """The root (first entropy word) of every seed stream of the campaign and of its trial."""
    return {
        "exploration": config.seed,
        "evaluation": config.seed + EVAL_SEED_OFFSET,
        "trial": _trial_seed(config) + COHORT_SEED_OFFSET,
    }


def _estimation_streams() -> dict[str, int]:
    """Roots of the exploration streams the shipped clinical estimate was built from (:mod:`sims.clinical.build`)."""
    return {"the shipped clinical estimate's exploration": EXPLORATION_SEED,
            "the shipped clinical estimate's warm exploration": EXPLORATION_SEED + 4}  # fmt: skip


def check_held_out(config: CampaignConfig) -> None:
    """Refuse a trial seed whose stream is one an estimate used (see the module docstring)."""
    streams = seed_streams(config)
    used = {"this campaign's exploration": streams["exploration"], "this campaign's evaluation": streams["evaluation"]}
    used |= _estimation_streams()
    for what, root in used.items():
        if root == streams["trial"]:
            raise CampaignError(
                f"trial_seed: the trial's cohort stream ({root}) is {what}'s; choose another --trial-seed "
                "(its patients would not be held out)"
            )


def trial_policies(config: CampaignConfig) -> tuple[str, ...]:
    """The trial's policy names: the learned policy (:data:`LEARNED`) first, then the baselines."""
    return (LEARNED, *(b.format(strategy=config.baseline_strategy) for b in BASELINE_LABELS))


def _labels(config: CampaignConfig) -> dict[str, str]:
    """Report label of every trial policy name."""
    return dict(zip(trial_policies(config), (LEARNED, *BASELINE_LABELS.values()), strict=True))


def trial_config(config: CampaignConfig, spec_file: Path) -> Any:
    """The :class:`~sims.trial.config.TrialConfig` of the closed loop (checked; bad sizes are one line).

    Its first policy is named :data:`LEARNED`: the trial gets it from the policy file
    (:func:`learned_trial_policy`), not by parsing the name, so the trial's config does not depend on
    where the campaign directory is.
    """
    try:
        return TrialConfig(
            patients=config.trial_patients,
            sessions=config.trial_sessions,
            blocks=config.trial_blocks,
            policies=trial_policies(config),
            block_duration=config.block_duration,
            seed=_trial_seed(config),
            presets=config.presets,
            spread=config.spread,
            spec=str(spec_file),
            retries=config.retries,
        )
    except TrialError as exc:
        raise CampaignError(f"trial: {exc}") from None


def learned_trial_policy(config: CampaignConfig, policy_file: Path, spec: CaMDP) -> Any:
    """The trial policy of a learned policy file, read as the CLI reads it (``clinical:PATH`` or a policy file)."""
    return parse_policy(f"clinical:{policy_file}" if config.abstraction == "clinical" else str(policy_file), spec)


def _write_policy(path: Path, model: CaMDP, learned: Mapping[str, Any]) -> None:
    save_policy(path, learned["pi0"], learned["pi1"], model.labels, actions_as="label",
                meta={"comment": f"the campaign's learned policy (relative eta {learned['eta']:g}) on its estimate",
                      "model_value": learned["model_value"]})  # fmt: skip


def run_closed_loop(
    config: CampaignConfig,
    out: Path,
    executor: Executor,
    store: ResultStore,
    model: CaMDP,
    spec_file: Path,
    learned: Mapping[str, Any],
    *,
    note: Callable[[str], None],
    progress: bool,
    batch: int = 1,
    plots: bool = True,
) -> tuple[list[TaskOutcome], dict[str, Any]]:
    """Write the learned policy, run (or resume) its trial in ``DIR/trial``; return the outcomes and the summary.

    Parameters
    ----------
    learned : mapping
        The solved policy at ``eta_learned`` (:func:`sims.campaign.learn.solve_grid`).
    batch : int
        Courses per task run in lockstep (:func:`sims.trial.runner.run_trial`); same results.
    plots : bool
        Write the trial's figures.

    Raises
    ------
    CampaignError
        If the learned policy differs from the one a resumed trial started with, or the trial
        cannot run (its message, in one line).
    """
    store.check_inside(out / TRIAL_DIR)
    folder = out / TRIAL_DIR
    folder.mkdir(exist_ok=True)
    policy_file = folder / "learned_policy.json"
    tmp = folder / "learned_policy.json.new"
    _write_policy(tmp, model, learned)
    digest = sha256_file(tmp)
    started = (folder / "manifest.json").exists()  # a trial was started here (and not deleted since)
    before = store.manifest.get("trial", {}).get("policy_sha256") if started else None
    if before is not None and before != digest:
        tmp.unlink()
        raise CampaignError(
            f"{policy_file}: the campaign now learns another policy than the one its trial started with; "
            f"delete {folder} to run the trial of the new one"
        )
    tmp.replace(policy_file)
    tconfig = trial_config(config, spec_file)
    store.set_meta(trial={"config": tconfig.as_dict(), "policy_sha256": digest, "finished": False})
    try:
        given = {LEARNED: learned_trial_policy(config, policy_file, load_camdp(spec_file))}
        result = run_trial(tconfig, folder, executor, resume=True, progress=progress, record=config.record,
                           on_event=note, batch=batch, policies=given, plots=plots)  # fmt: skip
    except TrialError as exc:  # the trial's options are the campaign's --trial-* options
        raise CampaignError(f"trial: {exc}".replace("--batch", "--trial-batch")) from None
    summary = _summary(config, tconfig, result.report)
    store.set_meta(trial={"config": tconfig.as_dict(), "policy_sha256": digest, "finished": not result.failed,
                          "trial_json_sha256": sha256_file(folder / "trial.json")})  # fmt: skip
    return result.outcomes, summary


def _verdict(ci: list[float | None]) -> str:
    lo, hi = ci
    if lo is not None and lo > 0:
        return "beats"
    if hi is not None and hi < 0:
        return "loses"
    return "inconclusive"


def _summary(config: CampaignConfig, tconfig: Any, report: Mapping[str, Any]) -> dict[str, Any]:
    """The campaign's view of the trial: endpoints, learned minus each baseline, sample sizes."""
    labels = _labels(config)
    policies = {
        labels[name]: {
            "name": name,
            "endpoint": p["endpoint"],
            "actions": p["actions"],
            "active_repetitions": p["dose"]["active_repetitions"]["mean"],
            "safety_stops": p["safety_stops"]["total"],
        }
        for name, p in report["policies"].items()
    }
    comparisons = {
        labels[c["b"]]: {
            "difference": c["diff"],
            "ci": c["ci"],
            "n": c["n"],
            "p_value": c["p_value"],
            "n_for_80_power": c["n_for_80_power"],
            "verdict": _verdict(c["ci"]),
        }
        for c in report["comparisons"]
        if c["a"] == LEARNED
    }
    return {
        "directory": TRIAL_DIR,
        "config": tconfig.as_dict(),
        "seed_streams": seed_streams(config),
        "endpoint": report["endpoint"],
        "endpoint_description": report["endpoint_description"],
        "policies": policies,
        "comparisons": comparisons,
        "run": {k: report["run"][k] for k in ("courses", "courses_ok", "wall_seconds", "cpu_seconds")},
    }


def _fmt(mean: float | None, ci: list[float | None], digits: int = 2) -> str:
    if mean is None:
        return "n/a"
    if ci[0] is None:
        return f"{mean:+.{digits}f}"
    return f"{mean:+.{digits}f} [{ci[0]:+.{digits}f}, {ci[1]:+.{digits}f}]"


def trial_lines(trial: Mapping[str, Any]) -> list[str]:
    """The closed-loop section of ``summary.md``."""
    cfg, streams = trial["config"], trial["seed_streams"]
    lines = [
        "## The learned policy on recovery: held-out virtual trial (closed loop)",
        "",
        f"`{trial['directory']}/`: {cfg['patients']} patients x {len(cfg['policies'])} policies x {cfg['sessions']} "
        f"sessions x {cfg['blocks']} blocks of {cfg['block_duration']:g} s, {cfg['rest_between_blocks']:g} s "
        f"supported rest between blocks. Held-out cohort: seed stream {streams['trial']} (the campaign's "
        f"exploration {streams['exploration']}, evaluation {streams['evaluation']}). Endpoint "
        f"`{trial['endpoint']}`: {trial['endpoint_description']}. Intervals: two-sided Student-t 95 % over "
        "patients, paired for differences.",
        "",
        "| policy | endpoint, FM-proxy points | n | active repetitions | safety stops |",
        "| --- | --- | ---: | ---: | ---: |",
    ]
    for label, p in trial["policies"].items():
        e = p["endpoint"]
        reps = p["active_repetitions"]
        lines.append(
            f"| {label} | {_fmt(e['mean'], e['ci'])} | {e['n']} | {'n/a' if reps is None else f'{reps:.0f}'} "
            f"| {p['safety_stops']} |"
        )
    lines += [
        "",
        "| baseline | learned - baseline [95 % paired t CI] | p (paired t) | patients for 80 % power | verdict |",
        "| --- | --- | ---: | ---: | --- |",
    ]
    for label, c in trial["comparisons"].items():
        p = "n/a" if c["p_value"] is None else f"{c['p_value']:.2g}"
        n80 = "n/a" if c["n_for_80_power"] is None else str(c["n_for_80_power"])
        lines.append(f"| {label} | {_fmt(c['difference'], c['ci'])} | {p} | {n80} | **{c['verdict']}** |")
    run = trial["run"]
    lines += [
        "",
        f"Trial: {run['courses_ok']} of {run['courses']} courses finished, {run['cpu_seconds']:.0f} CPU s in courses, "
        f"{run['wall_seconds']:.0f} s wall in this run; full report in `{trial['directory']}/summary.md`.",
    ]
    return lines
