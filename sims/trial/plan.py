"""A trial's statistical analysis plan: what will be estimated and how, fixed before the first course runs.

As a clinical trial registers its analysis before the data come in, :func:`analysis_plan` states,
from the configuration alone, the primary and secondary endpoints, every comparison, the methods,
the level and the power, the MCID and its source, the subgroups, how missing courses are handled,
what Monte-Carlo error is reported (the simulation study's own ADEMP: aims, data-generating
mechanism, estimands, methods, performance measures; Morris, White & Crowther 2019, Stat Med
38:2074) and, for a robust trial, the rule of the robust comparisons. :func:`sims.trial.runner.run_trial`
writes it to ``DIR/analysis_plan.json`` and its SHA-256 into the manifest before any course is
submitted, refuses a resume whose plan would differ, and copies plan and digest into ``trial.json``.
"""

from __future__ import annotations

import itertools
from typing import Any, Final

from low_layer.outcomes.fugl_meyer import fm_ue_mcid
from sims.runtime.files import sha256_json
from sims.trial.config import TrialConfig
from sims.trial.robust import CONFIDENT, LEVEL, SIGN_FLIP_SHARE
from sims.trial.robust_report import PHASES

__all__ = ["PLAN_FILE", "PLAN_VERSION", "analysis_plan", "plan_digest"]

#: File of the plan in the trial directory.
PLAN_FILE: Final = "analysis_plan.json"
#: Version of the plan's layout (a resume refuses a plan of another version or content).
PLAN_VERSION: Final = 1


def analysis_plan(config: TrialConfig, *, endpoint: str, endpoint_description: str) -> dict[str, Any]:
    """The analysis plan of ``config`` (JSON-ready; depends on the configuration only).

    Parameters
    ----------
    config : TrialConfig
    endpoint, endpoint_description : str
        The primary endpoint's key and its description (:data:`sims.trial.endpoints.ENDPOINTS`).

    Returns
    -------
    dict
    """
    low, high = fm_ue_mcid(chronic=True)
    plan: dict[str, Any] = {
        "version": PLAN_VERSION,
        "aims": "compare the therapy policies of the trial on the recovery of the same virtual patients",
        "design": {
            "type": "paired: every patient receives every policy (same patient, same block and probe seeds)",
            "patients": config.cohort_size,
            "physiology_draws": config.draws,
            "policies": list(config.policies),
            "sessions": config.sessions,
            "blocks_per_session": config.blocks,
            "cohort_seed": config.cohort_seed,
        },
        "primary_endpoint": {"name": endpoint, "description": endpoint_description},
        "secondary_endpoints": [
            {
                "name": "fm_ue_change",
                "description": "rated Fugl-Meyer upper extremity (0-66), post - baseline",
                "rater": "a new error at every assessment, from the probe's seed and the arm's rater stream: crc32 "
                "of the policy's name, or of a policy file's content SHA-256 (not of its path)",
            }
        ],
        "comparisons": [[a, b] for a, b in itertools.combinations(config.policies, 2)],
        "methods": {
            "primary": "paired difference a - b per patient: mean, two-sided Student-t 95 % interval, percentile "
            "bootstrap 95 % interval (9999 resamples), paired t-test",
            "secondary": "ANCOVA of the FM-UE change on arm and centred baseline (OLS), arms as independent groups",
            "alpha": 0.05,
            "power": 0.8,
            "sample_size": "patients for 80 % power of a two-sided paired t-test at the observed difference and SD",
            "mcid": {
                "chronic": [low, high],
                "subacute": fm_ue_mcid(chronic=False)[0],
                "source": "Page, Fulk & Boyne 2012 (chronic); the card's subacute anchor",
            },  # fmt: skip
            "multiplicity": "none applied: every comparison is reported with its own interval",
        },
        "subgroups": {
            "severity": ["mild", "moderate", "severe"],
            "time_since_stroke": [name for name, _ in PHASES],
            "rule": "descriptive; a subgroup with fewer than two patients per draw in two draws is not analysed",
        },
        "missing_data": "a course that fails after its retries is lost to follow-up: left out of its arm; a paired "
        "comparison uses the patients finished in both arms (complete-case); losses are reported in the flow",
        "monte_carlo_error": "every mean is reported with its Monte-Carlo standard error (SD / sqrt(n) over virtual "
        "patients; over physiology draws in a robust trial)",
    }
    if config.uncertainty:
        plan["robust"] = {
            "draws": config.uncertainty,
            "estimands": "p_better = P(a's mean endpoint > b's), p_mcid = P(> MCID), over draws and patients",
            "interval_level": LEVEL,
            "sign_flip_share": SIGN_FLIP_SHARE,
            "confident": CONFIDENT,
            "method": "sims.trial.robust: per-draw reference-prior t posteriors, mixed with equal weights",
        }
    return plan


def plan_digest(plan: dict[str, Any]) -> str:
    """SHA-256 of the plan's canonical JSON."""
    return sha256_json(plan)
