"""What one patient of a replication produces, as a typed value: JSON only where the directory stores it.

:func:`sims.replication.course.run_replication_course` returns a :class:`PatientCourse`; the report
and the analysis read its attributes. ``to_json`` writes the keys, in the order, of the patient
files of earlier versions, and ``from_json`` reads one back, naming the first key that is missing or
of the wrong kind (:mod:`sims.runtime.fields`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from dataclasses import field as default
from typing import Any

from sims.errors import ResultFormatError
from sims.runtime.fields import array, at, field, floats, floats_json, integer, obj, real, string
from sims.trial.results import ProbeSummary, SessionCounts

__all__ = ["Assessment", "PatientCourse", "ReplicationSession"]


@dataclass(frozen=True)
class Assessment:
    """One assessment of the protocol's calendar.

    Attributes
    ----------
    week, day : float
        When, after baseline.
    fm_ue : int
        The FM-UE a rater records.
    fm_ue_true : float
        Without rater error.
    fm_ue_change : int
        ``fm_ue`` minus the rated baseline.
    fm_proxy : float
        The probe's continuous composite.
    days_since_stroke : float
    """

    week: float
    day: float
    fm_ue: int
    fm_ue_true: float
    fm_ue_change: int
    fm_proxy: float
    days_since_stroke: float

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {k: getattr(self, k) for k in _ASSESSMENT}

    @classmethod
    def from_json(cls, data: Any, where: str) -> Assessment:
        """Inverse of :meth:`to_json`."""
        d = obj(data, where)
        return cls(
            week=real(d, "week", where),
            day=real(d, "day", where),
            fm_ue=integer(d, "fm_ue", where),
            fm_ue_true=real(d, "fm_ue_true", where),
            fm_ue_change=integer(d, "fm_ue_change", where),
            fm_proxy=real(d, "fm_proxy", where),
            days_since_stroke=real(d, "days_since_stroke", where),
        )


_ASSESSMENT = ("week", "day", "fm_ue", "fm_ue_true", "fm_ue_change", "fm_proxy", "days_since_stroke")


@dataclass(frozen=True)
class ReplicationSession:
    """One therapy session of the calendar: its index, its day and the trial's session counts."""

    session: int
    day: float
    counts: SessionCounts

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (the counts' keys first)."""
        return self.counts.to_json() | {"session": self.session, "day": self.day}

    @classmethod
    def from_json(cls, data: Any, where: str) -> ReplicationSession:
        """Inverse of :meth:`to_json`."""
        d = obj(data, where)
        return cls(integer(d, "session", where), real(d, "day", where), SessionCounts.from_json(d, where))


@dataclass(frozen=True)
class PatientCourse:
    """One patient of one arm of a replication (:func:`sims.replication.course.replication_steps`).

    Attributes
    ----------
    protocol, arm, policy : str
    slot : int
        The patient's index in the arm.
    patient : str
        Its name (``protocol:arm#slot``).
    screened : int
        Candidates tried until one met the inclusion range.
    days_since_stroke : float
        At baseline.
    strength : tuple of float
        Per joint, at baseline.
    nonfitter : bool
        Whether the patient's spontaneous recovery is absent (a non-fitter of the proportional rule).
    baseline : ProbeSummary
    fm_ue_baseline : int
        Rated.
    assessments : tuple of Assessment
    sessions : tuple of ReplicationSession
    timing : dict of str to float
    seconds : float
    """

    protocol: str
    arm: str
    policy: str
    slot: int
    patient: str
    screened: int
    days_since_stroke: float
    strength: tuple[float, ...]
    nonfitter: bool
    baseline: ProbeSummary
    fm_ue_baseline: int
    assessments: tuple[Assessment, ...] = ()
    sessions: tuple[ReplicationSession, ...] = ()
    timing: dict[str, float] = default(default_factory=dict)
    seconds: float = 0.0

    def at_week(self, week: float) -> Assessment | None:
        """The assessment at ``week`` (None if the calendar has none)."""
        for a in self.assessments:
            if math.isclose(a.week, float(week)):
                return a
        return None

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "protocol": self.protocol,
            "arm": self.arm,
            "policy": self.policy,
            "slot": self.slot,
            "patient": self.patient,
            "screened": self.screened,
            "days_since_stroke": self.days_since_stroke,
            "strength": floats_json(self.strength),
            "nonfitter": self.nonfitter,
            "baseline": self.baseline.to_json(),
            "fm_ue_baseline": self.fm_ue_baseline,
            "assessments": [a.to_json() for a in self.assessments],
            "sessions": [s.to_json() for s in self.sessions],
            "timing": dict(self.timing),
            "seconds": self.seconds,
        }

    @classmethod
    def from_json(cls, data: Any, where: str = "") -> PatientCourse:
        """Inverse of :meth:`to_json`."""
        d = obj(data, where)
        nonfitter = field(d, "nonfitter", where)
        if not isinstance(nonfitter, bool):
            raise ResultFormatError(f"{at(where, 'nonfitter')}: expected true or false, got {nonfitter!r}")
        timing: Mapping[str, Any] = obj(field(d, "timing", where), at(where, "timing"))
        return cls(
            protocol=str(string(d, "protocol", where)),
            arm=str(string(d, "arm", where)),
            policy=str(string(d, "policy", where)),
            slot=integer(d, "slot", where),
            patient=str(string(d, "patient", where)),
            screened=integer(d, "screened", where),
            days_since_stroke=real(d, "days_since_stroke", where),
            strength=floats(d, "strength", where),
            nonfitter=nonfitter,
            baseline=ProbeSummary.from_json(field(d, "baseline", where), at(where, "baseline")),
            fm_ue_baseline=integer(d, "fm_ue_baseline", where),
            assessments=tuple(
                Assessment.from_json(a, at(where, f"assessments[{i}]"))
                for i, a in enumerate(array(d, "assessments", where))
            ),
            sessions=tuple(
                ReplicationSession.from_json(s, at(where, f"sessions[{i}]"))
                for i, s in enumerate(array(d, "sessions", where))
            ),
            timing={str(k): real(timing, k, at(where, "timing")) for k in timing},
            seconds=real(d, "seconds", where),
        )
