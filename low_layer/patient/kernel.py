"""The patient's step as one compiled function: the effect formulas composed, on per-joint float64 arrays.

:func:`patient_step` is what :meth:`~low_layer.patient.generator.Patient.step` runs, and what the compiled
block loop (:mod:`low_layer.loop`) runs for every block of a batch: one source of the composition,
each term the formula function of its module (:func:`~.intention.intention_command`,
:func:`~.paresis.paretic`, :func:`~.paresis.target_load`, :func:`~.spasticity.delay_push`,
:func:`~.spasticity.stretch_reflex`, :func:`~.spasticity.tone`, :func:`~.noise.ou_step`,
:func:`~.noise.noise_torque`, :func:`~.fatigue.step`, :func:`~.slacking.continuous_update`,
:func:`~.slacking.per_repetition_update`). All are compiled (:mod:`low_layer.jit`): compiled once
per machine, still callable from Python.

A patient of ``n`` joints is five arrays (built by :class:`~low_layer.patient.generator.Patient`), their
fields declared once, here, as :class:`~low_layer.layout.Layout` tables that give both the packing
(:meth:`~low_layer.layout.Layout.pack`) and the positions read below:

- the constants :data:`CONSTANTS`: scalars ``c`` and per-joint ``cj``, shape (n, len(joints));
- the state :data:`STATE`: scalars ``x`` (effort, time, the delay line's next slot) and per-joint
  ``xj`` (fatigue ``ma``, ``mf``, the noise process ``z``);
- the reflex delay line, shape (d, n) (d = 0: no delay).

The per-joint effects (paresis, reflex, tone, noise, fatigue) run joint by joint over any ``n``;
the intention's believed inverse dynamics is the planar two-link arm's closed form (:mod:`.intention`)
or, on an arm of any other shape (the ``general`` constant is 1), the believed chain's
(:func:`chain_intention`). The normal draws ``xi`` of the motor noise are an argument: the
generator streams stay in numpy (:class:`~.noise.NormalPairs`), drawn in the same order.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from numpy.typing import NDArray

from ..jit import compiled, inlined
from ..layout import Layout
from ..serial_chain import CHAIN_FIELDS, chain_torques_and_inertia
from .fatigue import step as fatigue_step
from .intention import BELIEF_FIELDS, intention_command
from .noise import noise_torque, ou_step
from .paresis import compensated, paretic, target_load
from .slacking import continuous_update, per_repetition_update
from .spasticity import delay_push, stretch_reflex, tone
from .synergy import abduction_load, synergy_torque

__all__ = ["CONSTANTS", "INPUTS", "OUTPUTS", "STATE", "chain_intention", "observe_repetition", "patient_step"]

#: The patient's constants: the intention's believed arm first (:data:`~.intention.BELIEF_FIELDS`),
#: then the strategy's co-contraction, noise, slacking, the step, fatigue's rest terms and the
#: slacking mode (continuous adaptation 1/0, per-repetition adaptation 1/0), the flexion synergy
#: (coupling, threshold, the indices of the abducting and the elbow joint, -1 on an arm without
#: them: :mod:`.synergy`), the drive compensation of weakness (:mod:`.paresis`); per joint the
#: intention gains (already scaled by the strategy), its drive, paresis, spasticity (reflex gain
#: already scaled by the strategy, its thresholds, stretch direction), tone (stiffness, damping, rest
#: angle) and fatigue rates.
CONSTANTS: Final = Layout(
    "patient constants",
    scalars=(
        *BELIEF_FIELDS, "general", "gravity_x", "gravity_y", "gravity_z",
        "cocontraction", "noise_cv", "noise_floor", "noise_a", "noise_b",
        "slacking_alpha", "error_saturation", "effort_floor", "forgetting", "adapt", "per_repetition",
        "dt", "rest_multiplier", "rest_load",
        "synergy_coupling", "synergy_threshold", "synergy_abduction", "synergy_elbow", "drive_compensation",
    ),
    joints=(
        "kp", "kd", "drive", "tau_max", "strength", "reflex_gain", "reflex_threshold", "reflex_angle",
        "stretch_direction", "tone_stiffness", "tone_damping", "rest_angle", "fatigue_F", "fatigue_R",
        *(f"belief_{f}" for f in CHAIN_FIELDS),
    ),
)  # fmt: skip
#: The patient's state: slacking effort, time lived, the delay line's next slot; per joint the
#: fatigue compartments ``MA``, ``MF`` and the noise process.
STATE: Final = Layout("patient state", scalars=("effort", "time", "slot"), joints=("ma", "mf", "z"))
#: Rows of :func:`patient_step`'s input: the human joints' angles and velocities, the reference.
INPUTS: Final = ("q", "dq", "q_ref", "dq_ref", "ddq_ref")
#: Rows of its output: voluntary (after paresis and fatigue), reflex-plus-tone and noise torques.
OUTPUTS: Final = ("voluntary", "reflex", "noise")

_BELIEF, _N_BELIEF = CONSTANTS.index(BELIEF_FIELDS[0]), len(BELIEF_FIELDS)
_GENERAL, _GX = CONSTANTS.indices("general", "gravity_x")
_CHAIN = CONSTANTS.index(f"belief_{CHAIN_FIELDS[0]}")
_GB, _IB = (CONSTANTS.index(f) for f in ("gravity_belief", "inertia_belief"))
_SYN_C, _SYN_TH, _SYN_ABD, _SYN_EL = CONSTANTS.indices(
    "synergy_coupling", "synergy_threshold", "synergy_abduction", "synergy_elbow"
)
_COMP = CONSTANTS.index("drive_compensation")
_COC, _CV, _NF, _NA, _NB = CONSTANTS.indices("cocontraction", "noise_cv", "noise_floor", "noise_a", "noise_b")
_ALPHA, _ESAT, _FLOOR, _FORGET = CONSTANTS.indices("slacking_alpha", "error_saturation", "effort_floor", "forgetting")
_ADAPT, _PER_REP, _DT, _RMUL, _REST_LOAD = CONSTANTS.indices(
    "adapt", "per_repetition", "dt", "rest_multiplier", "rest_load"
)
_KP, _KD, _DRIVE, _TMAX, _STRENGTH = CONSTANTS.indices("kp", "kd", "drive", "tau_max", "strength")
_RG, _VTH, _QTH, _DIR = CONSTANTS.indices("reflex_gain", "reflex_threshold", "reflex_angle", "stretch_direction")
_K, _B, _REST, _F, _R = CONSTANTS.indices("tone_stiffness", "tone_damping", "rest_angle", "fatigue_F", "fatigue_R")
_EFFORT, _TIME, _SLOT = STATE.indices("effort", "time", "slot")
_MA, _MF, _Z = STATE.indices("ma", "mf", "z")
_Q, _DQ, _QR, _DQR, _DDQR = range(len(INPUTS))
_VOL, _REFLEX, _NOISE = range(len(OUTPUTS))


@inlined
def patient_step(
    c: NDArray[np.float64],
    cj: NDArray[np.float64],
    x: NDArray[np.float64],
    xj: NDArray[np.float64],
    line: NDArray[np.float64],
    xi: NDArray[np.float64],
    sensed: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """Patient joint torques now into ``out``, then advance the state and the delay line by ``dt`` (in place).

    Parameters
    ----------
    c, cj, x, xj, line : ndarray
        Constants, state and reflex delay line (module docstring), n joints.
    xi : ndarray, shape (n,)
        This step's unit normal draws of the motor noise.
    sensed : ndarray, shape (len(INPUTS), n)
        :data:`INPUTS`: human joint angles (rad) and velocities (rad/s), the exercise reference now
        (angle, velocity, acceleration).
    out : ndarray, shape (len(OUTPUTS), n)
        Receives :data:`OUTPUTS`, N m.
    """
    n = cj.shape[0]
    q, dq, q_ref = sensed[_Q], sensed[_DQ], sensed[_QR]
    drives = False
    for j in range(n):
        if cj[j, _DRIVE] > 0.0:
            drives = True
    # intention (x strategy drive x slacking effort) into out[_VOL], the delayed velocities into out[_REFLEX]
    if drives and c[_GENERAL] > 0.0:  # an arm of any shape: the believed chain's inverse dynamics
        chain_intention(c, cj, sensed, out[_VOL])
    elif drives:
        intention_command(
            cj[:, _KP],
            cj[:, _KD],
            c[_BELIEF : _BELIEF + _N_BELIEF],
            q,
            dq,
            q_ref,
            sensed[_DQR],
            sensed[_DDQR],
            out[_VOL],
        )
    x[_SLOT] = delay_push(line, int(x[_SLOT]), dq, out[_REFLEX])
    w = x[_EFFORT]
    dt, rmul, rest_load, comp = c[_DT], c[_RMUL], c[_REST_LOAD], c[_COMP]
    err2 = 0.0
    for j in range(n):
        e = q_ref[j] - q[j]
        err2 += e * e
        # paresis capped by what fatigue leaves
        dr = cj[j, _DRIVE]
        if drives:
            u = out[_VOL, j]
            u *= dr * w
            u = compensated(u, cj[j, _STRENGTH], comp)  # raised by strength^-comp (u itself at comp 0: planar)
            vol = paretic(u, cj[j, _STRENGTH], cj[j, _TMAX], 1.0 - xj[j, _MF])
            tl = target_load(u, cj[j, _STRENGTH], cj[j, _TMAX], c[_COC] if dr > 0.0 else 0.0)
        else:
            vol = tl = 0.0
        # spasticity: delayed stretch reflex + hypertonic tone
        d = cj[j, _DIR]
        reflex = stretch_reflex(out[_REFLEX, j], q[j], cj[j, _RG], cj[j, _VTH], cj[j, _QTH], d) + tone(
            q[j], dq[j], cj[j, _K], cj[j, _B], cj[j, _REST]
        )
        # signal-dependent coloured noise
        z = ou_step(xj[j, _Z], c[_NA], c[_NB], xi[j])
        xj[j, _Z] = z
        out[_VOL, j], out[_REFLEX, j], out[_NOISE, j] = vol, reflex, noise_torque(vol, z, c[_CV], c[_NF])
        # advance fatigue
        ma, mf = xj[j, _MA], xj[j, _MF]
        ma, _, mf = fatigue_step(ma, 1.0 - ma - mf, mf, tl, cj[j, _F], cj[j, _R], rmul, dt, rest_load)
        xj[j, _MA], xj[j, _MF] = ma, mf
    # the flexion synergy: shoulder-abduction effort drags in involuntary elbow flexion (arms with abduction)
    ia, ie = int(c[_SYN_ABD]), int(c[_SYN_EL])
    if ia >= 0 and ie >= 0 and drives:
        load = abduction_load(out[_VOL, ia], cj[ia, _STRENGTH], cj[ia, _TMAX])
        elbow_max = cj[ie, _STRENGTH] * cj[ie, _TMAX]
        cap = elbow_max * (1.0 - xj[ie, _MF])
        out[_REFLEX, ie] += synergy_torque(load, c[_SYN_C] * elbow_max, c[_SYN_TH], cap)
    # advance the effort (continuous slacking) and the time
    if c[_ADAPT] > 0.0:
        x[_EFFORT] = continuous_update(w, math.sqrt(err2), c[_ALPHA], c[_ESAT], c[_FLOOR])
    x[_TIME] += dt


@compiled
def chain_intention(
    c: NDArray[np.float64], cj: NDArray[np.float64], sensed: NDArray[np.float64], out: NDArray[np.float64]
) -> None:
    """The intention command on an arm of any shape into ``out``: ``Kp e + D de + i_b (M_b ddq_ref + C_b) + g_b G_b``.

    :func:`~.intention.intention_command`'s formula with the believed arm's chain
    (:func:`~low_layer.serial_chain.chain_torques`, the per-joint ``belief_*`` constants) in place of
    the planar closed form, at the reference; the damping is the cited ``Kd`` in series with what the
    patient's sampled loop can apply, ``D = (Kd^-1 + dt M_b(q_ref)^-1)^-1 = Kd (M_b + dt Kd)^-1 M_b``
    (``dt`` the patient's period). On a motion of believed inertia ``m`` that is ``Kd`` where ``m >> Kd
    dt`` and ``m / dt`` where ``m << Kd dt``: a held-torque loop at ``dt`` goes unstable once its
    damping passes ``2 m / dt``, and the shoulder's three axes have such light motions (the upper arm
    turning about its own length with the elbow straight, and near abduction's gimbal a flexion
    against a rotation that barely moves the arm). The planar arm's closed form has none and keeps
    ``Kd``.
    """
    n = cj.shape[0]
    q, dq, q_ref, dq_ref = sensed[_Q], sensed[_DQ], sensed[_QR], sensed[_DQR]
    # i_b (M ddq_ref + C) + g_b G in one Newton-Euler pass: the inertial terms are linear in ddq and the
    # velocity terms quadratic in dq, so the pass at (sqrt(i_b) dq_ref, i_b ddq_ref, g_b gravity) gives them
    ib, gb = c[_IB], c[_GB]
    root = math.sqrt(ib)
    buf = np.empty(3 * n + 3 + n * n)  # one allocation for the step's vectors and M(q_ref)
    scaled, velocity, damped, gravity = buf[:n], buf[n : 2 * n], buf[2 * n : 3 * n], buf[3 * n : 3 * n + 3]
    inertia = buf[3 * n + 3 :].reshape((n, n))
    for j in range(n):
        velocity[j] = root * dq_ref[j]
        scaled[j] = ib * sensed[_DDQR, j]
    for i in range(3):
        gravity[i] = gb * c[_GX + i]
    # the torques and M(q_ref) from one pass for the link frames at the reference
    chain_torques_and_inertia(cj, _CHAIN, gravity, q_ref, velocity, scaled, out, inertia)
    # the damped velocity error, (M + dt Kd)^-1 M de: M de into `damped`, then M + dt Kd's Cholesky solve in place
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += inertia[i, k] * (dq_ref[k] - dq[k])
        damped[i] = acc
        inertia[i, i] += c[_DT] * cj[i, _KD]
    cholesky_solve(inertia, damped)
    for j in range(n):
        out[j] += cj[j, _KP] * (q_ref[j] - q[j]) + cj[j, _KD] * damped[j]


@inlined
def cholesky_solve(a: NDArray[np.float64], b: NDArray[np.float64]) -> None:
    """Solve ``a x = b`` for a symmetric positive-definite ``a``, shape (n, n), in place (``b`` becomes ``x``).

    The Cholesky factorization written out for the few joints of an arm: in the patient's 100 Hz step
    ``numpy.linalg.solve`` (LAPACK, with its copies) costs about 0.34 us for n = 4, more than the
    factorization itself, and the step's whole budget is a few us.
    """
    n = b.shape[0]
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        d = math.sqrt(d)
        a[j, j] = d
        for i in range(j + 1, n):
            v = a[i, j]
            for k in range(j):
                v -= a[i, k] * a[j, k]
            a[i, j] = v / d
    for i in range(n):  # L y = b
        v = b[i]
        for k in range(i):
            v -= a[i, k] * b[k]
        b[i] = v / a[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        v = b[i]
        for k in range(i + 1, n):
            v -= a[k, i] * b[k]
        b[i] = v / a[i, i]


@compiled
def observe_repetition(c: NDArray[np.float64], x: NDArray[np.float64], error: float) -> float:
    """Per-repetition slacking update with the repetition's RMS error (rad), in per-repetition mode; the effort."""
    if c[_PER_REP] > 0.0:
        x[_EFFORT] = per_repetition_update(x[_EFFORT], error, c[_FORGET], c[_ESAT], c[_FLOOR])
    return x[_EFFORT]
