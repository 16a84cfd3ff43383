"""Torque saturation, bumpless (rate-limited) switching and safety stops, common to all controllers.

Every commanded exo torque passes through :class:`Supervisor.filter`:

1. **Safety check** on what the exo measures: joint angle within the exo's range shrunk by
   ``range_margin``, joint speed below ``max_speed``, interaction torque below ``max_interaction``
   (and a finite command). The first violation latches a *safety stop*: from then on the target is
   the fallback torque (the transparent controller's: the exo keeps carrying its own weight, so it
   neither drops onto the arm nor pushes it), and a :class:`SafetyEvent` is recorded.
2. **Saturation** at the motor limits ``|tau| <= tau_max`` (MuJoCo's ``ctrlrange`` would clamp
   silently; clamping here makes the applied torque the logged one).
3. **Rate limit** ``|tau_k - tau_{k-1}| <= R dt`` with ``R = rate_limit`` N m/s (default 200 N m/s,
   i.e. 1 N m per 5 ms control period: a full-scale 60 N m change takes 0.3 s, slower than the
   patient's reflex latency is short, so switches never jolt the arm). Switching controllers only
   changes the target; the applied torque slews from the previous one (bumpless transfer), including
   across blocks (the last torque is part of the carried-over state).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..jit import compiled
from .base import ControllerError, Observation, Pair, check_param

__all__ = ["SafetyEvent", "SafetyLimits", "Supervisor", "slew", "within_limits"]


@dataclass(frozen=True)
class SafetyLimits:
    """Limits enforced by :class:`Supervisor`.

    Attributes
    ----------
    rate_limit : float
        Torque slew-rate limit, N m/s, > 0.
    range_margin : float
        Safety stop when an exo angle comes within this distance of its mechanical stop, rad.
    max_speed : float
        Safety stop above this exo joint speed, rad/s (therapy reaches peak near 1.5 rad/s).
    max_interaction : tuple of float, length 2
        Safety stop above this interaction torque per joint, N m (shoulder, elbow).
    """

    rate_limit: float = 200.0
    range_margin: float = 0.02
    max_speed: float = 6.0
    max_interaction: tuple[float, float] = (40.0, 25.0)

    def __post_init__(self) -> None:
        check_param("rate_limit", self.rate_limit, 1e-6, 1e6)
        check_param("range_margin", self.range_margin, 0.0, 1.0)
        check_param("max_speed", self.max_speed, 1e-6, 1e3)
        if len(self.max_interaction) != 2:
            raise ControllerError(f"max_interaction: expected (shoulder, elbow), got {self.max_interaction!r}")
        for j in range(2):
            check_param(f"max_interaction[{j}]", self.max_interaction[j], 1e-6, 1e4)


@dataclass(frozen=True)
class SafetyEvent:
    """A latched safety stop.

    Attributes
    ----------
    time : float
        Block time, s.
    kind : str
        ``"joint_range"``, ``"velocity"``, ``"interaction"`` or ``"bad_command"``.
    message : str
        Human-readable detail.
    """

    time: float
    kind: str
    message: str


_JOINTS = ("shoulder", "elbow")


class Supervisor:
    """Applies safety checks, saturation and the rate limit to each command.

    Parameters
    ----------
    torque_limit : array_like, shape (2,)
        Motor limits, N m.
    joint_range : array_like, shape (2, 2)
        Exo joint ranges ``[[lo, hi], [lo, hi]]``, rad.
    dt : float
        Control period, s.
    limits : SafetyLimits
    tau0 : array_like, shape (2,), optional
        Torque applied just before the first command (bumpless start), default zeros.
    """

    def __init__(
        self,
        torque_limit: ArrayLike,
        joint_range: ArrayLike,
        dt: float,
        limits: SafetyLimits | None = None,
        tau0: ArrayLike | None = None,
    ) -> None:
        self.limits = SafetyLimits() if limits is None else limits
        lim = np.asarray(torque_limit, dtype=np.float64)
        rng = np.asarray(joint_range, dtype=np.float64)
        self._lim = (float(lim[0]), float(lim[1]))
        self._lo = tuple(float(x) for x in rng[:, 0] + self.limits.range_margin)
        self._hi = tuple(float(x) for x in rng[:, 1] - self.limits.range_margin)
        self._imax = self.limits.max_interaction
        v = float(self.limits.max_speed)
        bounds = (self._lo[0], self._hi[0], self._lo[1], self._hi[1], v, *map(float, self._imax))
        #: Constants of :func:`within_limits` and :func:`slew`: the bounds, the motor limits, the rate step.
        self.constants: NDArray[np.float64] = np.array((*bounds, *self._lim, self.limits.rate_limit * dt))
        t0 = np.zeros(2) if tau0 is None else np.clip(np.asarray(tau0, dtype=np.float64), -lim, lim)
        self._s = np.array((float(t0[0]), float(t0[1]), 0.0))  # last torque, stopped (1.0)
        self._event: SafetyEvent | None = None

    @property
    def last(self) -> Pair:
        """The torque applied last, N m."""
        x0, x1 = self._s[:2].tolist()
        return x0, x1

    @property
    def event(self) -> SafetyEvent | None:
        """The latched safety stop, if any."""
        return self._event

    @event.setter
    def event(self, value: SafetyEvent | None) -> None:
        self._event = value
        self._s[2] = 0.0 if value is None else 1.0

    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The constants and the state ``(last0, last1, stopped)`` (this supervisor's own: a compiled loop
        advances it in place and sets ``stopped``; :attr:`event` is then set from :meth:`violation`).
        """  # noqa: D205
        return self.constants, self._s

    @property
    def torque_limit(self) -> Pair:
        """Motor limits, N m."""
        return self._lim

    @property
    def stopped(self) -> bool:
        """Whether a safety stop has latched."""
        return self.event is not None

    def violation(self, obs: Observation, tau: Pair) -> SafetyEvent:
        """The first limit ``obs``/``tau`` violate, described (once :func:`within_limits` has failed)."""
        q, dq, ti = obs.q, obs.dq, obs.tau_int
        lo, hi, imax, vmax = self._lo, self._hi, self._imax, self.limits.max_speed
        for j in range(2):
            if not lo[j] <= q[j] <= hi[j]:
                return SafetyEvent(
                    obs.t, "joint_range", f"exo {_JOINTS[j]} at {q[j]:.3f} rad, outside [{lo[j]:.3f}, {hi[j]:.3f}]"
                )
            if not abs(dq[j]) <= vmax:
                return SafetyEvent(obs.t, "velocity", f"exo {_JOINTS[j]} at {dq[j]:.2f} rad/s exceeds {vmax} rad/s")
            if not abs(ti[j]) <= imax[j]:
                return SafetyEvent(
                    obs.t, "interaction", f"interaction torque {ti[j]:.1f} N m at {_JOINTS[j]} exceeds {imax[j]} N m"
                )
        return SafetyEvent(obs.t, "bad_command", f"non-finite torque command {tau}")

    def filter(self, tau: Pair, obs: Observation, fallback: Callable[[Observation], Pair] | None) -> Pair:
        """The torque to apply now, ``(shoulder, elbow)``, N m.

        Parameters
        ----------
        tau : tuple of float, length 2
            The active controller's command.
        obs : Observation
            The measurements it was computed from.
        fallback : callable, optional
            ``fallback(obs)`` gives the safe command (the transparent controller's ``torque``), used
            after a stop; None: zero torque.
        """
        c = self.constants
        if self._event is None:
            (q0, q1), (v0, v1), (i0, i1) = obs.q, obs.dq, obs.tau_int
            if not within_limits(c, q0, q1, v0, v1, i0, i1, tau[0], tau[1]):
                self.event = self.violation(obs, tau)
        if self._event is not None:
            tau = (0.0, 0.0) if fallback is None else fallback(obs)
        x0, x1 = slew(c, self._s, tau[0], tau[1])
        return x0, x1


@compiled
def within_limits(
    c: NDArray[np.float64], q0: float, q1: float, v0: float, v1: float, i0: float, i1: float, t0: float, t1: float
) -> bool:
    """The safety check: angles, speeds and interaction torques within ``c``'s bounds, a finite command (NaN fails)."""
    lo0, hi0, lo1, hi1, vmax, imax0, imax1 = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    return (
        lo0 <= q0 <= hi0
        and lo1 <= q1 <= hi1
        and -vmax <= v0 <= vmax
        and -vmax <= v1 <= vmax
        and -imax0 <= i0 <= imax0
        and -imax1 <= i1 <= imax1
        and -math.inf < t0 + t1 < math.inf
    )


@compiled
def slew(c: NDArray[np.float64], s: NDArray[np.float64], x0: float, x1: float) -> tuple[float, float]:
    """Saturate at the motor limits ``c[7:9]``, then rate-limit by ``c[9]`` from the last torque ``s[:2]`` (updated)."""
    l0, l1, step = c[7], c[8], c[9]
    p0, p1 = s[0], s[1]
    x0 = l0 if x0 > l0 else -l0 if x0 < -l0 else x0
    x1 = l1 if x1 > l1 else -l1 if x1 < -l1 else x1
    x0 = p0 + step if x0 > p0 + step else p0 - step if x0 < p0 - step else x0
    x1 = p1 + step if x1 > p1 + step else p1 - step if x1 < p1 - step else x1
    s[0], s[1] = x0, x1
    return x0, x1
