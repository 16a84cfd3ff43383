"""The patient's step as one compiled function: the effect formulas composed, on plain float64 arrays.

:func:`patient_step` is what :meth:`~low_layer.patient.Patient.step` runs, and what the compiled
block loop (:mod:`low_layer.loop`) runs for every block of a batch: one source of the composition,
each term the formula function of its module (:func:`~.intention.intention_command`,
:func:`~.paresis.paretic`, :func:`~.paresis.target_load`, :func:`~.spasticity.delay_push`,
:func:`~.spasticity.stretch_reflex`, :func:`~.spasticity.tone`, :func:`~.noise.ou_step`,
:func:`~.noise.noise_torque`, :func:`~.fatigue.step`, :func:`~.slacking.continuous_update`,
:func:`~.slacking.per_repetition_update`). All are ``numba.njit(cache=True)`` functions: compiled
once per machine, still callable from Python.

A patient is three arrays (built by :class:`~low_layer.patient.Patient`):

- the constants ``c``, shape (:data:`N_CONSTANTS`,), at the indices named ``C_*`` below;
- the state ``x``, shape (:data:`N_STATE`,), at the indices ``X_*`` (fatigue ``MA, MF`` per joint,
  effort, time, noise processes, the delay line's next slot);
- the reflex delay line, shape (n, 2) (n = 0: no delay).

The normal draws ``xi`` of the motor noise are an argument: the generator streams stay in numpy
(:class:`~.noise.NormalPairs`), drawn in the same order.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from numpy.typing import NDArray

from ..jit import compiled
from .fatigue import step as fatigue_step
from .intention import intention_command
from .noise import noise_torque, ou_step
from .paresis import paretic, target_load
from .slacking import continuous_update, per_repetition_update
from .spasticity import REST_ANGLE, STRETCH_DIRECTION, delay_push, stretch_reflex, tone

__all__ = ["N_CONSTANTS", "N_STATE", "observe_repetition", "patient_step"]

# constants: intention (gains already scaled by the strategy), believed dynamics and beliefs
C_KP0, C_KP1, C_KD0, C_KD1, C_A1, C_A2, C_A3, C_G1, C_G2, C_GB, C_IB = range(11)
# strategy drive and co-contraction, paresis
C_DR0, C_DR1, C_TM0, C_TM1, C_S0, C_S1, C_COC = range(11, 18)
# spasticity (reflex gains already scaled by the strategy), tone
C_RG0, C_RG1, C_VTH0, C_VTH1, C_QTH0, C_QTH1, C_K0, C_K1, C_B0, C_B1 = range(18, 28)
# noise and slacking, the step
C_CV, C_NF, C_ALPHA, C_ESAT, C_FLOOR, C_DT = range(28, 34)
# fatigue 3CC-r
C_F0, C_F1, C_R0, C_R1, C_RMUL, C_REST_LOAD = range(34, 40)
# noise process, slacking mode: continuous adaptation (1/0), per-repetition adaptation (1/0), forgetting
C_NA, C_NB, C_ADAPT, C_PER_REP, C_FORGET = range(40, 45)
N_CONSTANTS: Final = 45

# state: fatigue, effort, time, noise processes, delay line slot
X_MA0, X_MF0, X_MA1, X_MF1, X_EFFORT, X_TIME, X_Z0, X_Z1, X_AT = range(9)
N_STATE: Final = 9

_D0, _D1 = STRETCH_DIRECTION
_REST0, _REST1 = REST_ANGLE


@compiled
def patient_step(
    c: NDArray[np.float64],
    x: NDArray[np.float64],
    line: NDArray[np.float64],
    xi0: float,
    xi1: float,
    q0: float,
    q1: float,
    v0: float,
    v1: float,
    r0: float,
    r1: float,
    rv0: float,
    rv1: float,
    ra0: float,
    ra1: float,
) -> tuple[float, float, float, float, float, float]:
    """Patient joint torques now, then advance the state ``x`` and the delay line by ``dt`` (in place).

    Parameters
    ----------
    c, x, line : ndarray
        Constants, state and reflex delay line (module docstring).
    xi0, xi1 : float
        This step's unit normal draws of the motor noise.
    q0, q1, v0, v1 : float
        Human joint angles (rad) and velocities (rad/s).
    r0, r1, rv0, rv1, ra0, ra1 : float
        Exercise reference now (angle, velocity, acceleration).

    Returns
    -------
    (vol0, vol1, reflex0, reflex1, noise0, noise1) : floats
        Voluntary (after paresis and fatigue), reflex-plus-tone and noise torques, N m.
    """
    e0, e1 = r0 - q0, r1 - q1
    dr0, dr1 = c[C_DR0], c[C_DR1]
    # intention (x strategy drive x slacking effort), paresis capped by what fatigue leaves
    if dr0 > 0.0 or dr1 > 0.0:
        u0, u1 = intention_command(
            c[C_KP0], c[C_KP1], c[C_KD0], c[C_KD1], c[C_A1], c[C_A2], c[C_A3], c[C_G1], c[C_G2], c[C_GB], c[C_IB],
            e0, e1, rv0 - v0, rv1 - v1, r0, r1, rv0, rv1, ra0, ra1,
        )  # fmt: skip
        w = x[X_EFFORT]
        u0 *= dr0 * w
        u1 *= dr1 * w
        vol0 = paretic(u0, c[C_S0], c[C_TM0], 1.0 - x[X_MF0])
        vol1 = paretic(u1, c[C_S1], c[C_TM1], 1.0 - x[X_MF1])
        tl0 = target_load(u0, c[C_S0], c[C_TM0], c[C_COC] if dr0 > 0.0 else 0.0)
        tl1 = target_load(u1, c[C_S1], c[C_TM1], c[C_COC] if dr1 > 0.0 else 0.0)
    else:
        vol0 = vol1 = tl0 = tl1 = 0.0

    # spasticity: delayed stretch reflex + hypertonic tone
    vd0, vd1, at = delay_push(line, int(x[X_AT]), v0, v1)
    x[X_AT] = at
    ref0 = stretch_reflex(vd0, q0, c[C_RG0], c[C_VTH0], c[C_QTH0], _D0) + tone(q0, v0, c[C_K0], c[C_B0], _REST0)
    ref1 = stretch_reflex(vd1, q1, c[C_RG1], c[C_VTH1], c[C_QTH1], _D1) + tone(q1, v1, c[C_K1], c[C_B1], _REST1)

    # signal-dependent coloured noise
    z0 = ou_step(x[X_Z0], c[C_NA], c[C_NB], xi0)
    z1 = ou_step(x[X_Z1], c[C_NA], c[C_NB], xi1)
    x[X_Z0], x[X_Z1] = z0, z1
    n0 = noise_torque(vol0, z0, c[C_CV], c[C_NF])
    n1 = noise_torque(vol1, z1, c[C_CV], c[C_NF])

    # advance: fatigue per joint, effort (continuous slacking), time
    dt, rmul, rest_load = c[C_DT], c[C_RMUL], c[C_REST_LOAD]
    ma, mf = x[X_MA0], x[X_MF0]
    ma, _, mf = fatigue_step(ma, 1.0 - ma - mf, mf, tl0, c[C_F0], c[C_R0], rmul, dt, rest_load)
    x[X_MA0], x[X_MF0] = ma, mf
    ma, mf = x[X_MA1], x[X_MF1]
    ma, _, mf = fatigue_step(ma, 1.0 - ma - mf, mf, tl1, c[C_F1], c[C_R1], rmul, dt, rest_load)
    x[X_MA1], x[X_MF1] = ma, mf
    if c[C_ADAPT] > 0.0:
        x[X_EFFORT] = continuous_update(x[X_EFFORT], math.sqrt(e0 * e0 + e1 * e1), c[C_ALPHA], c[C_ESAT], c[C_FLOOR])
    x[X_TIME] += dt
    return vol0, vol1, ref0, ref1, n0, n1


@compiled
def observe_repetition(c: NDArray[np.float64], x: NDArray[np.float64], error: float) -> float:
    """Per-repetition slacking update with the repetition's RMS error (rad), in per-repetition mode; the effort."""
    if c[C_PER_REP] > 0.0:
        x[X_EFFORT] = per_repetition_update(x[X_EFFORT], error, c[C_FORGET], c[C_ESAT], c[C_FLOOR])
    return x[X_EFFORT]
