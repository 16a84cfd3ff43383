"""A campaign's configuration, its error type and what it produced (:class:`~sims.campaign.config.CampaignResult`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Literal

import numpy as np
import pandas as pd

from low_layer.patient.params import PATIENTS
from sims import options as rules
from sims.designs import DEFAULT_DESIGN, DESIGNS
from sims.errors import SimsError
from sims.runtime.store import TaskOutcome

__all__ = ["ABSTRACTIONS", "EVALUATIONS", "CampaignConfig", "CampaignError", "CampaignResult"]

#: The abstractions a campaign can learn in (:class:`CampaignConfig.abstraction <sims.campaign.config.CampaignConfig>`).
ABSTRACTIONS: Final = ("nihss", "clinical")
#: How a campaign judges what it learned (:class:`CampaignConfig.evaluate <sims.campaign.config.CampaignConfig>`), in
#: the order they run.
EVALUATIONS: Final = ("episodes", "trial")


class CampaignError(SimsError):
    """A campaign cannot start or resume; the message says why."""


@dataclass(frozen=True)
class CampaignConfig:
    """Everything that defines a campaign (stored in the manifest; ``resume`` requires the same).

    Parameters
    ----------
    episodes : int
        Exploration episodes (one cohort patient each).
    blocks : int
        Blocks per episode (exploration and evaluation).
    block_duration : float
        Simulated seconds per block.
    seed : int
        Seed of the cohorts and of every episode.
    exploration : {"random", "epsilon"}
        Uniformly random switching, or epsilon-greedy around the spec's default policy.
    epsilon : float
        Exploration probability of ``"epsilon"``.
    presets : tuple of str
        Patient presets the cohort is drawn around, cycled over the episodes.
    spread : float
        SD of the log-normal parameter scales of each cohort patient.
    eval_patients : int
        Size of the evaluation cohort.
    etas : tuple of float
        Relative Revised-PI thresholds of the trade-off grid.
    eta_learned : float
        Relative threshold of the learned policy (added to ``etas`` if absent).
    prior : float
        Dirichlet prior of the estimate.
    baseline_strategy : str
        Patient strategy under the fixed-controller baselines.
    simulator : {"mujoco", "model"}
        ``"mujoco"`` runs :func:`sims.episode.loop.run_episode`; ``"model"`` samples the spec's own CaMDP
        (a fast stand-in whose truth is known, for tests).
    spec : str or None
        Spec file (sizes, labels, gamma, reward rule); ``None`` for the shipped default.
    record : bool
        Write one ``.rrd`` recording per exploration episode.
    retries : int
        Extra attempts of a failed episode.
    abstraction : {"clinical", "nihss"}
        How blocks are rated while learning: ``"clinical"`` (the default design of every command,
        :data:`sims.designs.DEFAULT_DESIGN <sims.designs.table.DEFAULT_DESIGN>`), the
        :class:`sims.clinical.ClinicalAbstraction <sims.designs.clinical.ClinicalAbstraction>` (``A0`` = active /
        supported rest; default spec ``sims/data/clinical_camdp.json``); ``"nihss"``, the NIHSS-like
        :class:`sims.abstraction.Abstraction` (spec ``rehab_camdp.json``).
    evaluate : tuple of {"episodes", "trial"}
        How the learned policy is judged: ``"episodes"``, back in the simulator on its own reward
        (every eta of the grid against the baselines, :mod:`sims.campaign.evaluate`); ``"trial"``, the
        closed loop: a virtual trial on a held-out cohort, on the probe endpoint
        (:mod:`sims.campaign.closed_loop`).
    trial_patients, trial_sessions, trial_blocks : int
        Size of the closed-loop trial: patients (>= 2), sessions per patient, blocks per session.
    trial_seed : int or None
        Seed of the trial (its cohort stream is ``trial_seed + COHORT_SEED_OFFSET``); ``None``: ``seed``.
        It must give a stream disjoint from the campaign's and the shipped estimates' (checked).
    """

    episodes: int = 24
    blocks: int = 10
    block_duration: float = DESIGNS[DEFAULT_DESIGN].block_duration
    seed: int = 0
    exploration: Literal["random", "epsilon"] = "random"
    epsilon: float = 0.3
    presets: tuple[str, ...] = ("mild", "moderate", "severe")
    spread: float = 0.15
    eval_patients: int = 12
    etas: tuple[float, ...] = (0.0, 0.01, 0.03, 0.1, 0.3)
    eta_learned: float = 0.01
    prior: float = 1.0
    baseline_strategy: str = "active"
    simulator: Literal["mujoco", "model"] = "mujoco"
    spec: str | None = None
    record: bool = True
    retries: int = 1
    abstraction: Literal["nihss", "clinical"] = DEFAULT_DESIGN
    evaluate: tuple[str, ...] = ("episodes",)
    trial_patients: int = 12
    trial_sessions: int = 3
    trial_blocks: int = 12
    trial_seed: int | None = None

    def __post_init__(self) -> None:
        def integer(name: str, low: int) -> None:
            rules.Count(low).check(getattr(self, name), name, CampaignError)

        def number(name: str, low: float, high: float = math.inf, *, open_low: bool = False) -> None:
            value = getattr(self, name)
            ok = isinstance(value, int | float | np.floating) and not isinstance(value, bool) and math.isfinite(value)
            if not ok or not (value > low if open_low else value >= low) or value > high:
                bound = f"> {low:g}" if open_low else f">= {low:g}"
                raise CampaignError(f"{name}: expected a finite number {bound}, got {value!r}")

        integer("episodes", 1)
        integer("blocks", 1)
        integer("eval_patients", 2)
        rules.SEED.check(self.seed, "seed", CampaignError)
        integer("retries", 0)
        integer("trial_patients", 2)
        integer("trial_sessions", 1)
        integer("trial_blocks", 1)
        if self.trial_seed is not None:
            rules.SEED.check(self.trial_seed, "trial_seed", CampaignError)
        rules.BLOCK_DURATION_ANY.check(self.block_duration, "block_duration", CampaignError)
        number("epsilon", 0.0, 1.0)
        number("spread", 0.0)
        number("prior", 0.0)
        number("eta_learned", 0.0)
        if not self.presets or not all(isinstance(p, str) for p in self.presets):
            raise CampaignError(f"presets: expected one or more preset names, got {self.presets!r}")
        unknown = [p for p in self.presets if p not in PATIENTS]
        if unknown:
            raise CampaignError(f"presets: unknown {', '.join(unknown)} (known: {', '.join(PATIENTS)})")
        if not all(isinstance(e, int | float) and not isinstance(e, bool) and math.isfinite(e) for e in self.etas):
            raise CampaignError(f"etas: expected finite numbers, got {self.etas!r}")
        if self.exploration not in ("random", "epsilon"):
            raise CampaignError(f"exploration must be 'random' or 'epsilon', got {self.exploration!r}")
        if self.simulator not in ("mujoco", "model"):
            raise CampaignError(f"simulator must be 'mujoco' or 'model', got {self.simulator!r}")
        if self.abstraction not in ABSTRACTIONS:
            raise CampaignError(f"abstraction must be one of {', '.join(ABSTRACTIONS)}, got {self.abstraction!r}")
        if isinstance(self.evaluate, str) or not self.evaluate:
            raise CampaignError(f"evaluate: expected one or more of {', '.join(EVALUATIONS)}, got {self.evaluate!r}")
        bad = [e for e in self.evaluate if e not in EVALUATIONS]
        if bad or len(set(self.evaluate)) != len(self.evaluate):
            what = f"unknown {', '.join(map(repr, bad))}" if bad else "a value given twice"
            raise CampaignError(f"evaluate: {what} (expected one or more of {', '.join(EVALUATIONS)})")
        object.__setattr__(self, "evaluate", tuple(e for e in EVALUATIONS if e in self.evaluate))
        etas = tuple(sorted({float(e) for e in (*self.etas, self.eta_learned)}))
        if min(etas) < 0:
            raise CampaignError(f"etas must be >= 0, got {etas}")
        object.__setattr__(self, "etas", etas)
        object.__setattr__(self, "presets", tuple(self.presets))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()}


@dataclass(frozen=True, eq=False)
class CampaignResult:
    """What a campaign produced (also written to ``DIR/campaign.json`` and ``DIR/summary.md``).

    Attributes
    ----------
    directory : Path
    config : CampaignConfig
    outcomes : list of TaskOutcome
        Every exploration and evaluation task: ``ok``, ``skipped`` (finished in an earlier run) or ``failed``.
    transitions : pandas.DataFrame
        The exploration transitions the estimate used.
    estimate_path : Path
    report : dict
        The summary (see :func:`sims.campaign.report.write_campaign_report`).
    trial : dict or None
        The closed-loop trial's summary (``evaluate`` holds ``"trial"``), as in ``campaign.json``.
    """

    directory: Path
    config: CampaignConfig
    outcomes: list[TaskOutcome]
    transitions: pd.DataFrame
    estimate_path: Path
    report: dict[str, Any]
    trial: dict[str, Any] | None = None

    @property
    def failed(self) -> list[TaskOutcome]:
        """The tasks that failed for good."""
        return [o for o in self.outcomes if o.status == "failed"]
