"""A trial's primary endpoint, chosen by name from a registry (``camdp trial --endpoint NAME``).

An :class:`Endpoint` reads one number from a finished course (the
:class:`~sims.trial.results.CourseResult` of :func:`sims.trial.course.run_course`: its baseline and
post-course probe summaries and its rated FM-UE), and says what it is and in which unit, for the
report, the figures and the analysis plan. A higher endpoint is a better one.

Every outcome measure of the probe (:data:`sims.trial.measures.MEASURES`) gives one: its change
from the baseline probe to the post-course probe, ``NAME_change`` (or ``NAME_reduction``, baseline
minus post, for a measure where lower is better, such as ``nihss_motor_arm_reduction``). Among them:

- ``fm_proxy_change`` (the default): the change of the probe's continuous Fugl-Meyer-like composite
  (0-66). It is the least noisy and, on the planar arm, sees small recoveries;
- ``fm_ue_true_change``: the change of the Fugl-Meyer upper extremity without rater error (the
  items the probe measures, the rest imputed; :func:`low_layer.outcomes.fugl_meyer.fugl_meyer_ue`).

And one that is not a probe measure:

- ``fm_ue_change``: the change of the FM-UE as a rater records it (the card's SEM, whole points),
  the scale of a real trial and of the MCID.

A study of its own registers a measure (:func:`sims.trial.measures.register_measure`), whose change
is then an endpoint, or any other endpoint with :func:`register_endpoint`; every course then
carries the trial's as ``course.endpoint``. :data:`ENDPOINTS` lists both kinds.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Final

from sims.errors import SimsError
from sims.trial.measures import MEASURES, PROBE_KINDS, Measure
from sims.trial.results import CourseResult

__all__ = ["DEFAULT_ENDPOINT", "ENDPOINTS", "Endpoint", "EndpointError", "endpoint", "register_endpoint"]


class EndpointError(SimsError):
    """An unknown or malformed endpoint; the message names it."""


@dataclass(frozen=True)
class Endpoint:
    """One primary endpoint of a trial.

    Attributes
    ----------
    name : str
        Its key (``--endpoint``; ``trial.json``'s ``endpoint``).
    description : str
        What it measures, for the report and the analysis plan.
    label : str
        What tables and axis labels call it, followed by "points" or "change", e.g. ``"FM-proxy"``.
    value : callable
        ``value(course) -> float``: the endpoint of one finished course (a
        :class:`~sims.trial.results.CourseResult`).
    probes : tuple of str
        The probe kinds whose courses have it (:data:`sims.trial.measures.PROBE_KINDS`: a measure of
        the planar probe alone is no endpoint of a trial on ``arm4``).
    unit : str
        Its unit (``"points"`` on the clinical scales).
    what : str
        What it is of the measure, for axis labels: ``"change"`` or ``"reduction"``.
    fm_scale : bool
        Whether it is on the FM-UE's 0-66 scale, where the FM-UE's MCID judges a difference (a robust
        trial, ``--uncertainty``, needs one that is).
    """

    name: str
    description: str
    label: str
    value: Callable[[CourseResult], float]
    probes: tuple[str, ...] = PROBE_KINDS
    unit: str = "points"
    what: str = "change"
    fm_scale: bool = False

    @property
    def quantity(self) -> str:
        """The label with the unit, for table heads: ``"FM-proxy points"``, ``"hold drift, rad"``."""
        return f"{self.label} {self.unit}" if self.unit == "points" else f"{self.label}, {self.unit}"

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise EndpointError(f"endpoint name: expected an identifier such as 'fm_ue_change', got {self.name!r}")
        if not callable(self.value):
            raise EndpointError(f"endpoint {self.name!r}: value must be callable, got {type(self.value).__name__}")

    def check_probe(self, kind: str, option: str = "--endpoint") -> None:
        """Refuse, naming ``option``, an endpoint that the ``kind`` probe (``"planar"`` or ``"3d"``) does not give."""
        if kind not in self.probes:
            raise EndpointError(
                f"{option}: {self.name!r} is not measured by the {kind} probe of this arm (only by the "
                f"{' and '.join(self.probes)} probe)"
            )


def _measure_change(m: Measure) -> Callable[[CourseResult], float]:
    """A course's change of ``m``, baseline to post, signed so that positive is better."""
    sign = 1.0 if m.better == "higher" else -1.0

    def change(course: CourseResult) -> float:
        return sign * (m.value(course.post, "post-course probe") - m.value(course.baseline, "baseline probe"))

    return change


@functools.cache
def _measure_endpoint(m: Measure) -> Endpoint:
    """The endpoint of ``m``'s change (:attr:`~sims.trial.measures.Measure.endpoint_name`)."""
    what = "change" if m.better == "higher" else "reduction"
    return Endpoint(
        m.endpoint_name, f"{what} of {m.description} {_TIMES}", m.label, _measure_change(m), m.probes, m.unit, what,
        m.fm_scale,
    )  # fmt: skip


def _rated_change(course: CourseResult) -> float:
    return float(course.fm_ue_post) - float(course.fm_ue_baseline)


_TIMES = (
    "from the baseline probe (start of session 1) to the post-course probe (rested, one interval after the last "
    "session)"
)
_ENDPOINTS: dict[str, Endpoint] = {}


def _known() -> dict[str, Endpoint]:
    """The registered endpoints, then one per registered measure whose name none of them takes."""
    derived = {m.endpoint_name: m for m in MEASURES.values()}
    return _ENDPOINTS | {k: _measure_endpoint(m) for k, m in derived.items() if k not in _ENDPOINTS}


class _Registry(Mapping[str, Endpoint]):
    """:func:`_known` as a read-only mapping, always current."""

    def __getitem__(self, name: str) -> Endpoint:
        return _known()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(_known())

    def __len__(self) -> int:
        return len(_known())


#: Every endpoint by name: those registered with :func:`register_endpoint` and the change of every
#: measure of :data:`sims.trial.measures.MEASURES` (read-only).
#:
#: :meta hide-value:
ENDPOINTS: Final[Mapping[str, Endpoint]] = _Registry()
#: The endpoint of a trial that names none.
DEFAULT_ENDPOINT: Final = "fm_proxy_change"


def register_endpoint(new: Endpoint) -> Endpoint:
    """Add an endpoint to :data:`ENDPOINTS` (a name already there is refused); returns it."""
    if not isinstance(new, Endpoint):
        raise EndpointError(f"register_endpoint: expected an Endpoint, got {type(new).__name__}")
    if new.name in ENDPOINTS:
        raise EndpointError(f"endpoint {new.name!r} is already registered")
    _ENDPOINTS[new.name] = new
    return new


def endpoint(name: str, option: str = "--endpoint") -> Endpoint:
    """The endpoint called ``name``; an unknown one is refused naming ``option`` and the known ones."""
    known = _known()
    if name not in known:
        raise EndpointError(f"{option}: unknown endpoint {name!r}; known: {', '.join(sorted(known))}")
    return known[name]


register_endpoint(
    Endpoint(
        "fm_ue_change",
        f"change of the Fugl-Meyer upper extremity as a rater records it (0-66, the card's SEM) {_TIMES}",
        "rated FM-UE",
        _rated_change,
        fm_scale=True,
    )
)
