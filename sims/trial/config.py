"""The configuration of a virtual clinical trial: cohort x policies x sessions x blocks, paired by seed.

A trial gives every policy the same virtual patients with the same seeds (a paired design): patient
``k`` (its body, impairment and recovery parameters), every block's motor-noise seed and every
probe's seed depend only on ``(seed, k, session, block)``, never on the policy. The cohort is drawn
from a seed stream of its own (:data:`COHORT_SEED_OFFSET` away from the campaign's exploration and
evaluation cohorts), so a trial judges policies on patients no estimate has seen.

What one simulated block stands for: a clinical session of robot therapy is about one hour with
about 1000 movements (Lo et al. 2010, NEJM 362:1772: 36 one-hour sessions of ~1024 movements). The
default :data:`SESSION_PRACTICE` of 2048 s is that many reaches of the default exercise (one reach
per 2 s), spread over the session's blocks: each simulated block of ``block_duration`` s is the dose
of ``SESSION_PRACTICE / blocks`` s of the same practice (``represents`` of
:func:`low_layer.patient.recovery.dose.practice_from_block`). Between blocks the arm rests supported
for :data:`REST_BETWEEN_BLOCKS` s (a 1 min pause between sets); sessions are a day apart.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Final

from low_layer.model import ARMS, BUILT_IN_ARMS
from sims import options as rules
from sims.designs import DEFAULT_DESIGN, DESIGNS
from sims.errors import SimsError
from sims.trial.endpoints import DEFAULT_ENDPOINT, EndpointError, endpoint

__all__ = [
    "COHORT_SEED_OFFSET",
    "HOURS_BETWEEN_SESSIONS",
    "REST_BETWEEN_BLOCKS",
    "SESSION_PRACTICE",
    "TrialConfig",
    "TrialError",
]

#: Offset of the trial cohort's seed stream from the campaign's (exploration uses ``seed``, the
#: campaign's evaluation ``seed + 1_000_003``): trial patients are never those an estimate saw.
COHORT_SEED_OFFSET: Final = 2_000_003
#: Seconds of practice one session stands for: ~1024 reaches of 2 s (Lo et al. 2010).
SESSION_PRACTICE: Final = 2048.0
#: Supported rest between two blocks of a session, s: the default design's (a 1 min pause between sets).
REST_BETWEEN_BLOCKS: Final = DESIGNS[DEFAULT_DESIGN].rest_between_blocks
#: Time from one session to the next (daily sessions), h.
HOURS_BETWEEN_SESSIONS: Final = 24.0


class TrialError(SimsError):
    """A trial cannot be configured, started or resumed; the message names what is wrong."""


@dataclass(frozen=True)
class TrialConfig:
    """Everything that defines a trial (stored in the manifest; ``resume`` requires the same).

    Parameters
    ----------
    patients : int
        Cohort size, >= 2 (patient ``k`` scatters around ``presets[k % len(presets)]``).
    sessions : int
        Therapy sessions per patient, >= 1.
    blocks : int
        Blocks per session, >= 1.
    policies : tuple of str
        Policy names (:func:`sims.trial.policies.parse_policy`): a policy JSON path,
        ``fixed:CONTROLLER,STRATEGY``, ``random``, ``none`` or ``heuristic``; at least one, unique.
    block_duration : float
        Simulated seconds per block, > 0 and <= :data:`sims.options.MAX_BLOCK_DURATION`
        (``camdp trial`` takes :data:`sims.options.BLOCK_DURATION`).
    seed : int
        Seed of the cohort and of every block and probe, >= 0.
    presets : tuple of str
        Patient presets of the cohort.
    spread : float
        SD of the log-normal scatter of each patient's parameters around its preset.
    session_practice : float
        Seconds of practice a session stands for (:data:`SESSION_PRACTICE`), > 0.
    rest_between_blocks : float
        Supported rest between blocks, s, >= 0.
    hours_between_sessions : float
        h, > 0.
    spec : str or None
        CaMDP spec whose labels and abstraction the CaMDP, fixed and random policies use; ``None``
        for the default design's (:data:`sims.designs.DEFAULT_DESIGN <sims.designs.table.DEFAULT_DESIGN>`, the clinical
        spec).
    retries : int
        Extra attempts of a failed course.
    days_since_stroke : (float, float) or None
        Range of the time since stroke at entry, days (every patient's drawn uniformly in it); None:
        the parameter card's (chronic, 180-3650 days). ``(14, 30)`` gives a subacute cohort.
    uncertainty : int
        Physiology draws of a robust trial, 0 (off: every patient from the card's distributions as
        written) or 2 to :data:`sims.options.MAX_UNCERTAINTY`: the trial is repeated over that many
        draws of the population parameters (:func:`low_layer.patient.recovery.population.physiology_draw`),
        ``patients`` new patients nested in each (:func:`sims.trial.runner.trial_patient`), and the
        report gains the robust comparisons of :mod:`sims.trial.robust`.
    arm : str
        The arm-exo model every block, rest and probe runs on (:data:`low_layer.model.ARMS`):
        ``"arm_exo"`` (planar, the default) or ``"arm4"`` (the four-joint 3D arm).
    endpoint : str
        The primary endpoint, a name in :data:`sims.trial.endpoints.ENDPOINTS` (default
        ``fm_proxy_change``).
    """

    patients: int = 20
    sessions: int = 10
    blocks: int = 12
    policies: tuple[str, ...] = ("heuristic", "fixed:assist_as_needed,active", "none")
    block_duration: float = DESIGNS[DEFAULT_DESIGN].block_duration
    seed: int = 0
    presets: tuple[str, ...] = ("mild", "moderate", "severe")
    spread: float = 0.15
    session_practice: float = SESSION_PRACTICE
    rest_between_blocks: float = REST_BETWEEN_BLOCKS
    hours_between_sessions: float = HOURS_BETWEEN_SESSIONS
    spec: str | None = None
    retries: int = 1
    days_since_stroke: tuple[float, float] | None = None
    uncertainty: int = 0
    arm: str = "arm_exo"
    endpoint: str = DEFAULT_ENDPOINT

    def __post_init__(self) -> None:
        for name, rule in (
            ("patients", rules.Count(2)),
            ("sessions", rules.Count(1)),
            ("blocks", rules.Count(1)),
            ("seed", rules.SEED),
            ("retries", rules.Count(0)),
        ):
            object.__setattr__(self, name, rule.check(getattr(self, name), f"TrialConfig.{name}", TrialError))
        for name, num in (
            ("block_duration", rules.BLOCK_DURATION_ANY),
            ("spread", rules.Number(0.0)),
            ("session_practice", rules.SESSION_PRACTICE),
            ("rest_between_blocks", rules.REST),
            ("hours_between_sessions", rules.HOURS_BETWEEN),
        ):
            object.__setattr__(self, name, num.check(getattr(self, name), f"TrialConfig.{name}", TrialError))
        if isinstance(self.policies, str):
            raise TrialError("TrialConfig.policies: expected a sequence of policy names, got one string")
        policies = tuple(str(p) for p in self.policies)
        if not policies:
            raise TrialError("TrialConfig.policies: at least one policy is needed")
        dupes = sorted({p for p in policies if policies.count(p) > 1})
        if dupes:
            raise TrialError(f"TrialConfig.policies: {', '.join(dupes)} given more than once")
        object.__setattr__(self, "policies", policies)
        presets = tuple(str(p) for p in self.presets)
        if not presets:
            raise TrialError("TrialConfig.presets: at least one preset is needed")
        object.__setattr__(self, "presets", presets)
        if self.days_since_stroke is not None:
            days = self.days_since_stroke
            if isinstance(days, str) or len(days) != 2:
                raise TrialError(f"TrialConfig.days_since_stroke: expected (low, high) days, got {days!r}")
            lo = rules.Number(0.0, 36500.0, what="days").check(days[0], "--days-since-stroke", TrialError)
            hi = rules.Number(lo, 36500.0, what="days").check(days[1], "--days-since-stroke", TrialError)
            object.__setattr__(self, "days_since_stroke", (lo, hi))
        rules.check_study_arm(self.arm, "TrialConfig.arm", TrialError, built_in=BUILT_IN_ARMS, registered=ARMS)
        try:  # a name in the registry, given by the probe this arm runs
            endpoint(self.endpoint).check_probe("planar" if ARMS[self.arm].closed_form else "3d")
        except EndpointError as exc:
            raise TrialError(str(exc)) from None
        if self.uncertainty != 0 or isinstance(self.uncertainty, bool):
            object.__setattr__(
                self, "uncertainty", rules.UNCERTAINTY.check(self.uncertainty, "--uncertainty", TrialError)
            )
            if not endpoint(self.endpoint).fm_scale:
                raise TrialError(
                    f"--uncertainty: the robust conclusions judge differences against the FM-UE's MCID, and the "
                    f"endpoint {self.endpoint!r} is not on the FM-UE scale (use fm_proxy_change, fm_ue_true_change "
                    "or fm_ue_change)"
                )

    @property
    def represents(self) -> float:
        """Seconds of practice one simulated block stands for, ``session_practice / blocks``."""
        return self.session_practice / self.blocks

    @property
    def draws(self) -> int:
        """Physiology draws the trial runs over: ``uncertainty``, or 1 (the card as written) when it is 0."""
        return max(1, self.uncertainty)

    @property
    def cohort_size(self) -> int:
        """Patients per policy over all draws, ``patients * draws`` (course index ``j = d * patients + k``)."""
        return self.patients * self.draws

    @property
    def cohort_seed(self) -> int:
        """Seed of the trial's cohort stream, ``seed + COHORT_SEED_OFFSET``."""
        return self.seed + COHORT_SEED_OFFSET

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (tuples as lists)."""
        out = {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()}
        if self.days_since_stroke is None:  # a trial of the card's cohort keeps the manifest it always had
            del out["days_since_stroke"]
        if not self.uncertainty:  # nor does a trial without physiology draws
            del out["uncertainty"]
        if self.arm == "arm_exo":  # nor one on the planar arm
            del out["arm"]
        if self.endpoint == DEFAULT_ENDPOINT:  # nor one with the default endpoint
            del out["endpoint"]
        return out
