"""What a trial course produces, as typed values: JSON only at the edges.

A course (:func:`sims.trial.course.run_course`) returns a :class:`CourseResult`; its sessions are
:class:`SessionResult`, its block slots :class:`BlockRow`, its probes :class:`ProbeSummary`. Everything
inside the trial (the report, the endpoints, the recording, the robust trial, the sensitivity and
replication studies) reads their attributes. JSON appears in two places only: a study directory
writes a result with ``to_json()`` (:meth:`sims.runtime.store.ResultStore.record`) and reads it back
with ``from_json()`` (:meth:`~sims.runtime.store.ResultStore.load`). ``from_json(to_json(x)) == x``,
and ``to_json`` writes the same keys, in the same order, as the course dicts of earlier versions,
so a result directory written before stays readable and resumable.

A result read from a file is checked as it is built: a missing key or a value of the wrong kind is
a :class:`~sims.errors.ResultFormatError` naming the key's path (``sessions[1].probe_end.fm_proxy``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from dataclasses import field as default
from typing import Any, Literal

from sims.errors import ResultFormatError, SimsError
from sims.runtime.fields import array, at, field, floats, floats_json, integer, number, obj, real, string

__all__ = [
    "BlockDetail",
    "BlockRow",
    "CourseGroupResult",
    "CourseResult",
    "CourseTotals",
    "ProbeSummary",
    "ResultFormatError",
    "SessionCounts",
    "SessionResult",
]


# --- the probe --------------------------------------------------------------------------------------


_PLANAR_ONLY = ("peak_speed", "speed_fraction", "sparc", "ldj", "hold_drift")


@dataclass(frozen=True)
class ProbeSummary:
    """The part of an unassisted probe a trial reports (:func:`sims.trial.course.probe_summary`).

    Attributes
    ----------
    kind : {"planar", "3d"}
        Which probe: the planar arm's (:class:`low_layer.outcomes.probe_score.ProbeScore`) or the 3D
        arm's (:class:`low_layer.probe3d.Probe3D`). It decides which of the optional fields are set.
    fm_ue_true : float
        Fugl-Meyer upper extremity without rater error, 0..66.
    fm_ue_items : dict of str to int
        The measured items and their scores 0/1/2.
    fm_proxy : float
        The probe's continuous composite, 0..66 (secondary).
    nihss_motor_arm : int
        NIHSS item-5 estimate, 0..4.
    rom_fraction : tuple of float
        Planar: per joint; 3D: one value, the movement items' mean reach.
    statuses : tuple of str
        Status of each probe movement.
    peak_speed, speed_fraction, sparc, ldj, hold_drift : float or None
        Planar probe only (None when not finite).
    subscores : tuple of float
        Planar probe only: the proxy's four sub-scores.
    work_area_ratio : float or None
        3D probe only: the share of the work area left at full abduction load (None when not measured).
    """

    kind: Literal["planar", "3d"]
    fm_ue_true: float
    fm_ue_items: dict[str, int]
    fm_proxy: float
    nihss_motor_arm: int
    rom_fraction: tuple[float, ...]
    statuses: tuple[str, ...]
    peak_speed: float | None = None
    speed_fraction: float | None = None
    sparc: float | None = None
    ldj: float | None = None
    hold_drift: float | None = None
    subscores: tuple[float, ...] = ()
    work_area_ratio: float | None = None

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (the keys of the probe's kind only)."""
        head = {
            "fm_ue_true": self.fm_ue_true,
            "fm_ue_items": dict(self.fm_ue_items),
            "fm_proxy": self.fm_proxy,
            "nihss_motor_arm": self.nihss_motor_arm,
            "rom_fraction": floats_json(self.rom_fraction),
        }
        if self.kind == "3d":
            return head | {"work_area_ratio": self.work_area_ratio, "statuses": list(self.statuses)}
        return (
            head
            | {k: getattr(self, k) for k in _PLANAR_ONLY}
            | {
                "subscores": floats_json(self.subscores),
                "statuses": list(self.statuses),
            }
        )

    @classmethod
    def from_json(cls, data: Any, where: str = "probe") -> ProbeSummary:
        """Inverse of :meth:`to_json`; a malformed ``data`` is a :class:`~.ResultFormatError` naming ``where``."""
        d = obj(data, where)
        items = obj(field(d, "fm_ue_items", where), at(where, "fm_ue_items"))
        planar = "subscores" in d
        return cls(
            kind="planar" if planar else "3d",
            fm_ue_true=real(d, "fm_ue_true", where),
            fm_ue_items={str(k): integer(items, k, at(where, "fm_ue_items")) for k in items},
            fm_proxy=real(d, "fm_proxy", where),
            nihss_motor_arm=integer(d, "nihss_motor_arm", where),
            rom_fraction=floats(d, "rom_fraction", where),
            statuses=tuple(str(s) for s in array(d, "statuses", where)),
            peak_speed=number(d, "peak_speed", where, optional=True) if planar else None,
            speed_fraction=number(d, "speed_fraction", where, optional=True) if planar else None,
            sparc=number(d, "sparc", where, optional=True) if planar else None,
            ldj=number(d, "ldj", where, optional=True) if planar else None,
            hold_drift=number(d, "hold_drift", where, optional=True) if planar else None,
            subscores=floats(d, "subscores", where) if planar else (),
            work_area_ratio=None if planar else number(d, "work_area_ratio", where, optional=True),
        )


# --- a block slot -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class BlockDetail:
    """What a practice block that ran to its end did (:func:`sims.trial.course.session_steps`).

    Attributes
    ----------
    active_repetitions : float
        The block's repetitions times the patient's share of the work times the reach progress.
    active_seconds : float
        The practice time the block stands for, s.
    share, progress, tracking_error : float
        Mean patient share of the work, reach progress, tracking error (rad).
    mean_fatigue, fatigue_after : float
        Mean fatigued fraction during the block and at its end.
    assistance, effort_level : float
        Mean assistance level and the slacking effort level.
    abstract_state : tuple of int
        The CaMDP's abstract state after the block (one index per factor).
    """

    active_repetitions: float
    active_seconds: float
    share: float
    progress: float
    tracking_error: float
    mean_fatigue: float
    fatigue_after: float
    assistance: float
    effort_level: float
    abstract_state: tuple[int, ...]

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        out: dict[str, Any] = {k: getattr(self, k) for k in _DETAIL_NUMBERS}
        return out | {"abstract_state": [int(x) for x in self.abstract_state]}

    @classmethod
    def from_json(cls, d: Mapping[str, Any], where: str) -> BlockDetail:
        """Inverse of :meth:`to_json`."""
        states = array(d, "abstract_state", where)
        state = tuple(integer({"": x}, "", f"{at(where, 'abstract_state')}[{i}]") for i, x in enumerate(states))
        return cls(**{k: real(d, k, where) for k in _DETAIL_NUMBERS}, abstract_state=state)


_DETAIL_NUMBERS = (
    "active_repetitions",
    "active_seconds",
    "share",
    "progress",
    "tracking_error",
    "mean_fatigue",
    "fatigue_after",
    "assistance",
    "effort_level",
)


@dataclass(frozen=True)
class BlockRow:
    """One block slot of a course: a supported rest, a practice block, or a practice block that diverged.

    Attributes
    ----------
    session, block : int
        The slot.
    fatigue_before : float
        Mean fatigued fraction when the policy decided.
    action : {"rest", "practice"}
    controller, strategy : str or None
        The practice's (None for a rest).
    status : str
        The block's status (``"ok"``, ``"safety_stop"``, ``"diverged"``, ...) or the rest's.
    recovered : float
        Practice-recovered fraction of the deficit after the slot (mean over joints).
    detail : BlockDetail or None
        What the block did; None for a rest and for a block that diverged (it gave no dose).
    """

    session: int
    block: int
    fatigue_before: float
    action: Literal["rest", "practice"]
    controller: str | None
    strategy: str | None
    status: str
    recovered: float
    detail: BlockDetail | None = None

    @property
    def label(self) -> str:
        """``"rest"`` or ``"controller/strategy"``."""
        return "rest" if self.action == "rest" else f"{self.controller}/{self.strategy}"

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (the detail's keys inline, ``recovered`` last)."""
        out: dict[str, Any] = {
            "session": self.session,
            "block": self.block,
            "fatigue_before": self.fatigue_before,
            "action": self.action,
            "controller": self.controller,
            "strategy": self.strategy,
            "status": self.status,
        }
        if self.detail is not None:
            out |= self.detail.to_json()
        return out | {"recovered": self.recovered}

    @classmethod
    def from_json(cls, data: Any, where: str = "block") -> BlockRow:
        """Inverse of :meth:`to_json`."""
        d = obj(data, where)
        action = string(d, "action", where)
        if action not in ("rest", "practice"):
            raise ResultFormatError(f"{at(where, 'action')}: expected 'rest' or 'practice', got {action!r}")
        return cls(
            session=integer(d, "session", where),
            block=integer(d, "block", where),
            fatigue_before=real(d, "fatigue_before", where),
            action=action,  # type: ignore[arg-type]
            controller=string(d, "controller", where, optional=True),
            strategy=string(d, "strategy", where, optional=True),
            status=str(string(d, "status", where)),
            recovered=real(d, "recovered", where),
            detail=BlockDetail.from_json(d, where) if "tracking_error" in d else None,
        )


# --- a session --------------------------------------------------------------------------------------


def _probe_or_none(d: Mapping[str, Any], name: str, where: str) -> ProbeSummary | None:
    value = field(d, name, where)
    return None if value is None else ProbeSummary.from_json(value, at(where, name))


@dataclass(frozen=True)
class SessionCounts:
    """The counts of one session's slots (the trial's and the replication's sessions alike).

    Attributes
    ----------
    practice_blocks, rests, safety_stops, diverged : int
        Practice blocks run to their end, supported rests chosen, blocks ended by a safety stop, blocks
        that diverged (a simulation failure: no dose).
    active_repetitions : float
    active_seconds : float
    """

    practice_blocks: int = 0
    rests: int = 0
    safety_stops: int = 0
    diverged: int = 0
    active_repetitions: float = 0.0
    active_seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {k: getattr(self, k) for k in _COUNTS}

    @classmethod
    def from_json(cls, d: Mapping[str, Any], where: str) -> SessionCounts:
        """Inverse of :meth:`to_json` (the counts' keys of a larger object ``d``)."""
        return cls(
            practice_blocks=integer(d, "practice_blocks", where),
            rests=integer(d, "rests", where),
            safety_stops=integer(d, "safety_stops", where),
            diverged=integer(d, "diverged", where),
            active_repetitions=real(d, "active_repetitions", where),
            active_seconds=real(d, "active_seconds", where),
        )


_COUNTS = ("practice_blocks", "rests", "safety_stops", "diverged", "active_repetitions", "active_seconds")


@dataclass(frozen=True)
class SessionResult:
    """One session of a trial course.

    Attributes
    ----------
    session : int
    counts : SessionCounts
    probe_start, probe_end : ProbeSummary or None
        The unassisted probe before the session (rested) and after it (fatigue carried in); None in a
        course run without session probes (``CourseTask.session_probes``), but for session 1's start,
        the baseline.
    fm_ue_start, fm_ue_end : int or None
        The FM-UE a rater records at those probes (None where there was none).
    mean_fatigue, max_fatigue : float
        Over the session's practice blocks (0 without any).
    end_fatigue : float
        At the end of the session.
    strength : tuple of float
        Per joint, after the session.
    recovered : tuple of float
        Practice-recovered fraction of the deficit, per joint.
    spontaneous : float
        Spontaneously recovered fraction of the deficit.
    days_since_stroke : float
    """

    session: int
    counts: SessionCounts
    probe_start: ProbeSummary | None
    probe_end: ProbeSummary | None
    fm_ue_start: int | None
    fm_ue_end: int | None
    mean_fatigue: float
    max_fatigue: float
    end_fatigue: float
    strength: tuple[float, ...]
    recovered: tuple[float, ...]
    spontaneous: float
    days_since_stroke: float

    def start(self) -> ProbeSummary:
        """:class:`probe_start <.SessionResult>`; one that was not run is a :class:`~sims.errors.SimsError`."""
        return self._probed(self.probe_start, "start")

    def end(self) -> ProbeSummary:
        """:class:`probe_end <.SessionResult>`; one that was not run is a :class:`~sims.errors.SimsError`."""
        return self._probed(self.probe_end, "end")

    def probes(self) -> tuple[ProbeSummary, ProbeSummary]:
        """``(start(), end())``."""
        return self.start(), self.end()

    def _probed(self, probe: ProbeSummary | None, which: str) -> ProbeSummary:
        if probe is None:
            raise SimsError(f"session {self.session + 1} of this course has no {which} probe (run without session "
                            "probes)")  # fmt: skip
        return probe

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (the counts' keys first)."""
        return self.counts.to_json() | {
            "session": self.session,
            "probe_start": None if self.probe_start is None else self.probe_start.to_json(),
            "probe_end": None if self.probe_end is None else self.probe_end.to_json(),
            "fm_ue_start": self.fm_ue_start,
            "fm_ue_end": self.fm_ue_end,
            "mean_fatigue": self.mean_fatigue,
            "max_fatigue": self.max_fatigue,
            "end_fatigue": self.end_fatigue,
            "strength": floats_json(self.strength),
            "recovered": floats_json(self.recovered),
            "spontaneous": self.spontaneous,
            "days_since_stroke": self.days_since_stroke,
        }

    @classmethod
    def from_json(cls, data: Any, where: str = "session") -> SessionResult:
        """Inverse of :meth:`to_json`."""
        d = obj(data, where)
        return cls(
            session=integer(d, "session", where),
            counts=SessionCounts.from_json(d, where),
            probe_start=_probe_or_none(d, "probe_start", where),
            probe_end=_probe_or_none(d, "probe_end", where),
            fm_ue_start=None if field(d, "fm_ue_start", where) is None else integer(d, "fm_ue_start", where),
            fm_ue_end=None if field(d, "fm_ue_end", where) is None else integer(d, "fm_ue_end", where),
            mean_fatigue=real(d, "mean_fatigue", where),
            max_fatigue=real(d, "max_fatigue", where),
            end_fatigue=real(d, "end_fatigue", where),
            strength=floats(d, "strength", where),
            recovered=floats(d, "recovered", where),
            spontaneous=real(d, "spontaneous", where),
            days_since_stroke=real(d, "days_since_stroke", where),
        )


# --- a course ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CourseTotals:
    """A course's sums over its sessions and its patient at the end.

    Attributes
    ----------
    counts : SessionCounts
        The sessions' counts summed.
    active_minutes : float
    mean_fatigue, max_fatigue : float
        Over every practice block of the course (0 without any).
    final_strength, final_recovered : tuple of float
        Per joint, at the post-course probe.
    final_spontaneous : float
    """

    counts: SessionCounts
    active_minutes: float
    mean_fatigue: float
    max_fatigue: float
    final_strength: tuple[float, ...]
    final_recovered: tuple[float, ...]
    final_spontaneous: float

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (the counts' keys first)."""
        return self.counts.to_json() | {
            "active_minutes": self.active_minutes,
            "mean_fatigue": self.mean_fatigue,
            "max_fatigue": self.max_fatigue,
            "final_strength": floats_json(self.final_strength),
            "final_recovered": floats_json(self.final_recovered),
            "final_spontaneous": self.final_spontaneous,
        }

    @classmethod
    def from_json(cls, data: Any, where: str = "totals") -> CourseTotals:
        """Inverse of :meth:`to_json`."""
        d = obj(data, where)
        return cls(
            counts=SessionCounts.from_json(d, where),
            active_minutes=real(d, "active_minutes", where),
            mean_fatigue=real(d, "mean_fatigue", where),
            max_fatigue=real(d, "max_fatigue", where),
            final_strength=floats(d, "final_strength", where),
            final_recovered=floats(d, "final_recovered", where),
            final_spontaneous=real(d, "final_spontaneous", where),
        )


@dataclass(frozen=True)
class CourseResult:
    """One patient's course under one policy (:func:`sims.trial.course.run_course`).

    Attributes
    ----------
    policy : str
        The policy's name as given.
    describe : dict
        The policy's JSON-able description.
    index : int
        Patient index in the cohort.
    patient : str
        The patient's name (``preset#k``).
    baseline, post : ProbeSummary
        The probe at the start of session 1 and the post-course probe (rested).
    fm_ue_baseline, fm_ue_post : int
        The FM-UE a rater records at those probes.
    sessions : tuple of SessionResult
    blocks : tuple of BlockRow
        Every slot of every session, in order.
    totals : CourseTotals
    timing : dict of str to float
        Seconds in blocks, rests, probes, dose, recovery and the abstraction.
    seconds, cpu_seconds : float
        Wall and CPU time of the course.
    endpoint : float
        The trial's endpoint of this course (:mod:`sims.trial.endpoints`); NaN until it is set.
    """

    policy: str
    describe: dict[str, Any]
    index: int
    patient: str
    baseline: ProbeSummary
    post: ProbeSummary
    fm_ue_baseline: int
    fm_ue_post: int
    sessions: tuple[SessionResult, ...]
    blocks: tuple[BlockRow, ...]
    totals: CourseTotals
    timing: dict[str, float] = default(default_factory=dict)
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    endpoint: float = math.nan

    @property
    def fm_ue_change(self) -> int:
        """Rated FM-UE, post minus baseline."""
        return self.fm_ue_post - self.fm_ue_baseline

    @property
    def preset(self) -> str:
        """The patient's preset (its name before ``#``)."""
        return self.patient.split("#")[0]

    def with_endpoint(self, value: float) -> CourseResult:
        """A copy with :class:`endpoint <sims.trial.results.CourseResult>` set."""
        return replace(self, endpoint=float(value))

    def rested_fm_proxy(self) -> list[float]:
        """FM proxy at the start of every session and at the post-course probe (every session probed)."""
        return [s.start().fm_proxy for s in self.sessions] + [self.post.fm_proxy]

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict, the course dict of earlier versions key for key."""
        return {
            "policy": self.policy,
            "describe": self.describe,
            "index": self.index,
            "patient": self.patient,
            "baseline": self.baseline.to_json(),
            "post": self.post.to_json(),
            "fm_ue_baseline": self.fm_ue_baseline,
            "fm_ue_post": self.fm_ue_post,
            "fm_ue_change": self.fm_ue_change,
            "sessions": [s.to_json() for s in self.sessions],
            "blocks": [b.to_json() for b in self.blocks],
            "totals": self.totals.to_json(),
            "timing": dict(self.timing),
            "seconds": self.seconds,
            "cpu_seconds": self.cpu_seconds,
            "endpoint": self.endpoint,
        }

    @classmethod
    def from_json(cls, data: Any, where: str = "") -> CourseResult:
        """Inverse of :meth:`to_json`; a malformed ``data`` is a :class:`~.ResultFormatError` naming the key."""
        d = obj(data, where)
        for name in _COURSE_KEYS:  # the first one missing, in the file's order
            field(d, name, where)
        describe = obj(field(d, "describe", where), at(where, "describe"))
        timing = obj(field(d, "timing", where), at(where, "timing"))
        sessions = array(d, "sessions", where)
        blocks = array(d, "blocks", where)
        out = cls(
            policy=str(string(d, "policy", where)),
            describe=dict(describe),
            index=integer(d, "index", where),
            patient=str(string(d, "patient", where)),
            baseline=ProbeSummary.from_json(field(d, "baseline", where), at(where, "baseline")),
            post=ProbeSummary.from_json(field(d, "post", where), at(where, "post")),
            fm_ue_baseline=integer(d, "fm_ue_baseline", where),
            fm_ue_post=integer(d, "fm_ue_post", where),
            sessions=tuple(SessionResult.from_json(s, at(where, f"sessions[{i}]")) for i, s in enumerate(sessions)),
            blocks=tuple(BlockRow.from_json(b, at(where, f"blocks[{i}]")) for i, b in enumerate(blocks)),
            totals=CourseTotals.from_json(field(d, "totals", where), at(where, "totals")),
            timing={str(k): real(timing, k, at(where, "timing")) for k in timing},
            seconds=real(d, "seconds", where),
            cpu_seconds=real(d, "cpu_seconds", where),
            endpoint=real(d, "endpoint", where),
        )
        change = integer(d, "fm_ue_change", where)
        if change != out.fm_ue_change:
            raise ResultFormatError(
                f"{at(where, 'fm_ue_change')}: {change} is not fm_ue_post - fm_ue_baseline ({out.fm_ue_change})"
            )
        return out


_COURSE_KEYS = (
    tuple(CourseResult.__dataclass_fields__)[:8] + ("fm_ue_change",) + tuple(CourseResult.__dataclass_fields__)[8:]
)


@dataclass(frozen=True)
class CourseGroupResult:
    """The courses of one task run in lockstep (:func:`sims.trial.course.run_course_group`), in task order."""

    courses: tuple[CourseResult, ...]

    def to_json(self) -> dict[str, Any]:
        """``{"courses": [...]}``."""
        return {"courses": [c.to_json() for c in self.courses]}

    @classmethod
    def from_json(cls, data: Any, where: str = "") -> CourseGroupResult:
        """Inverse of :meth:`to_json`."""
        d = obj(data, where)
        items = array(d, "courses", where)
        return cls(tuple(CourseResult.from_json(c, at(where, f"courses[{i}]")) for i, c in enumerate(items)))
