"""Therapy policies of a virtual trial: what to do in the next block of a session.

A policy sees an :class:`Observation` (what a therapist knows at that moment: the session's
unassisted probe, the last block's kinematics, how tired the patient is, and the CaMDP's abstract
state of the last block) and returns a :class:`~sims.episode.decisions.Practice` (controller, strategy) or
:data:`~sims.episode.decisions.REST` (a supported rest in place of the block). Names, as on the command line
(:func:`parse_policy`):

=============================  ==========================================================================
``PATH.json``                  a CaMDP policy file (:func:`high_layer.policy_io.load_policy`), run as the
                               episode runs it: :class:`sims.schedules.PolicySchedule` on the abstract
                               state of :class:`sims.abstraction.Abstraction`
``fixed:CONTROLLER,STRATEGY``  always that pair (:class:`sims.schedules.FixedSchedule`)
``random``                     a uniformly random pair of the spec's actions every block
                               (:class:`sims.schedules.RandomSchedule`, seeded per patient)
``none``                       no therapy: probes only (spontaneous change)
``heuristic``                  the clinician heuristic :class:`ClinicianHeuristic` (rules below)
=============================  ==========================================================================

All policies are frozen and picklable (they travel to process-pool and Dask workers).
"""

from __future__ import annotations

import hashlib
import re
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, Protocol

import numpy as np

from high_layer.model import CaMDP
from low_layer.controllers import CONTROLLERS
from low_layer.patient.strategies import STRATEGIES
from sims.clinical.policy import ClinicalPolicyError, load_trial_policy
from sims.episode.actions import is_rest
from sims.episode.decisions import REST, Practice, Rest
from sims.options import parse_fixed
from sims.runtime.files import NotRegularFileError, sha256_file
from sims.schedules import FixedSchedule, PolicySchedule, RandomSchedule
from sims.trial.config import TrialError

__all__ = [
    "CONTROLLER_LADDER",
    "ClinicianHeuristic",
    "course_key",
    "LastBlock",
    "NoTherapy",
    "Observation",
    "ProbeView",
    "SchedulePolicy",
    "TrialPolicy",
    "parse_policy",
    "policy_file",
    "name_rater",
    "policy_key",
    "policy_rater",
]


@dataclass(frozen=True)
class ProbeView:
    """What the latest unassisted probe showed (:class:`low_layer.outcomes.probe_score.ProbeScore`).

    Attributes
    ----------
    fm_proxy : float
        Fugl-Meyer-like proxy, 0..66.
    nihss_motor_arm : int
        NIHSS item-5 estimate, 0 (no drift) .. 4 (no movement).
    rom_fraction : float
        Mean over joints of the active range of motion over the probe's target range, 0..1.
    """

    fm_proxy: float
    nihss_motor_arm: int
    rom_fraction: float


@dataclass(frozen=True)
class LastBlock:
    """The kinematics of the session's last practice block, as a therapist sees them.

    Attributes
    ----------
    controller, strategy : str
    status : str
        ``"ok"``, ``"safety_stop"`` or ``"diverged"``.
    tracking_error : float
        RMS of ``q - q_ref`` over the block, rad.
    """

    controller: str
    strategy: str
    status: str
    tracking_error: float


@dataclass(frozen=True)
class Observation:
    """What a policy knows before block ``block`` of session ``session``.

    Attributes
    ----------
    session, block : int
        0-based.
    abstract_state : (int, int, int)
        The CaMDP state ``(s0, ss, s1)``: the last practice block's rating, or at the start of a
        session ``Abstraction.initial_state`` of the session's probe NIHSS estimate.
    probe : ProbeView
        The probe at the start of this session.
    last : LastBlock or None
        The last practice block of this session (None before the first).
    fatigue : float
        Fatigued fraction ``MF`` of the 3CC-r model now, mean over the joints (what a patient
        reports as perceived exertion).
    """

    session: int
    block: int
    abstract_state: tuple[int, int, int]
    probe: ProbeView
    last: LastBlock | None
    fatigue: float


class TrialPolicy(Protocol):
    """Decides the next block of a session."""

    @property
    def practises(self) -> bool:
        """False for a policy that never runs a block (``none``)."""
        ...

    @property
    def observes(self) -> bool:
        """False for a policy whose choices ignore the session's probe (``fixed:``, ``random``, ``none``).

        A course that assesses only at set weeks (:mod:`sims.replication`) then needs no probe before
        its sessions.
        """
        ...

    def decide(self, obs: Observation, rng: np.random.Generator) -> Practice | Rest:
        """The next action."""
        ...

    def describe(self) -> dict[str, Any]:
        """JSON-able description (for ``trial.json`` and the recording)."""
        ...


@dataclass(frozen=True)
class NoTherapy:
    """``none``: no block is ever run; the patient is only probed (spontaneous change)."""

    practises: bool = field(default=False, init=False)
    observes: bool = field(default=False, init=False)

    def decide(self, obs: Observation, rng: np.random.Generator) -> Practice | Rest:
        """Never called by the course (``practises`` is False); a rest if it is."""
        return REST

    def describe(self) -> dict[str, Any]:
        """``{"policy": "none"}``."""
        return {"policy": "none"}


@dataclass(frozen=True)
class SchedulePolicy:
    """A :mod:`sims.schedules` schedule on the CaMDP's abstract state, as the episode runs it.

    Parameters
    ----------
    schedule : PolicySchedule, FixedSchedule or RandomSchedule
    spec : CaMDP
        Whose action labels name the strategies (``A0``) and controllers (``A1``).
    """

    schedule: Any
    spec: CaMDP
    practises: bool = field(default=True, init=False)

    @property
    def observes(self) -> bool:
        """True for a CaMDP policy file (it acts on the abstract state); False for fixed and random."""
        return not isinstance(self.schedule, FixedSchedule | RandomSchedule)

    def __post_init__(self) -> None:
        try:
            self.schedule.check(self.spec)
        except ValueError as exc:
            raise TrialError(f"policy: {exc}") from None

    def decide(self, obs: Observation, rng: np.random.Generator) -> Practice | Rest:
        """``(a0, a1) = schedule.choose(abstract_state)`` as (strategy, controller) names."""
        a0, a1 = self.schedule.choose(obs.abstract_state, obs.block, rng, self.spec)
        if is_rest(self.spec.labels.A0[int(a0)]):  # the clinical spec's supported rest (sims.clinical)
            return REST
        return Practice(self.spec.labels.A1[int(a1)], self.spec.labels.A0[int(a0)])

    def describe(self) -> dict[str, Any]:
        """The schedule's description."""
        return self.schedule.describe()


#: The heuristic's assistance ladder, from most to least help (``resistive`` makes reaching harder).
CONTROLLER_LADDER: Final = ("passive_tracking", "assist_as_needed", "transparent", "resistive")


@dataclass(frozen=True)
class ClinicianHeuristic:
    """The clinician heuristic: assist as needed, rest when tiring, challenge the able.

    Rules, in order (every constant is fixed before any comparison; reasons in the README,
    "Virtual trials"):

    1. **Rest when tiring**: if the patient's fatigued fraction is at least ``rest_fatigue``, a
       supported rest in place of the block (exhausted practice is worth less and fatigue raises
       compensation; a therapist pauses before exhaustion).
    2. **Always active**: the patient is always asked to try (strategy ``active``); for a patient
       who can move, the robot never moves a passive arm (passive movement alone does not drive
       recovery, Hogan et al. 2006; Lo et al. 2010 used active, assist-as-needed robot therapy).
    3. **Starting assistance from the session's unassisted probe** (NIHSS item 5 estimate): no
       movement (4) -> ``passive_tracking`` (the patient tries, the robot completes the movement);
       2-3 (cannot hold against gravity) -> ``assist_as_needed``; 1 (drifts) -> ``transparent``;
       0 (holds, reaches) -> ``resistive``.
    4. **Challenge point within the session** (Guadagnoli & Lee 2004; assist-as-needed, Emken et al.
       2007, Wolbrecht et al. 2008): after each block, one step down the ladder
       :data:`CONTROLLER_LADDER` (more help) if the block ended in a safety stop or its RMS
       tracking error exceeded ``too_hard``; one step up (less help, then resistance) if the error
       was below ``too_easy``; else the same. A patient who can move (NIHSS < 4) never goes below
       ``assist_as_needed``; ``resistive`` only for a patient whose probe shows little deficit
       (NIHSS <= ``resist_nihss``).

    Parameters
    ----------
    rest_fatigue : float
        0.20: in the middle of the abstraction's "tiring" band (0.10-0.25).
    too_hard : float
        0.25 rad of RMS error: where a reach is clearly off its target (the abstraction's scale).
    too_easy : float
        0.10 rad: as accurate as passive guidance of a limp arm (nothing left to correct).
    resist_nihss : int
        1.
    """

    rest_fatigue: float = 0.20
    too_hard: float = 0.25
    too_easy: float = 0.10
    resist_nihss: int = 1
    practises: bool = field(default=True, init=False)
    observes: bool = field(default=True, init=False)

    def _start(self, probe: ProbeView) -> int:
        return {4: 0, 3: 1, 2: 1, 1: 2}.get(int(probe.nihss_motor_arm), 3)

    def _bounds(self, probe: ProbeView) -> tuple[int, int]:
        lo = 0 if probe.nihss_motor_arm >= 4 else 1
        hi = 3 if probe.nihss_motor_arm <= self.resist_nihss else 2
        return lo, hi

    def decide(self, obs: Observation, rng: np.random.Generator) -> Practice | Rest:
        """Apply rules 1-4."""
        if obs.fatigue >= self.rest_fatigue:
            return REST
        lo, hi = self._bounds(obs.probe)
        last = obs.last
        if last is None or last.controller not in CONTROLLER_LADDER:
            level = self._start(obs.probe)
        else:
            level = CONTROLLER_LADDER.index(last.controller)
            if last.status != "ok" or last.tracking_error > self.too_hard:
                level -= 1
            elif last.tracking_error < self.too_easy:
                level += 1
        level = min(max(level, lo), hi)
        return Practice(CONTROLLER_LADDER[level], "active")

    def describe(self) -> dict[str, Any]:
        """The rule constants."""
        return {
            "policy": "heuristic",
            "rest_fatigue": self.rest_fatigue,
            "too_hard": self.too_hard,
            "too_easy": self.too_easy,
            "resist_nihss": self.resist_nihss,
            "ladder": list(CONTROLLER_LADDER),
        }


def parse_policy(name: str, spec: CaMDP) -> TrialPolicy:
    """The policy a command-line name stands for.

    Parameters
    ----------
    name : str
        ``none``, ``heuristic``, ``random``, ``fixed:CONTROLLER,STRATEGY`` or a path to a policy
        JSON file.
    spec : CaMDP
        Its action labels name the controllers and strategies of file, fixed and random policies.

    Raises
    ------
    TrialError
        Unknown name, a malformed ``fixed:``, or a policy file that does not fit the spec.
    """
    if name == "none":
        return NoTherapy()
    if name == "heuristic":
        return ClinicianHeuristic()
    if name == "random":
        return SchedulePolicy(RandomSchedule(), spec)
    if name.startswith("fixed:"):
        controller, strategy = parse_fixed(name, controllers=spec.labels.A1, strategies=spec.labels.A0,
                                           name="--policies", error=TrialError, known_controllers=CONTROLLERS,
                                           known_strategies=STRATEGIES)  # fmt: skip
        try:
            return SchedulePolicy(FixedSchedule(controller, strategy), spec)
        except TrialError as exc:
            raise TrialError(f"--policies {name!r}: {str(exc).removeprefix('policy: ')}") from None
    if name.startswith("clinical:"):  # a clinical CaMDP policy file (sims.clinical.policy)
        try:
            return load_trial_policy(name[len("clinical:") :])
        except ClinicalPolicyError as exc:
            raise TrialError(f"--policies {name!r}: {exc}") from None
    path = Path(name)
    if path.suffix.lower() == ".json" or path.exists():
        if not path.is_file():
            raise TrialError(f"--policies {name!r}: no such policy file")
        try:
            return SchedulePolicy(PolicySchedule.from_file(path, spec), spec)
        except TrialError:
            raise
        except ValueError as exc:
            raise TrialError(f"--policies {name!r}: {exc}") from None
    raise TrialError(
        f"--policies {name!r}: unknown; expected none, heuristic, random, fixed:CONTROLLER,STRATEGY, clinical:FILE "
        "or a policy .json file"
    )


def policy_file(name: str) -> Path | None:
    """The file a policy name reads (``PATH.json``, ``clinical:PATH``), or None for a built-in policy.

    A trial records the content digest of every such file, so that a resume with a changed file is
    refused (:mod:`sims.runtime.directory`).
    """
    if name in ("none", "heuristic", "random") or name.startswith("fixed:"):
        return None
    if name.startswith("clinical:"):
        return Path(name[len("clinical:") :])
    return Path(name)


def name_rater(name: str) -> int:
    """The rater's stream of a policy known by its name alone: ``crc32`` of the name."""
    return zlib.crc32(name.encode())


def policy_rater(name: str) -> int:
    """The rater's stream of a policy: what its arm's rated FM-UE error is drawn from (with the probe seed).

    ``crc32`` of the name for a built-in policy (or a name that reads no file), and of the SHA-256 of
    the file's *content* for a policy file, so that the same file named by another path (relative,
    absolute, through a link) is rated the same. The trial computes it once, before any course runs
    (:class:`~sims.trial.course.CourseTask` ``rater``): a worker never reads the file again.

    Raises
    ------
    TrialError
        If the name reads a path that exists but is not a regular file.
    """
    path = policy_file(name)
    if path is None or not path.exists():
        return name_rater(name)
    try:
        digest = sha256_file(path, what="policy file")
    except NotRegularFileError as exc:
        raise TrialError(f"--policies {name!r}: {exc}") from None
    return zlib.crc32(f"sha256:{digest}".encode())


def policy_key(name: str) -> str:
    """A short, stable, file-name-safe key for a policy name (task keys and file names)."""
    if name.startswith("fixed:"):
        return "fixed-" + re.sub(r"[^A-Za-z0-9_]+", "-", name[6:])
    if name in ("none", "heuristic", "random"):
        return name
    stem = re.sub(r"[^A-Za-z0-9_]+", "-", Path(name).stem)[:24] or "policy"
    return f"file-{stem}-{hashlib.sha1(name.encode()).hexdigest()[:6]}"


def course_key(policy: str, index: int) -> str:
    """Task key (and result path under ``DIR/results``) of course ``index`` of ``policy``."""
    return f"course/{policy_key(policy)}/{index:04d}"
