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
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..jit import inlined
from ..layout import Layout
from .base import (
    OBSERVATION_ROWS,
    ControllerError,
    Observation,
    Pair,
    check_param,
    check_per_joint,
    observation_array,
    spread,
)

__all__ = ["LIMITS", "STATE", "SafetyEvent", "SafetyLimits", "Supervisor", "slew", "within_limits"]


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
    max_interaction : tuple of float, length 2 or n_joints
        Safety stop above this interaction torque per joint, N m (a ``(shoulder, elbow)`` pair is spread
        over an arm's joints by their groups).
    """

    rate_limit: float = 200.0
    range_margin: float = 0.02
    max_speed: float = 6.0
    max_interaction: tuple[float, ...] = (40.0, 25.0)

    def __post_init__(self) -> None:
        check_param("rate_limit", self.rate_limit, 1e-6, 1e6)
        check_param("range_margin", self.range_margin, 0.0, 1.0)
        check_param("max_speed", self.max_speed, 1e-6, 1e3)
        check_per_joint("max_interaction", self.max_interaction, 1e-6, 1e4)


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

#: The supervisor's constants: the speed bound and the rate step (N m per control period); per joint
#: the angle bounds (the exo range shrunk by the margin), the interaction bound and the motor limit.
LIMITS: Final = Layout(
    "supervisor constants",
    scalars=("max_speed", "rate_step"),
    joints=("low", "high", "max_interaction", "torque_limit"),
)
#: The supervisor's state: a latched stop (1.0); per joint the torque applied last.
STATE: Final = Layout("supervisor state", scalars=("stopped",), joints=("last",))
_VMAX, _STEP = LIMITS.indices("max_speed", "rate_step")
_LO, _HI, _IMAX, _TLIM = LIMITS.indices("low", "high", "max_interaction", "torque_limit")
_STOPPED, _LAST = STATE.indices("stopped", "last")
_Q, _DQ, _TAU_INT = OBSERVATION_ROWS.index("q"), OBSERVATION_ROWS.index("dq"), OBSERVATION_ROWS.index("tau_int")


class Supervisor:
    """Applies safety checks, saturation and the rate limit to each command.

    Parameters
    ----------
    torque_limit : array_like, shape (n,)
        Motor limits, N m.
    joint_range : array_like, shape (n, 2)
        Exo joint ranges ``[[lo, hi], ...]``, rad.
    dt : float
        Control period, s.
    limits : SafetyLimits
    tau0 : array_like, shape (n,), optional
        Torque applied just before the first command (bumpless start), default zeros.
    joint_groups : tuple of int, length n, optional
        Each joint's group (0 shoulder, 1 elbow) spreading a ``(shoulder, elbow)`` ``max_interaction``
        (default: the planar arm's ``(0, 1)``).
    joint_names : tuple of str, length n, optional
        For messages (default ``("shoulder", "elbow")``).
    """

    def __init__(
        self,
        torque_limit: ArrayLike,
        joint_range: ArrayLike,
        dt: float,
        limits: SafetyLimits | None = None,
        tau0: ArrayLike | None = None,
        joint_groups: tuple[int, ...] = (0, 1),
        joint_names: tuple[str, ...] = _JOINTS,
    ) -> None:
        self.limits = SafetyLimits() if limits is None else limits
        lim = np.asarray(torque_limit, dtype=np.float64)
        rng = np.asarray(joint_range, dtype=np.float64)
        n = lim.shape[0]
        if rng.shape != (n, 2) or len(joint_groups) != n or len(joint_names) != n:
            raise ControllerError(
                f"joint_range, joint_groups, joint_names: expected ({n}, 2), {n} and {n} for {n} motor limits, "
                f"got {rng.shape}, {len(joint_groups)}, {len(joint_names)}"
            )
        self._names = tuple(joint_names)
        self._lim = tuple(float(x) for x in lim)
        self._lo = tuple(float(x) for x in rng[:, 0] + self.limits.range_margin)
        self._hi = tuple(float(x) for x in rng[:, 1] - self.limits.range_margin)
        self._imax = spread(
            self.limits.max_interaction, tuple(joint_groups), "SafetyLimits.max_interaction", tuple(joint_names)
        )
        v = float(self.limits.max_speed)
        #: Constants of :func:`within_limits` and :func:`slew` (:data:`LIMITS`): scalars and per joint.
        self.constants, self.joint_constants = LIMITS.pack(
            {
                "max_speed": v,
                "rate_step": self.limits.rate_limit * dt,
                "low": self._lo,
                "high": self._hi,
                "max_interaction": tuple(map(float, self._imax)),
                "torque_limit": self._lim,
            },
            len(self._lim),
        )
        t0 = np.zeros(n) if tau0 is None else np.clip(np.asarray(tau0, dtype=np.float64), -lim, lim)
        if t0.shape != (n,):
            raise ControllerError(f"tau0: expected shape ({n},) (one torque per joint), got {t0.shape}")
        self._s, self._sj = STATE.pack({"stopped": 0.0, "last": t0}, len(self._lim))
        self._event: SafetyEvent | None = None

    @property
    def last(self) -> Pair:
        """The torque applied last, N m."""
        return tuple(self._sj[:, _LAST].tolist())

    @property
    def event(self) -> SafetyEvent | None:
        """The latched safety stop, if any."""
        return self._event

    @event.setter
    def event(self, value: SafetyEvent | None) -> None:
        self._event = value
        self._s[_STOPPED] = 0.0 if value is None else 1.0

    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The constants and the state (:data:`STATE`: ``stopped``, the last torque per joint), scalars and
        per joint each (the state is this supervisor's own: a compiled loop advances it in place and sets
        ``stopped``; :attr:`event` is then set from :meth:`violation`).
        """  # noqa: D205
        return self.constants, self.joint_constants, self._s, self._sj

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

        def shown(x: float, spec: str) -> str:  # a wild value in a few digits, not hundreds
            return format(x, spec) if abs(x) < 1e6 else f"{x:.3g}"

        q, dq, ti = obs.q, obs.dq, obs.tau_int
        lo, hi, imax, vmax = self._lo, self._hi, self._imax, self.limits.max_speed
        names = self._names
        for j in range(len(names)):
            if not lo[j] <= q[j] <= hi[j]:
                return SafetyEvent(
                    obs.t,
                    "joint_range",
                    f"exo {names[j]} at {shown(q[j], '.3f')} rad, outside [{lo[j]:.3f}, {hi[j]:.3f}]",
                )
            if not abs(dq[j]) <= vmax:
                return SafetyEvent(
                    obs.t, "velocity", f"exo {names[j]} at {shown(dq[j], '.2f')} rad/s exceeds {vmax} rad/s"
                )
            if not abs(ti[j]) <= imax[j]:
                return SafetyEvent(
                    obs.t,
                    "interaction",
                    f"interaction torque {shown(ti[j], '.1f')} N m at {names[j]} exceeds {imax[j]} N m",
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
        c, cj = self.constants, self.joint_constants
        if self._event is None and not within_limits(c, cj, observation_array(obs), np.array(tau, dtype=np.float64)):
            self.event = self.violation(obs, tau)
        if self._event is not None:
            tau = (0.0,) * len(self._lim) if fallback is None else fallback(obs)
        out = np.array(tau, dtype=np.float64)
        slew(c, cj, self._sj, out)
        return tuple(out.tolist())


@inlined
def within_limits(
    c: NDArray[np.float64], cj: NDArray[np.float64], obs: NDArray[np.float64], tau: NDArray[np.float64]
) -> bool:
    """The safety check: angles, speeds and interaction torques within the :data:`LIMITS` bounds, a finite command.

    ``obs`` has the rows :data:`~.base.OBSERVATION_ROWS`, ``tau`` the command per joint (NaN fails).
    """
    vmax = c[_VMAX]
    q, dq, ti = obs[_Q], obs[_DQ], obs[_TAU_INT]
    total = tau[0]
    for j in range(q.shape[0]):
        imax = cj[j, _IMAX]
        if not (cj[j, _LO] <= q[j] <= cj[j, _HI] and -vmax <= dq[j] <= vmax and -imax <= ti[j] <= imax):
            return False
        if j > 0:
            total = total + tau[j]
    return -math.inf < total < math.inf


@inlined
def slew(c: NDArray[np.float64], cj: NDArray[np.float64], sj: NDArray[np.float64], tau: NDArray[np.float64]) -> None:
    """Saturate ``tau`` (in place) at the motor limits, then rate-limit it from the last torque ``sj`` (updated)."""
    step = c[_STEP]
    for j in range(tau.shape[0]):
        lim, p = cj[j, _TLIM], sj[j, _LAST]
        x = tau[j]
        x = lim if x > lim else -lim if x < -lim else x
        x = p + step if x > p + step else p - step if x < p - step else x
        sj[j, _LAST] = x
        tau[j] = x
