"""Muscle fatigue: the three-compartment controller model with rest recovery (3CC-r), one per joint.

Xia & Frey-Law (2008) split a joint's motor units into active ``MA``, resting ``MR`` and fatigued
``MF`` fractions (``MA + MR + MF = 1``)::

    dMA/dt = C(t) - F MA
    dMR/dt = -C(t) + R_eff MF
    dMF/dt = F MA - R_eff MF

with a controller ``C`` that recruits resting units until ``MA`` meets the target load ``TL``
(a fraction of the joint's own maximum)::

    C = L_D (TL - MA)   if MA < TL and MR > TL - MA
    C = L_D MR          if MA < TL and MR <= TL - MA
    C = L_R (TL - MA)   if MA >= TL

``F`` and ``R`` per second are joint-specific (Frey-Law, Looft & Heitsman 2012: elbow F = 0.00912,
R = 0.00094; shoulder F = 0.0182, R = 0.00168 -- *not* F = 0.00058, which is the ankle's R and would
make the shoulder, the most fatigable joint, never fail below 74 % of maximum; see the package
README), ``L_D = L_R = 10`` (Xia & Frey-Law 2008), and
Looft, Herkert & Frey-Law (2018, 3CC-r) multiply ``R`` by ``r = 15`` while the muscle rests
(``TL`` at or below a rest threshold). The residual capacity ``MA + MR = 1 - MF`` is the largest
fraction of the maximum the joint can produce now.

The step is Euler with the fast controller term ``C`` taken implicitly (``C / (1 + L dt)``), so it
is stable for any step and accurate for ``dt`` of a few ms to tens of ms (F and R are slow);
:func:`rest` integrates a pause in closed form, so a 10-minute break costs nothing.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..jit import compiled

__all__ = ["FRESH", "LD", "LR", "FatigueUnit", "endurance_time", "rest", "step"]

#: Controller gains of the 3CC model (Xia & Frey-Law 2008), 1/s.
LD: Final = 10.0
LR: Final = 10.0

#: Fresh muscle: nothing active, all resting, nothing fatigued.
FRESH: Final = (0.0, 1.0, 0.0)


@compiled
def step(
    ma: float, mr: float, mf: float, tl: float, F: float, R: float, r: float, dt: float, rest_load: float = 0.0
) -> tuple[float, float, float]:
    """One step of the 3CC-r model for one joint (the fast controller term implicit, the rest explicit).

    Parameters
    ----------
    ma, mr, mf : float
        Active, resting, fatigued fractions (sum 1).
    tl : float
        Target load, fraction of the joint's maximum, in [0, 1].
    F, R : float
        Fatigue and recovery rates, 1/s.
    r : float
        Rest multiplier of ``R`` while ``tl <= rest_load``.
    dt : float
        Time step, s.
    rest_load : float
        Load at or below which the muscle counts as resting.

    Returns
    -------
    (ma, mr, mf) : tuple of float
        The fractions after ``dt``, clipped to [0, 1] and renormalized to sum 1.
    """
    if ma < tl:
        gap = tl - ma
        c = (LD * gap if mr > gap else LD * mr) / (1.0 + LD * dt)
    else:
        c = LR * (tl - ma) / (1.0 + LR * dt)
    r_eff = R * r if tl <= rest_load else R
    fatigue = F * ma
    recovery = r_eff * mf
    ma = ma + dt * (c - fatigue)
    mf = mf + dt * (fatigue - recovery)
    ma = min(max(ma, 0.0), 1.0)
    mf = min(max(mf, 0.0), 1.0 - ma)
    return ma, 1.0 - ma - mf, mf


def rest(fractions: ArrayLike, F: ArrayLike, R: ArrayLike, r: float, duration: float) -> NDArray[np.float64]:
    """Closed-form recovery over a pause of ``duration`` s at zero load (vectorized over joints).

    At ``TL = 0`` the model is linear: ``MA`` decays at ``L_R + F``, feeding ``MF`` a little, and
    ``MF`` recovers at ``r R``::

        MA(t) = MA0 exp(-a t),                       a = L_R + F
        MF(t) = MF0 exp(-b t) + F MA0 (exp(-b t) - exp(-a t)) / (a - b),  b = r R

    Parameters
    ----------
    fractions : array_like, shape (..., 3)
        ``[MA, MR, MF]`` per joint.
    F, R : array_like, shape (...)
        Per-joint rates, 1/s.
    r : float
        Rest multiplier.
    duration : float
        Pause length, s, >= 0.

    Returns
    -------
    ndarray, shape (..., 3)
        ``[MA, MR, MF]`` after the pause.
    """
    x = np.asarray(fractions, dtype=np.float64)
    F = np.asarray(F, dtype=np.float64)
    a = LR + F
    b = r * np.asarray(R, dtype=np.float64)
    ma0, mf0 = x[..., 0], x[..., 2]
    ea, eb = np.exp(-a * duration), np.exp(-b * duration)
    ma = ma0 * ea
    mf = mf0 * eb + F * ma0 * (eb - ea) / (a - b)
    mf = np.clip(mf, 0.0, 1.0 - ma)
    return np.stack([ma, 1.0 - ma - mf, mf], axis=-1)


class FatigueUnit:
    """3CC-r state of the two joints in plain floats, for analysis and tests (the patient's step runs :func:`step`).

    :meth:`step` applies :func:`step` (the formula) to each joint.

    Parameters
    ----------
    F, R : tuple of float, length 2
        Per-joint fatigue and recovery rates, 1/s (shoulder, elbow).
    r : float
        Rest multiplier.
    rest_load : float
        Target load at or below which the muscle counts as resting.
    fractions : array_like, shape (2, 3), optional
        Initial ``[MA, MR, MF]`` per joint (default fresh).
    """

    __slots__ = ("F", "R", "_F0", "_F1", "_R0", "_R1", "ma0", "ma1", "mf0", "mf1", "r", "rest_load")

    def __init__(
        self,
        F: tuple[float, float],
        R: tuple[float, float],
        r: float,
        rest_load: float,
        fractions: ArrayLike | None = None,
    ) -> None:
        self.F = (float(F[0]), float(F[1]))
        self.R = (float(R[0]), float(R[1]))
        self._F0, self._F1 = self.F
        self._R0, self._R1 = self.R
        self.r = float(r)
        self.rest_load = float(rest_load)
        x = np.array([FRESH, FRESH] if fractions is None else fractions, dtype=np.float64).reshape(2, 3)
        (self.ma0, _, self.mf0), (self.ma1, _, self.mf1) = x.tolist()

    def step(self, tl0: float, tl1: float, dt: float) -> None:
        """Advance both joints by ``dt`` under target loads ``tl0``, ``tl1`` (:func:`step` per joint)."""
        r, rest_load = self.r, self.rest_load
        ma, _, self.mf0 = step(self.ma0, 1.0 - self.ma0 - self.mf0, self.mf0, tl0, self._F0, self._R0, r, dt, rest_load)
        self.ma0 = ma
        ma, _, self.mf1 = step(self.ma1, 1.0 - self.ma1 - self.mf1, self.mf1, tl1, self._F1, self._R1, r, dt, rest_load)
        self.ma1 = ma

    def rest(self, duration: float) -> None:
        """Recover over a pause of ``duration`` s (closed form)."""
        (self.ma0, _, self.mf0), (self.ma1, _, self.mf1) = rest(
            self.fractions, self.F, self.R, self.r, duration
        ).tolist()

    @property
    def fractions(self) -> NDArray[np.float64]:
        """``[MA, MR, MF]`` per joint, shape (2, 3) (a copy)."""
        return np.array(
            (
                (self.ma0, 1.0 - self.ma0 - self.mf0, self.mf0),
                (self.ma1, 1.0 - self.ma1 - self.mf1, self.mf1),
            )
        )

    @property
    def active_fatigued(self) -> tuple[float, float, float, float]:
        """``(MA, MF)`` of the shoulder, then of the elbow, as floats (``MR = 1 - MA - MF``)."""
        return self.ma0, self.mf0, self.ma1, self.mf1

    @property
    def fatigued_fraction(self) -> float:
        """Mean ``MF`` over the two joints."""
        return 0.5 * (self.mf0 + self.mf1)


def endurance_time(tl: float, F: float, R: float, dt: float = 0.05, t_max: float = 3600.0) -> float:
    """Time until a sustained load ``tl`` can no longer be held (``1 - MF < tl``), s (``inf`` if never).

    A check of the parameters against the intensity-endurance curves Frey-Law et al. (2012) fitted.
    """
    if not dt > 0:
        raise ValueError(f"dt: must be > 0 s, got {dt}")
    ma, mr, mf = FRESH
    for k in range(1, int(t_max / dt) + 1):
        ma, mr, mf = step(ma, mr, mf, tl, F, R, 1.0, dt)
        if 1.0 - mf < tl:
            return k * dt
    return math.inf
