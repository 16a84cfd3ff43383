"""Paresis: the voluntary torque is the intended torque, raised by drive compensation, scaled by strength, capped.

With strength ``s_j`` in [0, 1] (1 = healthy, 0 = no movement) and the healthy maximum voluntary
torque ``tau_max_j``, the paretic joint produces (FACTS; e.g. the strength-scaled torque generators
of Reinkensmeyer's slacking simulations)

    tau_vol_j = s_j * clip(u_j, -c_j tau_max_j, c_j tau_max_j)

where ``u_j`` is the healthy-arm command of :mod:`.intention` and ``c_j = MA + MR = 1 - MF`` the
residual capacity left by fatigue (:mod:`.fatigue`); the cap is therefore ``s_j c_j tau_max_j``.
The *target load* seen by the fatigue model is the fraction of the joint's own (paretic) maximum
that is being asked for, ``TL_j = min(|s_j u_j| / (s_j tau_max_j), 1) = min(|u_j| / tau_max_j, 1)``,
i.e. the fraction of the remaining motor pool that is recruited (0 for a joint with ``s_j = 0``),
plus the strategy's co-contraction cost on a driven joint.

**Drive compensation** ``k`` in [0, 1]: a weak patient raises its drive, ``u_j -> u_j / s_j^k``,
before the formula above, so that

    tau_vol_j = s_j^(1 - k) * clip(u_j, -s_j^k c_j tau_max_j, s_j^k c_j tau_max_j)

``k = 0`` is the formula as written (the healthy command scaled by strength, as in the slacking
simulations); ``k = 1`` is weakness as a lower maximum only, the definition of weakness as a
decrease of maximum voluntary torque (McCrea, Eng & Hodgson 2003): a submaximal torque is produced
whole, at a larger share of the paretic pool (the target load becomes ``|u_j| / (s_j tau_max_j)``),
up to the paretic maximum ``s_j c_j tau_max_j``. People with stroke do recruit more of their paretic
arm in submaximal tasks than its share of strength would give (Nguyen et al. 2023, J Neurophysiol
130:608, bimanual forces), and a mildly impaired arm keeps its work area when it holds its own
weight (Sukal, Ellis & Dewald 2007), which ``k = 0`` cannot show. ``k`` is the arm's
(:class:`drive_compensation <low_layer.patient.joints.PatientArm>`: 0 on the planar arm, whose calibration and seeded
results rest on ``k = 0``; 1 on any other) unless the patient's parameters set it.

:func:`paretic` and :func:`target_load` are the formulas, for one joint in plain floats, compiled
(``numba.njit``): the patient's step (:func:`~.kernel.patient_step`) calls them.
:func:`paretic_torque` and :func:`target_loads` apply the same functions over arrays.

``tau_max`` defaults are healthy adult male isometric flexion maxima (shoulder 55 N m, elbow 65 N m;
Harbo, Brincks & Andersen 2012 give means of this order; holding the unloaded arm at 90 deg uses
22-25 % of the male shoulder-flexor maximum, i.e. 11 N m / 0.23 ~ 47 N m).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..jit import compiled

__all__ = ["compensated", "paretic", "paretic_torque", "target_load", "target_loads"]


@compiled
def compensated(u: float, strength: float, compensation: float) -> float:
    """The intended torque with the drive raised to make up for weakness, ``u / strength**compensation``, N m.

    ``u`` itself for ``compensation == 0`` or ``strength`` 0 or 1 (nothing to make up, or nothing to
    raise).
    """
    if compensation > 0.0 and 0.0 < strength < 1.0:
        return u / strength**compensation
    return u


@compiled
def paretic(u: float, strength: float, tau_max: float, capacity: float) -> float:
    """Voluntary torque of one joint, ``s * clip(u, -c tau_max, c tau_max)``, N m (the formula).

    Parameters
    ----------
    u : float
        Intended (healthy-arm) torque, N m.
    strength : float
        Strength factor in [0, 1].
    tau_max : float
        Healthy maximum voluntary torque, N m.
    capacity : float
        Residual capacity ``1 - MF`` in [0, 1].
    """
    c = tau_max * capacity
    return strength * (c if u > c else -c if u < -c else u)


@compiled
def target_load(u: float, strength: float, tau_max: float, cocontraction: float = 0.0) -> float:
    """Fatigue target load of one joint, ``min(|u| / tau_max + cocontraction, 1)`` (0 if ``strength == 0``).

    ``cocontraction`` is the strategy's antagonist co-activation (:mod:`.strategies`), paid by a joint
    the patient drives.
    """
    if not strength > 0.0:
        return 0.0
    tl = abs(u) / tau_max + cocontraction
    return tl if tl < 1.0 else 1.0


def paretic_torque(
    u: ArrayLike, strength: ArrayLike, tau_max: ArrayLike, capacity: ArrayLike = 1.0
) -> NDArray[np.float64]:
    """:func:`paretic` over arrays (broadcast; for tests and analysis).

    Parameters
    ----------
    u : array_like, shape (..., 2)
        Intended (healthy-arm) torque, N m.
    strength : array_like, shape (2,)
        Strength factors in [0, 1].
    tau_max : array_like, shape (2,)
        Healthy maximum voluntary torque, N m.
    capacity : array_like, shape (..., 2) or scalar
        Residual capacity ``1 - MF`` in [0, 1].

    Returns
    -------
    ndarray, shape (..., 2)
        Voluntary torque, N m, with ``|tau| <= strength * capacity * tau_max``.
    """
    return np.asarray(_PARETIC(u, strength, tau_max, capacity), dtype=np.float64)


def target_loads(
    u: ArrayLike, strength: ArrayLike, tau_max: ArrayLike, cocontraction: ArrayLike = 0.0
) -> NDArray[np.float64]:
    """:func:`target_load` over arrays, shape (..., 2)."""
    return np.asarray(_TARGET_LOAD(u, strength, tau_max, cocontraction), dtype=np.float64)


_PARETIC = np.vectorize(paretic, otypes=[np.float64])
_TARGET_LOAD = np.vectorize(target_load, otypes=[np.float64])
