"""A protocol file: one published trial, its arms and schedule, and the results it published.

A protocol is a TOML file (``sims/data/protocols/*.toml`` ships Lo et al. 2010, Lang et al. 2016,
Kahn et al. 2006 and Dromerick et al. 2021; their sources are in that folder's README). Its tables:

``[trial]``
    ``name`` (``[a-z0-9_]+``), ``citation``, ``role`` (``"calibration"`` or ``"validation"``), ``note``.
``[population]``
    ``n`` (randomized), ``days_since_stroke = [low, high]`` at baseline, ``fm_ue_baseline = [low,
    high]`` (the inclusion range of the FM-UE, 0-66, at the baseline assessment), ``note``.
``[[arm]]``
    ``name``, ``n`` (randomized to the arm; default an equal share of the population), ``therapy``
    (any ``camdp trial`` policy, or ``"conventional"``, ``"usual_care"``, ``"none"``), ``sessions``,
    ``sessions_per_week``, ``minutes_per_session`` or ``repetitions_per_session`` (not for
    ``"none"``), ``start_week`` (weeks after baseline the therapy starts, default 0),
    ``days_since_stroke`` (this arm's own range at baseline, default the population's), ``note``.
``[[outcome]]``
    ``measure`` (``"fm_ue"`` or ``"arat"``), ``weeks`` (assessments, weeks after baseline).
``[[published]]``
    Either ``contrast = [A, B]`` (arm A minus arm B) or ``arm = A`` (its change from baseline);
    ``week``, ``measure``; on the FM-UE ``diff`` / ``change`` with its 95 % ``ci``, on any other
    measure the standardized effect ``smd`` with ``smd_ci`` (``diff``/``change`` with ``ci`` may be given
    too, in the measure's points); ``source`` (where in the paper); ``note``.

Every key not listed is refused, as is every value of the wrong type or out of range: the message
names the file, the table and the key.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from sims.errors import SimsError

__all__ = [
    "FINDINGS",
    "MEASURES",
    "ROLES",
    "THERAPIES",
    "Arm",
    "Outcome",
    "Protocol",
    "ProtocolError",
    "Published",
    "load_protocol",
    "shipped_protocols",
]

#: Outcome measures a protocol may name. The simulated trial always measures the FM-UE; a published
#: row on another measure is compared by direction and standardized effect.
MEASURES: Final = ("fm_ue", "arat", "other")
#: What a row on ``measure = "other"`` states (a paper that publishes no number on the FM-UE or ARAT,
#: only its finding): no significant difference, or A significantly better than B.
FINDINGS: Final = ("no_difference", "a_better", "b_better")
ROLES: Final = ("calibration", "validation")
#: Therapies that are not ``camdp trial`` policies (:mod:`sims.replication.therapy`).
THERAPIES: Final = ("conventional", "usual_care", "none")
#: Latest week of a protocol (ten years): its assessments, and the end of every arm's therapy.
MAX_WEEKS: Final = 520.0
#: Folder of the shipped protocols.
PROTOCOLS: Final = Path(__file__).resolve().parent.parent / "data" / "protocols"

_NAME = re.compile(r"[a-z0-9_]+")


class ProtocolError(SimsError):
    """A protocol file cannot be read; the message names the file, the table and the key."""


@dataclass(frozen=True)
class Arm:
    """One arm of a protocol.

    Attributes
    ----------
    name : str
    n : int
        Patients randomized to the arm.
    therapy : str
        A ``camdp trial`` policy name, ``conventional``, ``usual_care`` or ``none``.
    sessions : int
        0 for ``none``.
    sessions_per_week : float
    minutes_per_session, repetitions_per_session : float or None
        The dose of a session: one of the two (none for ``none``).
    start_week : float
        Weeks after baseline of the first session.
    days_since_stroke : (float, float) or None
        The arm's own range at baseline (a trial that randomizes by time since stroke); None: the
        population's.
    note : str
    """

    name: str
    n: int
    therapy: str
    sessions: int
    sessions_per_week: float
    minutes_per_session: float | None
    repetitions_per_session: float | None
    start_week: float
    days_since_stroke: tuple[float, float] | None
    note: str = ""

    @property
    def hours_between_sessions(self) -> float:
        """``168 / sessions_per_week``: sessions evenly spread over the week."""
        return 168.0 / self.sessions_per_week if self.sessions_per_week > 0 else math.inf

    def session_day(self, session: int) -> float:
        """Day (after baseline) of session ``session`` (0-based)."""
        return 7.0 * self.start_week + session * self.hours_between_sessions / 24.0


@dataclass(frozen=True)
class Outcome:
    """An outcome measure and its assessment weeks (after baseline)."""

    measure: str
    weeks: tuple[float, ...]


@dataclass(frozen=True)
class Published:
    """One published result: a contrast between two arms or one arm's change from baseline.

    Attributes
    ----------
    arms : (str, str) or (str,)
        ``(A, B)`` for A minus B; ``(A,)`` for A's change from baseline.
    week : float
    measure : str
    value, ci : float and (float, float) or None
        On the measure's points (``diff`` or ``change``).
    smd, smd_ci : float and (float, float) or None
        The standardized effect (required on a measure other than the FM-UE).
    source, note : str
    finding : str or None
        For ``measure = "other"``: one of :data:`FINDINGS`.
    """

    arms: tuple[str, ...]
    week: float
    measure: str
    value: float | None
    ci: tuple[float, float] | None
    smd: float | None
    smd_ci: tuple[float, float] | None
    source: str
    note: str = ""
    finding: str | None = None

    @property
    def is_contrast(self) -> bool:
        """True for ``contrast = [A, B]``."""
        return len(self.arms) == 2

    @property
    def label(self) -> str:
        """``"robot - usual_care, week 12 (fm_ue)"`` or ``"robot change, week 12 (fm_ue)"``."""
        what = " - ".join(self.arms) if self.is_contrast else f"{self.arms[0]} change"
        return f"{what}, week {self.week:g} ({self.measure})"

    @property
    def on_points(self) -> bool:
        """True when the row is compared in FM-UE points (else by the standardized effect)."""
        return self.measure == "fm_ue"

    @property
    def compared_on(self) -> str:
        """``"points"`` (FM-UE), ``"smd"`` (another scale) or ``"finding"`` (no number published)."""
        return {"fm_ue": "points", "other": "finding"}.get(self.measure, "smd")


@dataclass(frozen=True)
class Protocol:
    """A published trial as a protocol file describes it (:func:`load_protocol`).

    Attributes
    ----------
    path : Path
    name, citation, role, note : str
    n : int
        Randomized.
    days_since_stroke, fm_ue_baseline : (float, float)
        The population at baseline.
    arms : tuple of Arm
    outcomes : tuple of Outcome
    published : tuple of Published
    """

    path: Path
    name: str
    citation: str
    role: str
    note: str
    n: int
    days_since_stroke: tuple[float, float]
    fm_ue_baseline: tuple[float, float]
    arms: tuple[Arm, ...]
    outcomes: tuple[Outcome, ...]
    published: tuple[Published, ...]

    def arm(self, name: str) -> Arm:
        """The arm called ``name``."""
        for arm in self.arms:
            if arm.name == name:
                return arm
        raise ProtocolError(f"{self.path}: no arm {name!r}")

    @property
    def weeks(self) -> tuple[float, ...]:
        """Every assessment week, sorted (the simulated trial assesses the FM-UE at each)."""
        return tuple(sorted({w for o in self.outcomes for w in o.weeks}))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready description (the manifest's and ``replication.json``'s)."""
        return {
            "path": str(self.path),
            "name": self.name,
            "citation": self.citation,
            "role": self.role,
            "n": self.n,
            "days_since_stroke": list(self.days_since_stroke),
            "fm_ue_baseline": list(self.fm_ue_baseline),
            "arms": [
                {
                    "name": a.name,
                    "n": a.n,
                    "therapy": a.therapy,
                    "sessions": a.sessions,
                    "sessions_per_week": a.sessions_per_week,
                    "minutes_per_session": a.minutes_per_session,
                    "repetitions_per_session": a.repetitions_per_session,
                    "start_week": a.start_week,
                    "days_since_stroke": list(a.days_since_stroke) if a.days_since_stroke else None,
                }
                for a in self.arms
            ],
            "weeks": list(self.weeks),
        }


class _Table:
    """One TOML table being read: every access names the file, the table and the key on error."""

    def __init__(self, path: Path, where: str, data: Any, allowed: tuple[str, ...]) -> None:
        self.path, self.where = path, where
        if not isinstance(data, dict):
            self.fail(f"expected a table, got {type(data).__name__}")
        unknown = sorted(set(data) - set(allowed))
        if unknown:
            self.fail(f"unknown key {unknown[0]!r} (allowed: {', '.join(allowed)})")
        self.data = data

    def fail(self, msg: str, key: str | None = None) -> Any:
        at = f"{self.where}.{key}" if key else self.where
        raise ProtocolError(f"{self.path}: {at}: {msg}")

    def has(self, key: str) -> bool:
        return key in self.data

    def text(self, key: str, default: str | None = None) -> str:
        if key not in self.data:
            if default is None:
                self.fail("missing", key)
            return default  # type: ignore[return-value]
        value = self.data[key]
        if not isinstance(value, str) or (default is None and not value.strip()):
            self.fail(f"expected a non-empty string, got {value!r}", key)
        return value

    def name(self, key: str) -> str:
        value = self.text(key)
        if not _NAME.fullmatch(value):
            self.fail(f"expected lower-case letters, digits and _, got {value!r}", key)
        return value

    def number(self, key: str, lo: float, hi: float = math.inf, *, lo_open: bool = False) -> float:
        if key not in self.data:
            self.fail("missing", key)
        return self._number(self.data[key], key, lo, hi, lo_open=lo_open)

    def _number(self, value: Any, key: str, lo: float, hi: float, *, lo_open: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            self.fail(f"expected a finite number, got {value!r}", key)
        v = float(value)
        if v < lo or v > hi or (lo_open and v == lo):
            bound = f"> {lo:g}" if lo_open else f">= {lo:g}"
            self.fail(f"must be {bound}{'' if hi == math.inf else f' and <= {hi:g}'}, got {value!r}", key)
        return v

    def count(self, key: str, lo: int) -> int:
        if key not in self.data:
            self.fail("missing", key)
        value = self.data[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < lo:
            self.fail(f"expected an integer >= {lo}, got {value!r}", key)
        return int(value)

    def pair(self, key: str, lo: float, hi: float = math.inf) -> tuple[float, float]:
        if key not in self.data:
            self.fail("missing", key)
        value = self.data[key]
        if not isinstance(value, list) or len(value) != 2:
            self.fail(f"expected [low, high], got {value!r}", key)
        a, b = (self._number(x, key, lo, hi) for x in value)
        if a > b:
            self.fail(f"low above high: {value!r}", key)
        return a, b

    def interval(self, key: str) -> tuple[float, float]:
        return self.pair(key, -math.inf)


_TRIAL_KEYS: Final = ("name", "citation", "role", "note")
_POPULATION_KEYS: Final = ("n", "days_since_stroke", "fm_ue_baseline", "note")
_ARM_KEYS: Final = (
    "name",
    "n",
    "therapy",
    "sessions",
    "sessions_per_week",
    "minutes_per_session",
    "repetitions_per_session",
    "start_week",
    "days_since_stroke",
    "note",
)
_OUTCOME_KEYS: Final = ("measure", "weeks")
_PUBLISHED_KEYS: Final = ("contrast", "arm", "week", "measure", "diff", "change", "ci", "smd", "smd_ci", "source",
                          "note", "finding")  # fmt: skip


def _arm(path: Path, i: int, data: Any, default_n: int) -> Arm:
    t = _Table(path, f"arm[{i}]", data, _ARM_KEYS)
    name = t.name("name")
    t.where = f"arm {name!r}"
    therapy = t.text("therapy")
    n = t.count("n", 1) if t.has("n") else default_n
    days = t.pair("days_since_stroke", 0.0) if t.has("days_since_stroke") else None
    start = t.number("start_week", 0.0, MAX_WEEKS) if t.has("start_week") else 0.0
    if therapy == "none":
        for key in ("sessions", "sessions_per_week", "minutes_per_session", "repetitions_per_session"):
            if t.has(key):
                t.fail("not for therapy 'none' (no sessions)", key)
        return Arm(name, n, therapy, 0, 0.0, None, None, start, days, t.text("note", ""))
    sessions = t.count("sessions", 1)
    per_week = t.number("sessions_per_week", 0.0, 14.0, lo_open=True)
    minutes = t.number("minutes_per_session", 0.0, 600.0, lo_open=True) if t.has("minutes_per_session") else None
    reps = t.number("repetitions_per_session", 0.0, 1e5, lo_open=True) if t.has("repetitions_per_session") else None
    if (minutes is None) == (reps is None):
        t.fail("give exactly one of minutes_per_session and repetitions_per_session")
    end = start + sessions / per_week
    if end > MAX_WEEKS:
        t.fail(f"{sessions} at {per_week:g} a week from week {start:g} end in week {end:.0f}, after week "
               f"{MAX_WEEKS:g}", "sessions")  # fmt: skip
    return Arm(name, n, therapy, sessions, per_week, minutes, reps, start, days, t.text("note", ""))


def _published(path: Path, i: int, data: Any, arms: dict[str, Arm], measures: set[str]) -> Published:
    t = _Table(path, f"published[{i}]", data, _PUBLISHED_KEYS)
    if t.has("contrast") == t.has("arm"):
        t.fail("give exactly one of contrast = [A, B] and arm = A")
    if t.has("contrast"):
        pair = t.data["contrast"]
        if not isinstance(pair, list) or len(pair) != 2 or not all(isinstance(x, str) for x in pair):
            t.fail(f"expected two arm names, got {pair!r}", "contrast")
        if pair[0] == pair[1]:
            t.fail(f"an arm against itself: {pair!r}", "contrast")
        names: tuple[str, ...] = (str(pair[0]), str(pair[1]))
        value_key, other = "diff", "change"
    else:
        names = (t.text("arm"),)
        value_key, other = "change", "diff"
    for name in names:
        if name not in arms:
            t.fail(f"no arm {name!r} (arms: {', '.join(arms)})", "contrast" if len(names) == 2 else "arm")
    if t.has(other):
        t.fail(f"{other} is for {'a contrast' if other == 'diff' else 'one arm'}; this row has {value_key}", other)
    measure = t.text("measure")
    if measure not in MEASURES:
        t.fail(f"expected one of {', '.join(MEASURES)}, got {measure!r}", "measure")
    if measure not in measures:
        t.fail(f"no [[outcome]] measures {measure!r}", "measure")
    week = t.number("week", 0.0, lo_open=True)
    value = t.number(value_key, -math.inf) if t.has(value_key) else None
    ci = t.interval("ci") if t.has("ci") else None
    if (value is None) != (ci is None):
        t.fail(f"give {value_key} and ci together")
    smd = t.number("smd", -math.inf) if t.has("smd") else None
    smd_ci = t.interval("smd_ci") if t.has("smd_ci") else None
    if (smd is None) != (smd_ci is None):
        t.fail("give smd and smd_ci together")
    if measure == "other":
        if len(names) != 2:
            t.fail("a row on measure 'other' must be a contrast")
        finding = t.text("finding")
        if finding not in FINDINGS:
            t.fail(f"expected one of {', '.join(FINDINGS)}, got {finding!r}", "finding")
        if value is not None or smd is not None:
            t.fail("a row on measure 'other' states a finding, not a number (diff/smd)")
        return Published(names, week, measure, None, None, None, None, t.text("source"), t.text("note", ""), finding)
    if t.has("finding"):
        t.fail("only for measure 'other' (rows with numbers are compared on them)", "finding")
    if measure == "fm_ue" and value is None:
        t.fail(f"a row on the FM-UE needs {value_key} and ci")
    if measure != "fm_ue" and smd is None:
        t.fail(f"a row on {measure} is compared by its standardized effect: give smd and smd_ci")
    for v, c, key in ((value, ci, "ci"), (smd, smd_ci, "smd_ci")):
        if v is not None and c is not None and not c[0] <= v <= c[1]:
            t.fail(f"the estimate {v:g} lies outside its interval [{c[0]:g}, {c[1]:g}]", key)
    return Published(names, week, measure, value, ci, smd, smd_ci, t.text("source"), t.text("note", ""))


def load_protocol(path: str | Path) -> Protocol:
    """Read and check a protocol file.

    Parameters
    ----------
    path : path-like
        A TOML file (see the module docstring), or the name of a shipped protocol (``lo2010``).

    Raises
    ------
    ProtocolError
        The file is missing, not TOML, or has a missing, unknown or invalid key (named).
    """
    p = Path(path)
    if not p.suffix and not p.exists() and (PROTOCOLS / f"{p.name}.toml").is_file():
        p = PROTOCOLS / f"{p.name}.toml"
    if not p.is_file():
        shipped = ", ".join(x.stem for x in shipped_protocols())
        raise ProtocolError(f"{p}: no such protocol file (shipped: {shipped})")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ProtocolError(f"{p}: not a valid TOML file: {exc}") from None
    root = _Table(p, "protocol", data, ("trial", "population", "arm", "outcome", "published"))
    for key in ("trial", "population", "arm", "outcome", "published"):
        if not root.has(key):
            root.fail(f"no [{key}] table" if key in ("trial", "population") else f"no [[{key}]] entries")
    trial = _Table(p, "trial", data["trial"], _TRIAL_KEYS)
    role = trial.text("role")
    if role not in ROLES:
        trial.fail(f"expected one of {', '.join(ROLES)}, got {role!r}", "role")
    pop = _Table(p, "population", data["population"], _POPULATION_KEYS)
    n = pop.count("n", 2)
    for key in ("arm", "outcome", "published"):
        if not isinstance(data[key], list) or not data[key]:
            root.fail(f"expected one or more [[{key}]] tables", key)
    default_n = max(1, n // len(data["arm"]))
    arms: dict[str, Arm] = {}
    for i, entry in enumerate(data["arm"]):
        arm = _arm(p, i, entry, default_n)
        if arm.name in arms:
            raise ProtocolError(f"{p}: arm {arm.name!r} given twice")
        arms[arm.name] = arm
    if len(arms) < 2:
        root.fail("a trial needs at least two arms", "arm")
    randomized = sum(a.n for a in arms.values())
    if randomized > n:
        pop.fail(f"{n}, fewer than the {randomized} patients its arms' n add up to", "n")
    outcomes = []
    for i, entry in enumerate(data["outcome"]):
        t = _Table(p, f"outcome[{i}]", entry, _OUTCOME_KEYS)
        measure = t.text("measure")
        if measure not in MEASURES:
            t.fail(f"expected one of {', '.join(MEASURES)}, got {measure!r}", "measure")
        weeks = t.data.get("weeks")
        if not isinstance(weeks, list) or not weeks:
            t.fail(f"expected a list of weeks, got {weeks!r}", "weeks")
        outcomes.append(Outcome(measure, tuple(t._number(w, "weeks", 0.0, MAX_WEEKS, lo_open=True) for w in weeks)))
    measures = {o.measure for o in outcomes}
    published = tuple(_published(p, i, entry, arms, measures) for i, entry in enumerate(data["published"]))
    assessed = {w for o in outcomes for w in o.weeks}
    for i, row in enumerate(published):
        if row.week not in assessed:
            raise ProtocolError(f"{p}: published[{i}].week: {row.week:g} is not an assessment week "
                                f"(outcome weeks: {', '.join(f'{w:g}' for w in sorted(assessed))})")  # fmt: skip
    return Protocol(
        path=p.resolve(),
        name=trial.name("name"),
        citation=trial.text("citation"),
        role=role,
        note=trial.text("note", ""),
        n=n,
        days_since_stroke=pop.pair("days_since_stroke", 0.0),
        fm_ue_baseline=pop.pair("fm_ue_baseline", 0.0, 66.0),
        arms=tuple(arms.values()),
        outcomes=tuple(outcomes),
        published=published,
    )


def shipped_protocols() -> list[Path]:
    """The protocol files shipped in ``sims/data/protocols``, by name."""
    return sorted(PROTOCOLS.glob("*.toml"))
