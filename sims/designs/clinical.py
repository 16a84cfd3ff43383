"""A CaMDP abstraction grounded in clinical measures (issue 14).

The second implementation of the interface of :class:`sims.abstraction.Abstraction`
(``state_shape``, ``state_labels()``, ``initial_state(nihss)``, ``features``, ``rate``,
``__call__(block_result) -> AbstractOutcome``).

What the old abstraction got wrong and what replaces it:

- **Impairment is rated from the unassisted probe**, never from the therapy's assisted block
  (:func:`low_layer.probe.run_probe`, Fugl-Meyer-like 0-66 proxy). It is a slow state: constant
  within a session, re-rated by the next session's probe. It is the patient's severity, and it is
  in the *shared* factor, so both agents' policies see it.
- **Participation is the patient's own contribution**: the patient's share of the positive
  mechanical work on the joints times the movement made along the reference
  (:func:`low_layer.patient.recovery.dose.practice_from_block`), not the motor-torque share (which
  counts the exo holding up its own links).
- **Assistance level is the robot's state** (mean of ``trace.assistance``).
- **Fatigue is shared**, not patient-only: the fatigue a block adds depends on the controller as
  much as on the patient (``benchmarks/causal_structure.py`` measures it; the old abstraction's
  patient-only fatigue factor is flagged by :mod:`high_layer.estimation.independence`).

==========  ======  ==========================================================  ==========================
factor      values  computed from                                               default thresholds
==========  ======  ==========================================================  ==========================
``S0``      0..2    patient: participation ``w = share * progress`` of the      ``w < 0.15`` none,
                    block (mean over the joints)                                ``< 0.5`` partial, else full
``Ss``      0..8    shared: ``3 * impairment + fatigue``; impairment from the   FM-proxy ``>= 48`` mild,
                    probe's FM proxy (0 mild, 1 moderate, 2 severe); fatigue    ``>= 32`` moderate, else
                    from ``MF`` at the end of the block (0 fresh, 1 tiring, 2   severe; ``MF < 0.03``
                    fatigued)                                                   fresh, ``< 0.08`` tiring
``S1``      0..2    robot: mean assistance level of the controller over the     ``< 0.2`` none, ``< 0.6``
                    block (0 transparent/resistive, 1 passive tracking)         partial, else full
==========  ======  ==========================================================  ==========================

Reasons for the thresholds:

- Impairment: the FMA-UE bands of Hoonhorst et al. 2015 (Arch Phys Med Rehabil 96:1845), which tie
  the score to arm function 6 months after stroke: 0-31 no or poor dexterity (severe), 32-47
  limited (moderate), 48-66 notable or full (mild). On the probe the presets score 58 (mild),
  42 (moderate) and 18 (severe), inside their bands with room for the cohort's spread. On ``arm4``
  the 3D probe's item total is read, not its continuous proxy (:meth:`ClinicalAbstraction.with_probe`):
  66.0, 53.1 and 30.5, so arm4's moderate preset falls in the mild band (its items are easier to
  reach than the planar probe's measures; a known limitation). Without a probe the NIHSS item-5 score stands in (0-1
  mild, 2 moderate, 3-4 severe: the presets' scores).
- Fatigue: the 3CC-r fatigued fraction ``MF``. The recovery model discounts practice by
  ``(1 - MF)^3`` (``low_layer.patient.recovery``): ``MF = 0.03`` costs 9 % of a block's learning,
  ``MF = 0.08`` 22 % ("fatigued"). In a trial's sessions (10 s blocks, 60 s supported rest between
  blocks) fatigue stays low: measured on exploration sessions (``benchmarks/causal_structure.py``),
  an unassisted active block of a moderate or severe patient ends at ``MF`` 0.034-0.05, an
  assist-as-needed block at 0.024-0.027, passive tracking at 0.014-0.016, and the rest brings it
  back under 0.02; so 0.03 is where the controller's effect on fatigue shows, and 0.08 is reached
  only by runs of unassisted practice without the between-block rest.
- Participation: ``w`` is what the recovery model counts as active practice. Under passive tracking
  of a relaxed arm ``w`` stays near 0 (the cuffs do all the work), an unassisted moderate patient
  reaches ``w`` of about 0.6-0.9; 0.15 separates "the robot moved the arm" from "the patient took
  part", 0.5 "the patient did most of the work".
- Assistance: 0.2 and 0.6 separate a transparent robot, partial assist-as-needed support and full
  guidance (the level is 0 for transparent and resistive, 1 for passive tracking).

Rewards (each in ``[floor, 1]``, ``floor = 0.05``, so the product rule of Definition 1 keeps its
meaning: all components positive and bounded, and the product is an *and* of the conditions of
recovery, as the recovery model's learning signal ``share * progress * phi(e) * (1 - MF)^k`` is):

- ``r0`` (patient): participation ``w`` (active practice; slacking and passive movement of a limp
  arm score low: Hogan et al. 2006, Emken et al. 2007);
- ``rs`` (shared): challenge times freshness, ``phi(e) * (1 - MF)^3`` with
  ``phi(e) = (e / e*) exp(1 - e / e*)``, ``e* = 0.2 rad`` (the challenge point of Guadagnoli & Lee
  2004: an error large enough to learn from, small enough to succeed; the same optimum as the
  recovery model's ``challenge_error``); 0 (the floor) after a safety stop;
- ``r1`` (robot): assistance only as needed, ``1 - assist_cost * level`` with ``assist_cost = 0.1``
  (Emken et al. 2007 and Wolbrecht et al. 2008: the robot minimises error *plus* a weighted cost
  of its own assistance, which is what makes assistance decay when it is not needed). The weight
  is small, a tie-breaker: full assistance pays whenever it raises the rest of the reward by more
  than 1 / 0.9 = 11 %; the recovery model itself has no cost of assistance beyond the slacking
  and lost error it causes, which ``r0`` and ``rs`` already count.

Every reward is ``floor + (1 - floor) * score``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from low_layer import PATIENTS
from low_layer.patient.recovery.dose import practice_from_block
from low_layer.probe import run_probe
from sims.abstraction import AbstractOutcome, band, finite_or

__all__ = [
    "FATIGUE_LABELS",
    "IMPAIRMENT_LABELS",
    "PARTICIPATION_LABELS",
    "ASSISTANCE_LABELS",
    "SHARED_LABELS",
    "ClinicalAbstraction",
    "ClinicalAbstractionError",
    "challenge",
    "impairment_from_fm",
    "preset_probe_fm",
]

PARTICIPATION_LABELS: Final = ("no participation", "partial participation", "full participation")
IMPAIRMENT_LABELS: Final = ("mild", "moderate", "severe")
FATIGUE_LABELS: Final = ("fresh", "tiring", "fatigued")
SHARED_LABELS: Final = tuple(f"{i}, {f}" for i in IMPAIRMENT_LABELS for f in FATIGUE_LABELS)
ASSISTANCE_LABELS: Final = ("no assistance", "partial assistance", "full assistance")

#: Seed of the probe that rates a preset when no probe score is given (disjoint from block seeds of
#: estimation and trials, which start at 0 and at the trial's own offsets).
PRESET_PROBE_SEED: Final = 7_000_001


class ClinicalAbstractionError(ValueError):
    """Bad threshold or input to :class:`ClinicalAbstraction`; the message names it."""


def challenge(error: float | np.ndarray, optimum: float) -> Any:
    """Challenge-point score ``phi(e) = (e / e*) exp(1 - e / e*)``: 1 at ``e = e*``, 0 at 0, falls beyond.

    Parameters
    ----------
    error : float or ndarray
        Experienced RMS tracking error, rad, >= 0.
    optimum : float
        ``e*``, rad, > 0.
    """
    ratio = np.asarray(error, dtype=np.float64) / optimum
    return ratio * np.exp(1.0 - ratio)


def impairment_from_fm(fm: float, edges: tuple[float, float] = (32.0, 48.0)) -> int:
    """Impairment class of a Fugl-Meyer(-like) upper-extremity score: 0 mild, 1 moderate, 2 severe.

    Parameters
    ----------
    fm : float
        Score on the 0-66 scale.
    edges : (float, float)
        Lowest scores of "moderate" and "mild" (Hoonhorst et al. 2015: 32 and 48).
    """
    fm = float(fm)
    if not np.isfinite(fm) or not 0.0 <= fm <= 66.0:
        raise ClinicalAbstractionError(f"fm: expected a Fugl-Meyer-like score in [0, 66], got {fm!r}")
    return 0 if fm >= edges[1] else (1 if fm >= edges[0] else 2)


@functools.lru_cache(maxsize=16)
def preset_probe_fm(preset: str) -> float:
    """The FM proxy of a patient preset's unassisted probe (fresh, seed :data:`PRESET_PROBE_SEED`), cached."""
    return float(run_probe(preset, None, seed=PRESET_PROBE_SEED).fm_proxy)


@dataclass(frozen=True)
class ClinicalAbstraction:
    """Clinical abstraction (see the module docstring for the table, the rewards and the reasons).

    Parameters
    ----------
    impairment : int, optional
        The patient's impairment class for this session (0 mild, 1 moderate, 2 severe), as rated by
        the session's probe (:meth:`with_probe`). ``None``: a preset patient is rated by its own
        cached probe (:func:`preset_probe_fm`), else :meth:`initial_state`'s NIHSS score is used.
    fm_edges : (float, float)
        Lowest FM-proxy scores of "moderate" and "mild".
    fatigue_edges : (float, float)
        ``MF`` at which fatigue passes from fresh to tiring and tiring to fatigued.
    participation_edges : (float, float)
        Participation ``w`` at which ``S0`` passes from none to partial and partial to full.
    assistance_edges : (float, float)
        Mean assistance level at which ``S1`` passes from none to partial and partial to full.
    challenge_error : float
        ``e*``, rad.
    fatigue_exponent : float
        ``k`` of the freshness term ``(1 - MF)^k``.
    assist_cost : float
        Weight of the robot's assistance in ``r1``, in [0, 1).
    reward_floor : float
        Smallest reward, ``0 < floor < 1``.
    """

    impairment: int | None = None
    fm_edges: tuple[float, float] = (32.0, 48.0)
    fatigue_edges: tuple[float, float] = (0.03, 0.08)
    participation_edges: tuple[float, float] = (0.15, 0.5)
    assistance_edges: tuple[float, float] = (0.2, 0.6)
    challenge_error: float = 0.2
    fatigue_exponent: float = 3.0
    assist_cost: float = 0.1
    reward_floor: float = 0.05

    def __post_init__(self) -> None:
        for name, hi in (
            ("fm_edges", 66.0),
            ("fatigue_edges", 1.0),
            ("participation_edges", 1.0),
            ("assistance_edges", 1.0),
        ):
            try:
                edges = tuple(float(x) for x in getattr(self, name))
            except (TypeError, ValueError):
                raise ClinicalAbstractionError(f"{name}: expected two numbers, got {getattr(self, name)!r}") from None
            if len(edges) != 2 or not 0.0 < edges[0] < edges[1] <= hi:
                raise ClinicalAbstractionError(f"{name}: expected 0 < a < b <= {hi:g}, got {getattr(self, name)!r}")
            object.__setattr__(self, name, edges)
        if self.impairment is not None and (isinstance(self.impairment, bool) or self.impairment not in (0, 1, 2)):
            raise ClinicalAbstractionError(f"impairment: expected 0, 1, 2 or None, got {self.impairment!r}")
        if not (np.isfinite(self.challenge_error) and self.challenge_error > 0):
            raise ClinicalAbstractionError(f"challenge_error: must be > 0 rad, got {self.challenge_error!r}")
        if not (np.isfinite(self.fatigue_exponent) and self.fatigue_exponent >= 0):
            raise ClinicalAbstractionError(f"fatigue_exponent: must be >= 0, got {self.fatigue_exponent!r}")
        if not 0.0 <= self.assist_cost < 1.0:
            raise ClinicalAbstractionError(f"assist_cost: must satisfy 0 <= cost < 1, got {self.assist_cost!r}")
        if not 0.0 < self.reward_floor < 1.0:
            raise ClinicalAbstractionError(f"reward_floor: must satisfy 0 < floor < 1, got {self.reward_floor!r}")

    # -- sizes and labels -------------------------------------------------------------------
    @property
    def state_shape(self) -> tuple[int, int, int]:
        """``(S0, Ss, S1) = (3, 9, 3)``."""
        return (len(PARTICIPATION_LABELS), len(SHARED_LABELS), len(ASSISTANCE_LABELS))

    @staticmethod
    def state_labels() -> dict[str, tuple[str, ...]]:
        """Labels of every abstract state, keys ``S0, Ss, S1``."""
        return {"S0": PARTICIPATION_LABELS, "Ss": SHARED_LABELS, "S1": ASSISTANCE_LABELS}

    @staticmethod
    def shared_index(impairment: int, fatigue: int) -> int:
        """``ss = 3 * impairment + fatigue``."""
        return 3 * int(impairment) + int(fatigue)

    @staticmethod
    def shared_parts(ss: int) -> tuple[int, int]:
        """``(impairment, fatigue)`` of a shared state."""
        return divmod(int(ss), 3)

    def with_probe(self, probe: Any) -> ClinicalAbstraction:
        """The abstraction for a session whose probe scored ``probe`` (a probe result or an FM-UE-scale number).

        The bands (:func:`impairment_from_fm`) are FM-UE bands, so the class is read from the probe's
        score on that scale: the 3D probe's ``item_total`` (:class:`low_layer.probe3d.Probe3D`: its
        items scored as the FM-UE scores them, the rest imputed), whose continuous ``fm_proxy`` lies
        up to 8 points above it on impaired arms and would put arm4's severe preset among the moderate;
        the planar probe's ``fm_proxy`` (:class:`low_layer.outcomes.probe_score.ProbeScore`), the scale
        its presets were placed on.
        """
        fm = getattr(probe, "item_total", None)
        if fm is None:
            fm = getattr(probe, "fm_proxy", probe)
        return dataclasses.replace(self, impairment=impairment_from_fm(fm, self.fm_edges))

    def _impairment(self, patient: Any = None, nihss: int | None = None) -> int:
        if self.impairment is not None:
            return int(self.impairment)
        if isinstance(patient, str) and "#" not in patient and patient in PATIENTS:
            return impairment_from_fm(preset_probe_fm(patient), self.fm_edges)
        if nihss is not None:
            n = int(nihss)
            return 0 if n <= 1 else (1 if n == 2 else 2)
        raise ClinicalAbstractionError(
            f"impairment: unknown for patient {patient!r}; rate the session's probe first (with_probe) "
            "or give impairment="
        )

    def initial_state(self, nihss_motor_arm: int | None = None, patient: Any = None) -> tuple[int, int, int]:
        """The state before the first block: full participation expected, fresh, no assistance.

        Parameters
        ----------
        nihss_motor_arm : int, optional
            The preset's NIHSS item-5 score, used only when no probe rated the session.
        patient : str, optional
            Preset name (rated by its cached probe when ``impairment`` is unset).
        """
        imp = self._impairment(patient, nihss_motor_arm if nihss_motor_arm is not None else 2)
        return (2, self.shared_index(imp, 0), 0)

    # -- the mapping ------------------------------------------------------------------------
    def features(self, result: Any) -> dict[str, float]:
        """The continuous quantities behind the ratings of a ``low_layer`` ``BlockResult``.

        Returns
        -------
        dict of str to float
            ``fatigue`` (``MF`` at the end, 0..1), ``participation`` (``share * progress``, 0..1),
            ``share``, ``progress``, ``error`` (RMS tracking error, rad), ``assistance`` (mean
            level), ``effort_level`` (slacking effort at the end) and ``impairment`` (class).
        """
        dose = practice_from_block(result)
        share = float(np.mean(dose.share))
        progress = float(np.mean(dose.progress))
        participation = float(np.mean(dose.share * dose.progress))
        metrics = result.metrics
        assistance = np.asarray(result.trace.assistance, dtype=np.float64)
        return {
            "fatigue": float(np.clip(finite_or(metrics.fatigue), 0.0, 1.0)),
            "participation": float(np.clip(participation, 0.0, 1.0)),
            "share": share,
            "progress": progress,
            "error": max(finite_or(metrics.tracking_rmse, np.inf), 0.0),
            "assistance": finite_or(np.mean(np.abs(assistance))) if assistance.size else 0.0,
            "effort_level": finite_or(metrics.effort_level),
            "impairment": float(self._impairment(getattr(result, "patient", None))),
        }

    def scores(self, feats: Mapping[str, float], *, status: str = "ok") -> tuple[float, float, float]:
        """The three reward scores in [0, 1] before the floor: participation, challenge x freshness, economy."""
        participation = float(np.clip(feats["participation"], 0.0, 1.0))
        fresh = float(np.clip(1.0 - feats["fatigue"], 0.0, 1.0)) ** self.fatigue_exponent
        shared = 0.0 if status == "safety_stop" else float(challenge(feats["error"], self.challenge_error)) * fresh
        robot = 1.0 - self.assist_cost * float(np.clip(feats["assistance"], 0.0, 1.0))
        return participation, float(np.clip(shared, 0.0, 1.0)), robot

    def rate(self, feats: Mapping[str, float], *, status: str = "ok") -> AbstractOutcome:
        """Rate features (from :meth:`features`) on the abstract scales and compute the rewards."""
        for key in ("fatigue", "participation", "error", "assistance", "impairment"):
            if key not in feats or not np.isfinite(float(feats[key])):
                raise ClinicalAbstractionError(f"features: missing or non-finite {key!r}")
        s0 = band(float(feats["participation"]), self.participation_edges)
        fatigue = band(float(feats["fatigue"]), self.fatigue_edges)
        ss = self.shared_index(int(feats["impairment"]), fatigue)
        s1 = band(float(feats["assistance"]), self.assistance_edges)
        lo = self.reward_floor
        r = tuple(float(lo + (1.0 - lo) * x) for x in self.scores(feats, status=status))
        return AbstractOutcome(state=(s0, ss, s1), rewards=r, features=dict(feats))  # type: ignore[arg-type]

    def rest_features(self, state: Any, patient: Any = None) -> dict[str, float]:
        """Features of a supported rest in place of a block (:func:`low_layer.probe.supported_rest`).

        The patient does no work (participation 0, no error to learn from), the exo holds the arm
        (assistance 1), and fatigue is read from the rested state.

        Parameters
        ----------
        state : low_layer.LowLevelState
            The state after the rest (``SupportedRest.final_state``).
        patient : str, optional
            Preset name, when ``impairment`` is unset.
        """
        fatigue = float(np.mean(np.asarray(state.patient.fatigue, dtype=np.float64)[:, 2]))
        return {
            "fatigue": float(np.clip(fatigue, 0.0, 1.0)),
            "participation": 0.0,
            "share": 0.0,
            "progress": 0.0,
            "error": 0.0,
            "assistance": 1.0,
            "effort_level": float(state.patient.effort),
            "impairment": float(self._impairment(patient)),
        }

    def rate_rest(self, state: Any, *, status: str = "ok", patient: Any = None) -> AbstractOutcome:
        """Rate a supported rest (see :meth:`rest_features`): no participation, full support, rested fatigue."""
        return self.rate(self.rest_features(state, patient), status=status)

    def __call__(self, result: Any) -> AbstractOutcome:
        """Rate a ``low_layer`` ``BlockResult`` (its trace, metrics, status and patient name)."""
        return self.rate(self.features(result), status=str(getattr(result, "status", "ok")))
