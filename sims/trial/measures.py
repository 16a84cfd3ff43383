"""Outcome measures of the unassisted probe, chosen by name from a registry.

A :class:`Measure` reads one number from a probe's summary (a
:class:`~sims.trial.results.ProbeSummary`, what a course keeps of its baseline and post-course
probes) and says what it is, in which unit, on which probes it exists and which direction is better.
Every measure is a trial endpoint too: its change from the baseline probe to the post-course probe,
signed so that a positive number is an improvement (:attr:`Measure.endpoint_name`: ``NAME_change``
when higher is better, ``NAME_reduction`` when lower is; :mod:`sims.trial.endpoints`), so that
``camdp trial --endpoint hold_drift_reduction`` works as ``--endpoint fm_proxy_change`` does.

The built-in ones (:data:`MEASURES`), with their sources in :mod:`low_layer.outcomes`:

- ``fm_proxy``, ``fm_ue_true``: the probe's continuous Fugl-Meyer-like composite and the Fugl-Meyer
  upper extremity without rater error (0-66 points);
- ``nihss_motor_arm``: the NIHSS item-5 estimate (0-4, lower is better);
- ``rom_fraction``: the active range of motion as a share of the probe's (the planar joints' mean,
  the 3D movement items' mean reach);
- planar probe only: ``peak_speed`` (m/s), ``speed_fraction``, ``sparc`` and ``ldj`` (smoothness:
  higher, nearer zero, is smoother; Balasubramanian et al. 2015), ``hold_drift`` (rad, lower is
  better);
- 3D probe only: ``work_area_ratio`` (the work area left at full abduction load, Sukal, Ellis &
  Dewald 2007).

A study of its own adds one with :func:`register_measure`, as a function of the probe summary; a
quantity the summary does not hold needs the probe to report it first (:func:`sims.trial.course.probe_summary`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType
from typing import Final, Literal

from sims.errors import SimsError
from sims.trial.results import ProbeSummary

__all__ = ["MEASURES", "PROBE_KINDS", "Measure", "MeasureError", "measure", "register_measure"]

#: The probes a course can run: the planar arm's and the 3D arm's
#: (:class:`ProbeSummary.kind <sims.trial.results.ProbeSummary>`).
PROBE_KINDS: Final = ("planar", "3d")


class MeasureError(SimsError):
    """An unknown or malformed measure, or one a probe does not give; the message names it."""


@dataclass(frozen=True)
class Measure:
    """One outcome measure of the probe.

    Attributes
    ----------
    name : str
        Its key (an identifier); the endpoint of its change is :attr:`endpoint_name`.
    description : str
        What it measures, for reports and the analysis plan.
    label : str
        What tables and axis labels call it.
    unit : str
        Its unit (``"points"``, ``"m/s"``, ``"rad"``, ``"fraction"``, ...).
    read : callable
        ``read(probe) -> float or None``: the measure of one probe summary (None when the probe did
        not give it, e.g. a smoothness with no reach).
    probes : tuple of str
        The probe kinds that give it (:data:`PROBE_KINDS`).
    better : {"higher", "lower"}
        Which direction is an improvement.
    fm_scale : bool
        Whether it is on the Fugl-Meyer upper extremity's 0-66 scale, where the FM-UE's MCID judges a
        difference (the robust trial's ``p_mcid``).
    """

    name: str
    description: str
    label: str
    unit: str
    read: Callable[[ProbeSummary], float | None]
    probes: tuple[str, ...] = PROBE_KINDS
    better: Literal["higher", "lower"] = "higher"
    fm_scale: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise MeasureError(f"measure name: expected an identifier such as 'fm_proxy', got {self.name!r}")
        if not callable(self.read):
            raise MeasureError(f"measure {self.name!r}: read must be callable, got {type(self.read).__name__}")
        probes = tuple(self.probes) if isinstance(self.probes, tuple | list) else ()
        if not probes or any(p not in PROBE_KINDS for p in probes):
            raise MeasureError(f"measure {self.name!r}: probes must be some of {PROBE_KINDS}, got {self.probes!r}")
        object.__setattr__(self, "probes", probes)
        if self.better not in ("higher", "lower"):
            raise MeasureError(f"measure {self.name!r}: better must be 'higher' or 'lower', got {self.better!r}")

    @property
    def endpoint_name(self) -> str:
        """The endpoint of its change, signed so that positive is better: ``NAME_change`` or ``NAME_reduction``."""
        return f"{self.name}_change" if self.better == "higher" else f"{self.name}_reduction"

    def value(self, probe: ProbeSummary, where: str = "probe") -> float:
        """The measure of ``probe``; a probe that does not give it (or no finite value) is refused naming ``where``."""
        if probe.kind not in self.probes:
            raise MeasureError(
                f"{where}: the {probe.kind} probe does not measure {self.name!r} (it is measured by the "
                f"{' and '.join(self.probes)} probe{'s' if len(self.probes) > 1 else ''})"
            )
        got = self.read(probe)
        if got is None or not math.isfinite(float(got)):
            raise MeasureError(f"{where}: {self.name!r} was not measured (no finite value: {got!r})")
        return float(got)


_MEASURES: dict[str, Measure] = {}
#: Every measure by name (read-only; :func:`register_measure` adds one).
#:
#: :meta hide-value:
MEASURES: Final = MappingProxyType(_MEASURES)


def register_measure(new: Measure) -> Measure:
    """Add a measure to :data:`MEASURES` (a name already there is refused); returns it.

    Its change is then an endpoint (:attr:`Measure.endpoint_name`) of every trial run afterwards in
    this process.
    """
    if not isinstance(new, Measure):
        raise MeasureError(f"register_measure: expected a Measure, got {type(new).__name__}")
    if new.name in _MEASURES:
        raise MeasureError(f"measure {new.name!r} is already registered")
    _MEASURES[new.name] = new
    return new


def measure(name: str, option: str = "measure") -> Measure:
    """The measure called ``name``; an unknown one is refused naming ``option`` and the known ones."""
    if name not in _MEASURES:
        raise MeasureError(f"{option}: unknown measure {name!r}; known: {', '.join(sorted(_MEASURES))}")
    return _MEASURES[name]


def _mean(values: tuple[float, ...]) -> float | None:
    return sum(values) / len(values) if values else None


_PLANAR: Final = ("planar",)
for _m in (
    Measure("fm_proxy", "the Fugl-Meyer-like probe proxy (0-66)", "FM-proxy", "points",
            lambda p: p.fm_proxy, fm_scale=True),
    Measure("fm_ue_true", "the Fugl-Meyer upper extremity without rater error (0-66)", "error-free FM-UE", "points",
            lambda p: p.fm_ue_true, fm_scale=True),
    Measure("nihss_motor_arm", "the NIHSS motor-arm item (item 5) estimate (0-4)", "NIHSS motor arm", "points",
            lambda p: float(p.nihss_motor_arm), better="lower"),
    Measure("rom_fraction", "the active range of motion as a share of the probe's (the joints' or items' mean)",
            "ROM fraction", "fraction", lambda p: _mean(p.rom_fraction)),
    Measure("peak_speed", "the median peak hand speed of the probe's reaches", "peak hand speed", "m/s",
            lambda p: p.peak_speed, probes=_PLANAR),
    Measure("speed_fraction", "the median peak hand speed over the reference reach's (0-1)", "speed fraction",
            "fraction", lambda p: p.speed_fraction, probes=_PLANAR),
    Measure("sparc", "the median SPARC smoothness of the reaches' speed profiles (higher is smoother)", "SPARC",
            "dimensionless", lambda p: p.sparc, probes=_PLANAR),
    Measure("ldj", "the median log dimensionless jerk of the reaches (higher is smoother)", "LDJ", "dimensionless",
            lambda p: p.ldj, probes=_PLANAR),
    Measure("hold_drift", "how far the held arm sank below the target in the hold (shoulder flexion)", "hold drift",
            "rad", lambda p: p.hold_drift, probes=_PLANAR, better="lower"),
    Measure("work_area_ratio", "the share of the reaching work area left at full abduction load (Sukal et al. 2007)",
            "work-area ratio", "fraction", lambda p: p.work_area_ratio, probes=("3d",)),
):  # fmt: skip
    register_measure(_m)
