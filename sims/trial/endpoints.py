"""A trial's primary endpoint, chosen by name from a registry (``camdp trial --endpoint NAME``).

An :class:`Endpoint` reads one number from a finished course (the
:class:`~sims.trial.results.CourseResult` of :func:`sims.trial.course.run_course`: its baseline and
post-course probe summaries and its rated FM-UE), and says what it is and in which unit, for the
report, the figures and the analysis plan.
The built-in ones:

- ``fm_proxy_change`` (the default): the change of the probe's continuous Fugl-Meyer-like composite
  (0-66), baseline to post. It is the least noisy and, on the planar arm, sees small recoveries;
- ``fm_ue_true_change``: the change of the Fugl-Meyer upper extremity without rater error (the
  items the probe measures, the rest imputed; :func:`low_layer.outcomes.fugl_meyer.fugl_meyer_ue`);
- ``fm_ue_change``: the change of the FM-UE as a rater records it (the card's SEM, whole points),
  the scale of a real trial and of the MCID.

A study of its own registers another with :func:`register_endpoint`; every course then carries it
as ``course.endpoint``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType
from typing import Final

from sims.errors import SimsError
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
    """

    name: str
    description: str
    label: str
    value: Callable[[CourseResult], float]

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise EndpointError(f"endpoint name: expected an identifier such as 'fm_ue_change', got {self.name!r}")
        if not callable(self.value):
            raise EndpointError(f"endpoint {self.name!r}: value must be callable, got {type(self.value).__name__}")


def _probe_change(key: str) -> Callable[[CourseResult], float]:
    def change(course: CourseResult) -> float:
        return float(getattr(course.post, key)) - float(getattr(course.baseline, key))

    return change


def _rated_change(course: CourseResult) -> float:
    return float(course.fm_ue_post) - float(course.fm_ue_baseline)


_TIMES = (
    "from the baseline probe (start of session 1) to the post-course probe (rested, one interval after the last "
    "session)"
)
_ENDPOINTS: dict[str, Endpoint] = {}
#: Every endpoint by name (read-only; :func:`register_endpoint` adds one).
ENDPOINTS: Final = MappingProxyType(_ENDPOINTS)
#: The endpoint of a trial that names none.
DEFAULT_ENDPOINT: Final = "fm_proxy_change"


def register_endpoint(new: Endpoint) -> Endpoint:
    """Add an endpoint to :data:`ENDPOINTS` (a name already there is refused); returns it."""
    if not isinstance(new, Endpoint):
        raise EndpointError(f"register_endpoint: expected an Endpoint, got {type(new).__name__}")
    if new.name in _ENDPOINTS:
        raise EndpointError(f"endpoint {new.name!r} is already registered")
    _ENDPOINTS[new.name] = new
    return new


def endpoint(name: str, option: str = "--endpoint") -> Endpoint:
    """The endpoint called ``name``; an unknown one is refused naming ``option`` and the known ones."""
    if name not in _ENDPOINTS:
        raise EndpointError(f"{option}: unknown endpoint {name!r}; known: {', '.join(sorted(_ENDPOINTS))}")
    return _ENDPOINTS[name]


register_endpoint(
    Endpoint(
        "fm_proxy_change",
        f"change of the Fugl-Meyer-like probe proxy (0-66) {_TIMES}",
        "FM-proxy",
        _probe_change("fm_proxy"),
    )
)
register_endpoint(
    Endpoint(
        "fm_ue_true_change",
        f"change of the Fugl-Meyer upper extremity without rater error (0-66) {_TIMES}",
        "error-free FM-UE",
        _probe_change("fm_ue_true"),
    )
)
register_endpoint(
    Endpoint(
        "fm_ue_change",
        f"change of the Fugl-Meyer upper extremity as a rater records it (0-66, the card's SEM) {_TIMES}",
        "rated FM-UE",
        _rated_change,
    )
)
