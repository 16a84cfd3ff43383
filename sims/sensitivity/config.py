"""What defines a sensitivity study (stored in its manifest; ``--resume`` requires the same).

The *question* is a contrast of two therapy policies on a small virtual cohort: the mean over the
patients of the change of the error-free FM-UE (``fm_ue_true`` of the post-course probe minus the
baseline probe's) under policy A minus the same under policy B. The error-free score, not the rated
one: the rated FM-UE adds the rater's error (new per arm and assessment) and rounds to whole points,
so it would make the question a step function of the parameters with noise that is no physiology;
what a sensitivity analysis asks is how the *true* effect depends on the uncertain physiology.

With a **protocol** (``--protocol FILE``, a replication protocol, :mod:`sims.replication.protocol`)
the same contrast is asked on that trial's patients and calendar instead of the trial cohort's:
every patient is screened to the protocol's inclusion (its baseline FM-UE range and time since
stroke), and both policies run on one arm's schedule (its sessions, sessions per week, start week
and practice per session: :class:`SensitivityConfig.protocol_arm <sims.sensitivity.config.SensitivityConfig>`, by
default the first arm with therapy sessions); the answer is the change of the error-free FM-UE from baseline to the
protocol's last assessment week.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Final

from low_layer.patient.recovery.population import NOT_PHYSIOLOGY, physiology_names
from sims import options as rules
from sims.errors import SimsError
from sims.replication.protocol import Protocol, ProtocolError, load_protocol
from sims.trial.config import TrialConfig

__all__ = ["METHODS", "SUBGROUPS", "SensitivityConfig", "SensitivityError"]

#: Methods of ``--method``.
METHODS: Final = ("morris", "sobol")
#: Severity subgroups of ``--subgroup`` (the trial's patient presets).
SUBGROUPS: Final = ("mild", "moderate", "severe")


class SensitivityError(SimsError):
    """A sensitivity study cannot be configured, started or resumed; the message names what is wrong."""


def _power_of_two(n: int) -> bool:
    return n >= 1 and n & (n - 1) == 0


@dataclass(frozen=True)
class SensitivityConfig:
    """Everything that defines a sensitivity study.

    Parameters
    ----------
    policies : tuple of (str, str)
        Policies A and B (:func:`sims.trial.policies.parse_policy` names); the question is A minus B.
    method : str
        ``"morris"`` (screening: ``budget`` trajectories of ``D + 1`` samples) or ``"sobol"``
        (``budget`` base samples, a power of 2, Saltelli's scheme: ``budget (D + 2)`` samples).
    budget : int
        See ``method``.
    patients : int
        Cohort size, >= 2 (the same patients, with the same seeds, at every parameter sample).
    sessions, blocks : int
        Sessions per course and blocks per session.
    block_duration : float
        Simulated seconds per block.
    subgroup : str or None
        ``mild``, ``moderate`` or ``severe``: every patient of that preset; None: the three in turn.
    parameters : tuple of str
        Short ``[recovery]`` names of the card's entries to vary (default: every physiology entry,
        :func:`low_layer.patient.recovery.population.physiology_names`).
    seed : int
        Seed of the cohort, of every block and probe, of the design and of the bootstrap.
    levels : int
        Morris grid levels (even, >= 2).
    resamples : int
        Bootstrap resamples of the intervals.
    retries : int
        Extra attempts of a failed course.
    protocol : str or None
        A replication protocol (a TOML file, or a shipped one's name such as ``lo2010``): the question
        on its population and one arm's calendar (module docstring). With it, ``sessions`` is the
        protocol's and ``blocks`` the simulated blocks per session; ``subgroup`` must be None.
    protocol_arm : str or None
        The arm whose schedule both policies follow (default: the protocol's first arm with sessions).
    """

    policies: tuple[str, ...]
    method: str
    budget: int
    patients: int = 10
    sessions: int = 2
    blocks: int = 4
    block_duration: float = TrialConfig.block_duration
    subgroup: str | None = None
    parameters: tuple[str, ...] = ()
    seed: int = 0
    levels: int = 4
    resamples: int = 1000
    retries: int = 1
    protocol: str | None = None
    protocol_arm: str | None = None

    def __post_init__(self) -> None:
        err = SensitivityError
        if isinstance(self.policies, str) or len(tuple(self.policies)) != 2:
            raise err(f"--policies: expected two policies A B (the question is A minus B), got {self.policies!r}")
        a, b = (str(p) for p in self.policies)
        if a == b:
            raise err(f"--policies: A and B are the same policy {a!r}; compare two different ones")
        object.__setattr__(self, "policies", (a, b))
        if self.method not in METHODS:
            raise err(f"--method: expected one of {', '.join(METHODS)}, got {self.method!r}")
        object.__setattr__(self, "budget", rules.Count(2).check(self.budget, "--budget", err))
        if self.method == "sobol" and not _power_of_two(self.budget):
            raise err(f"--budget: Sobol' sampling needs a power of 2 (e.g. 8, 16, 64), got {self.budget}")
        for name, rule in (("patients", rules.Count(2)), ("sessions", rules.Count(1)), ("blocks", rules.Count(1)),
                           ("seed", rules.SEED), ("resamples", rules.Count(10)), ("retries", rules.Count(0)),
                           ("levels", rules.Count(2, 20))):  # fmt: skip
            object.__setattr__(self, name, rule.check(getattr(self, name), f"--{name}", err))
        if self.levels % 2:
            raise err(f"--levels: Morris needs an even number of levels, got {self.levels}")
        object.__setattr__(
            self, "block_duration", rules.BLOCK_DURATION_ANY.check(self.block_duration, "--block-duration", err)
        )
        if self.subgroup is not None and self.subgroup not in SUBGROUPS:
            raise err(f"--subgroup: expected one of {', '.join(SUBGROUPS)}, got {self.subgroup!r}")
        known = physiology_names()
        names = tuple(str(n).removeprefix("recovery.") for n in self.parameters) or known
        for name in names:
            if name in NOT_PHYSIOLOGY:
                raise err(f"--parameters: {name} is not a physiology parameter ({NOT_PHYSIOLOGY[name]})")
            if name not in known:
                raise err(f"--parameters: {name!r} is not a distributed recovery entry (one of {', '.join(known)})")
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise err(f"--parameters: {dupes[0]} given more than once")
        object.__setattr__(self, "parameters", names)
        if self.protocol is not None:
            if not isinstance(self.protocol, str) or not self.protocol.strip():
                raise err(f"--protocol: expected a protocol file or a shipped protocol's name, got {self.protocol!r}")
            if self.subgroup is not None:
                raise err("--subgroup: not with --protocol (the protocol's inclusion range is the population)")
            self.schedule()  # the file, and the arm, are checked before anything runs
        elif self.protocol_arm is not None:
            raise err("--protocol-arm: only with --protocol")

    def trial_config(self) -> TrialConfig:
        """The trial configuration every course runs with (its seeds: the cohort's and every block's)."""
        presets = (self.subgroup,) if self.subgroup else TrialConfig.presets
        return TrialConfig(patients=self.patients, sessions=self.sessions, blocks=self.blocks,
                           policies=self.policies, block_duration=self.block_duration, seed=self.seed,
                           presets=presets, retries=self.retries)  # fmt: skip

    def schedule(self) -> tuple[Protocol, int]:
        """The protocol and the index of the arm whose calendar the courses follow (``protocol`` set).

        Raises
        ------
        SensitivityError
            ``protocol`` is None, its file cannot be read (the protocol's own message), or the arm is
            unknown or has no therapy sessions.
        """
        if self.protocol is None:
            raise SensitivityError("this study has no --protocol")
        try:
            protocol = load_protocol(self.protocol)
        except ProtocolError as exc:
            raise SensitivityError(f"--protocol: {exc}") from None
        names = [a.name for a in protocol.arms]
        with_sessions = [i for i, a in enumerate(protocol.arms) if a.sessions > 0 and a.therapy != "none"]
        if self.protocol_arm is None:
            if not with_sessions:
                raise SensitivityError(f"--protocol: {protocol.path}: no arm has therapy sessions")
            return protocol, with_sessions[0]
        if self.protocol_arm not in names:
            raise SensitivityError(f"--protocol-arm: {protocol.path} has no arm {self.protocol_arm!r} "
                                   f"(its arms: {', '.join(names)})")  # fmt: skip
        index = names.index(self.protocol_arm)
        if index not in with_sessions:
            raise SensitivityError(f"--protocol-arm: arm {self.protocol_arm!r} of {protocol.path} has no therapy "
                                   "sessions to follow")  # fmt: skip
        return protocol, index

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (tuples as lists; ``protocol`` and ``protocol_arm`` only when set)."""
        out = {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()}
        for key in ("protocol", "protocol_arm"):  # a study without them keeps the manifest of earlier versions
            if out[key] is None:
                del out[key]
        return out
