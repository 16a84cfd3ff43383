"""The block loop, compiled: control periods of one or many blocks, MuJoCo's ``mj_step`` called from it.

:func:`run_periods` runs control periods ``k0 .. k1 - 1`` of every row (block) of a batch: per
period, exactly what a block does (the rates in :mod:`low_layer.rates`):

1. read ``qpos``/``qvel`` from the block's ``MjData`` and stop the row if they diverged
   (:func:`~low_layer.arm.is_diverged`);
2. the per-repetition slacking bookkeeping (:func:`~low_layer.patient.kernel.observe_repetition`);
3. every :data:`~low_layer.rates.PATIENT_EVERY` periods the patient
   (:func:`~low_layer.patient.kernel.patient_step`), its torque held in ``ctrl`` until the next;
4. every :data:`~low_layer.rates.POSE_EVERY` periods the fatigue and the body poses;
5. the exo's measurements (encoders, :func:`~low_layer.arm.cuff_torques`), the controller
   (:func:`~low_layer.controllers.kinds.controller_torque`) and the supervisor
   (:func:`~low_layer.controllers.safety.within_limits`, the transparent fallback after a stop,
   :func:`~low_layer.controllers.safety.slew`);
6. ``mj_step`` as many times as the physics steps of the period, through MuJoCo's C symbol (the
   library the Python bindings load, its ``mjModel``/``mjData`` pointers from their ``_address``).

Every formula is the compiled function of its own module; this module only composes them and
records; every :data:`~low_layer.rates.WARN_EVERY` periods it reads MuJoCo's warning counters
(``MjData.warning.number``), and a new warning stops the row. The Python driver
(:mod:`low_layer.stepping`) builds the arrays, calls this once for a whole batch, and assembles
the results (the messages of safety stops, divergences and warnings included). A row is described
by ``rows[i]`` (:data:`ROW_FIELDS`), its arrays by a table of addresses (:data:`SLOTS`): no copies,
and one call whatever the batch size.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Final, NoReturn, TypeVar

import numpy as np
from numpy.typing import NDArray

from .arm import MAX_SPEED, cuff_torques, is_diverged
from .controllers.base import OBSERVATION_ROWS
from .controllers.base import STATE as CONTROLLER_STATE
from .controllers.kinds import controller_torque
from .controllers.safety import STATE as SUPERVISOR_STATE
from .controllers.safety import slew, within_limits
from .controllers.transparent import transparent_torque
from .jit import cache_ready, compiled, inlined
from .native import loop_natives, mujoco_library
from .patient.kernel import INPUTS as PATIENT_INPUTS
from .patient.kernel import OUTPUTS as PATIENT_OUTPUTS
from .patient.kernel import STATE as PATIENT_STATE
from .patient.kernel import observe_repetition, patient_step
from .rates import CONTROL_DT, PATIENT_EVERY, POSE_EVERY, WARN_EVERY

__all__ = [
    "DIVERGED", "DONE", "FATIGUE_RECORD", "INDEX_ROWS", "PATIENT_RECORD", "ROW_FIELDS", "RUNNING", "SLOTS",
    "SCRATCH_ROWS", "STOP_FIELDS", "WARNED", "compile_pending", "mujoco_library", "run_periods",
]  # fmt: skip


#: Row status: running, done, diverged (state), stopped by a MuJoCo warning.
RUNNING: Final = 0
DONE: Final = 1
DIVERGED: Final = 2
WARNED: Final = 3

#: ``rows[i]``: status, control periods to run, periods run, per-repetition slacking (on, error sum,
#: samples, repetition), a new safety stop (1 when one latched in this call) and its time.
ROW_FIELDS: Final = ("status", "n", "valid", "per_rep", "seg_err", "seg_n", "seg_rep", "stop", "t")
_STATUS, _N, _VALID, _PER_REP, _SEG_ERR, _SEG_N, _SEG_REP, _STOP, _T = range(len(ROW_FIELDS))
#: ``stops[i, j]``: the observation a new safety stop latched on at exo joint ``j``: angle, speed,
#: cuff torque, command.
STOP_FIELDS: Final = ("q", "dq", "tau_int", "tau")
_SQ, _SDQ, _STI, _STAU = range(len(STOP_FIELDS))
#: ``index[r]``: per joint, the ``qpos`` addresses of the human and the exo joints, their dof addresses,
#: the human and the exo actuators (:class:`~low_layer.arm.ArmIndex`).
INDEX_ROWS: Final = ("human_qpos", "exo_qpos", "human_dof", "exo_dof", "human_actuators", "exo_actuators")
_HQ, _EQ, _HV, _EV, _HU, _EU = range(len(INDEX_ROWS))
#: Columns of the patient record ``r_pat``, per joint each: voluntary, reflex, total torque.
PATIENT_RECORD: Final = ("voluntary", "reflex", "total")
#: Columns of the pose record ``r_pose`` before the body poses, per joint each: fatigue ``MA``, ``MF``.
FATIGUE_RECORD: Final = ("ma", "mf")

F64 = NDArray[np.float64]
#: Rows of the loop's scratch array per joint: the patient's inputs and outputs, the observation, the command.
SCRATCH_ROWS: Final = len(PATIENT_INPUTS) + len(PATIENT_OUTPUTS) + len(OBSERVATION_ROWS) + 2

_PQ, _PDQ, _PQR, _PDQR, _PDDQR = (PATIENT_INPUTS.index(f) for f in ("q", "dq", "q_ref", "dq_ref", "ddq_ref"))
_PVOL, _PREFLEX, _PNOISE = (PATIENT_OUTPUTS.index(f) for f in ("voluntary", "reflex", "noise"))
_OQ, _ODQ, _OTI, _OQR, _ODQR, _ODDQR = (
    OBSERVATION_ROWS.index(f) for f in ("q", "dq", "tau_int", "q_ref", "dq_ref", "ddq_ref")
)
_MA, _MF = PATIENT_STATE.indices("ma", "mf")
_ASSIST = CONTROLLER_STATE.index("assistance")
_STOPPED = SUPERVISOR_STATE.index("stopped")


@compiled
def _warned(counts: NDArray[np.int32], seen: NDArray[np.int64]) -> bool:
    """Whether a MuJoCo warning counter (``counts[2 j]``: ``number`` of ``mjWarningStat``) rose above its start."""
    for j in range(seen.shape[0]):  # noqa: SIM110 (a plain loop: compiled)
        if counts[2 * j] > seen[j]:
            return True
    return False


#: The slots of a row's pointer table (``ptrs[i]``: addresses; ``dims[i, slot]``: rows and columns): the
#: ``mjModel`` and ``mjData``; the warning counters (``int32``, stride 2); the ``MjData`` arrays (body
#: poses flat); the reference (n, 3 joints: angles, velocities, accelerations), repetitions and physics
#: steps (n,, ``intp``); the patient's constants and state (scalars, per joint), delay line (d, joints)
#: and normal draws (P, joints); the controller's, the fallback's and the supervisor's constants and
#: state (scalars, per joint each); the records, control (n, nq + 2 nv + joints + 1: qpos, qvel,
#: qfrc_passive, the exo command, the assistance level), patient (P, 3 joints: :data:`PATIENT_RECORD`),
#: pose (F, 2 joints + 7 nbody: :data:`FATIGUE_RECORD`, then body positions and quaternions); the
#: loop's scratch, (:data:`SCRATCH_ROWS`, joints) (the patient's inputs and outputs, the exo's
#: observation, the controller's command and work row), shared by the rows.
SLOTS: Final = (
    "model", "data", "warnings", "qpos", "qvel", "qfrc_passive", "ctrl", "xpos", "xquat",
    "reference", "repetition", "substeps",
    "p_const", "p_joint_const", "p_state", "p_joint_state", "p_line", "p_draws",
    "c_const", "c_joint_const", "c_state", "c_joint_state",
    "f_const", "f_joint_const", "f_state", "f_joint_state",
    "s_const", "s_joint_const", "s_state", "s_joint_state",
    "r_ctrl", "r_pat", "r_pose", "scratch",
)  # fmt: skip
(
    _MODEL, _DATA, _WARN, _QPOS, _QVEL, _QFRC, _CTRL, _XPOS, _XQUAT, _REF, _REP, _STEPS,
    _PC, _PCJ, _PX, _PXJ, _LINE, _DRAWS,
    _CC, _CCJ, _CS, _CSJ,
    _FC, _FCJ, _FS, _FSJ,
    _SC, _SCJ, _SS, _SSJ,
    _RC, _RP, _RF, _SCRATCH,
) = range(len(SLOTS))  # fmt: skip


def _unprepared(*args: object) -> NoReturn:
    raise RuntimeError("low_layer.loop: numba's pieces are bound when the loop is first compiled")


# Rebound by :func:`~low_layer.native.loop_natives` before the loop is first compiled (numba is imported
# then, not with this module).
carray: Callable[[object, tuple[int, ...]], NDArray[Any]] = _unprepared
_mj_step: Callable[[int, int], None] = _unprepared
_f64: Callable[[int], object] = _unprepared  # address -> float64*
_intp: Callable[[int], object] = _unprepared  # address -> intp*
_i32: Callable[[int], object] = _unprepared  # address -> int32*

_F = TypeVar("_F", bound=Callable[..., object])


def _native_compiled(fn: _F) -> _F:
    """:func:`~low_layer.jit.compiled` with :func:`~low_layer.native.loop_natives` bound first."""
    return compiled(fn, prepare=loop_natives)


@_native_compiled
def _vector(ptrs: NDArray[np.intp], dims: NDArray[np.intp], slot: int) -> F64:
    return carray(_f64(ptrs[slot]), (dims[slot, 0],))


@_native_compiled
def _table(ptrs: NDArray[np.intp], dims: NDArray[np.intp], slot: int) -> F64:
    return carray(_f64(ptrs[slot]), (dims[slot, 0], dims[slot, 1]))


@inlined
def _put(dst: F64, start: int, src: F64) -> None:
    """``dst[start : start + len(src)] = src`` as an element loop (a slice assignment compiles numba's broadcasting)."""
    for m in range(src.shape[0]):
        dst[start + m] = src[m]


@_native_compiled
def _rows(ptrs: NDArray[np.intp], slot: int, first: int, count: int, width: int) -> F64:
    """Rows ``first .. first + count - 1`` of a (rows, width) float64 table by address (no reference count)."""
    return carray(_f64(ptrs[slot] + 8 * first * width), (count, width))


@_native_compiled
def run_periods(
    k0: int,
    k1: int,
    ptrs: NDArray[np.intp],
    dims: NDArray[np.intp],
    index: NDArray[np.intp],
    rows: F64,
    stops: F64,
    warnings_seen: NDArray[np.int64],
    damping: F64,
    kinds: NDArray[np.intp],
) -> None:
    """Run control periods ``k0 .. k1 - 1`` of every running row (in place: ``MjData``, states, records).

    Parameters
    ----------
    k0, k1 : int
        Control periods to run.
    ptrs : ndarray, shape (B, len(SLOTS))
        Each row's arrays (:data:`SLOTS`) by address: its ``MjData`` arrays, its components' own constant
        and state arrays (:meth:`~low_layer.patient.generator.Patient.arrays`,
        :meth:`~low_layer.controllers.base.Controller.arrays`, :meth:`~low_layer.controllers.safety.Supervisor.arrays`)
        and its records, all C-contiguous (float64 unless said otherwise), advanced in place. The
        caller keeps them alive.
    dims : ndarray, shape (B, len(SLOTS), 2)
        Their rows and columns (a vector: its length and 1).
    index : ndarray, shape (len(INDEX_ROWS), n_joints)
        :data:`INDEX_ROWS`: addresses per joint.
    rows : ndarray, shape (B, len(ROW_FIELDS))
        Per-row loop state (:data:`ROW_FIELDS`).
    stops : ndarray, shape (B, n_joints, len(STOP_FIELDS))
        Receives the observation of a new safety stop (:data:`STOP_FIELDS`).
    warnings_seen : ndarray, shape (B, nwarning)
        MuJoCo's warning counters when each block started: a count above them stops the row
        (``WARNED``) at the next check.
    damping : ndarray, shape (B, n_joints)
        The exo dofs' joint damping per row (:func:`~low_layer.arm.cuff_torques`).
    kinds : ndarray, shape (B,)
        Controller kinds (:mod:`low_layer.controllers.kinds`).
    """
    nj = index.shape[1]
    hq, eq, hv, ev, hu, eu = index[_HQ], index[_EQ], index[_HV], index[_EV], index[_HU], index[_EU]
    for i in range(rows.shape[0]):
        row = rows[i]
        if row[_STATUS] != RUNNING:
            continue
        pt, dm = ptrs[i], dims[i]
        # scratch (views by address: no reference counting in the hot loop): the patient's inputs and
        # outputs, what the exo measures with the reference, the controller's command (row 0) and work row
        n_in, n_out, n_obs = len(PATIENT_INPUTS), len(PATIENT_OUTPUTS), len(OBSERVATION_ROWS)
        sensed, torques = _rows(pt, _SCRATCH, 0, n_in, nj), _rows(pt, _SCRATCH, n_in, n_out, nj)
        obs, work = _rows(pt, _SCRATCH, n_in + n_out, n_obs, nj), _rows(pt, _SCRATCH, n_in + n_out + n_obs, 2, nj)
        qp, qv, pf, u = _vector(pt, dm, _QPOS), _vector(pt, dm, _QVEL), _vector(pt, dm, _QFRC), _vector(pt, dm, _CTRL)
        xpos, xquat = _vector(pt, dm, _XPOS), _vector(pt, dm, _XQUAT)
        nq, nv, nb3 = qp.shape[0], qv.shape[0], xpos.shape[0]
        counts, seen = carray(_i32(pt[_WARN]), (dm[_WARN, 0],)), warnings_seen[i]
        ref = _table(pt, dm, _REF)
        reps, steps = carray(_intp(pt[_REP]), (dm[_REP, 0],)), carray(_intp(pt[_STEPS]), (dm[_STEPS, 0],))
        pc, pcj, px, pxj = _vector(pt, dm, _PC), _table(pt, dm, _PCJ), _vector(pt, dm, _PX), _table(pt, dm, _PXJ)
        line, draws = _table(pt, dm, _LINE), _table(pt, dm, _DRAWS)
        kind = kinds[i]
        cc, ccj, cs, csj = _vector(pt, dm, _CC), _table(pt, dm, _CCJ), _vector(pt, dm, _CS), _table(pt, dm, _CSJ)
        fc, fcj, fs, fsj = _vector(pt, dm, _FC), _table(pt, dm, _FCJ), _vector(pt, dm, _FS), _table(pt, dm, _FSJ)
        sc, scj, ss, ssj = _vector(pt, dm, _SC), _table(pt, dm, _SCJ), _vector(pt, dm, _SS), _table(pt, dm, _SSJ)
        rc, rp, rf = _table(pt, dm, _RC), _table(pt, dm, _RP), _table(pt, dm, _RF)
        m_ptr, d_ptr = pt[_MODEL], pt[_DATA]
        de = damping[i]
        tau, c_tau, c_level = work[0], nq + 2 * nv, nq + 2 * nv + nj
        n = int(row[_N])
        for k in range(k0, k1):
            if k >= n:
                row[_STATUS] = DONE
                row[_VALID] = n
                break
            if is_diverged(qp, qv, MAX_SPEED):
                row[_STATUS] = DIVERGED
                row[_VALID] = k
                break
            if k % WARN_EVERY == 0 and _warned(counts, seen):
                row[_STATUS] = WARNED
                row[_VALID] = k
                break
            t = k * CONTROL_DT
            rk = rc[k]
            _put(rk, 0, qp)
            _put(rk, nq, qv)
            for j in range(nj):  # the reference now
                obs[_OQR, j], obs[_ODQR, j], obs[_ODDQR, j] = ref[k, j], ref[k, nj + j], ref[k, 2 * nj + j]
            if row[_PER_REP] > 0.0:  # segment bookkeeping for the per-repetition slacking law
                if reps[k] != row[_SEG_REP]:
                    if row[_SEG_N] > 0.0:
                        observe_repetition(pc, px, math.sqrt(row[_SEG_ERR] / row[_SEG_N]))
                    row[_SEG_ERR], row[_SEG_N], row[_SEG_REP] = 0.0, 0.0, reps[k]
                err2 = 0.0
                for j in range(nj):
                    e = obs[_OQR, j] - qp[hq[j]]
                    err2 += e * e
                row[_SEG_ERR] += 0.5 * err2
                row[_SEG_N] += 1.0
            if k % PATIENT_EVERY == 0:  # the patient's muscle torques, held until its next update
                kp = k // PATIENT_EVERY
                for j in range(nj):
                    sensed[_PQ, j], sensed[_PDQ, j] = qp[hq[j]], qv[hv[j]]
                    sensed[_PQR, j], sensed[_PDQR, j], sensed[_PDDQR, j] = obs[_OQR, j], obs[_ODQR, j], obs[_ODDQR, j]
                patient_step(pc, pcj, px, pxj, line, draws[kp], sensed, torques)
                for j in range(nj):
                    vol, rfx = torques[_PVOL, j], torques[_PREFLEX, j]
                    total = vol + rfx + torques[_PNOISE, j]
                    rp[kp, j], rp[kp, nj + j], rp[kp, 2 * nj + j] = vol, rfx, total
                    u[hu[j]] = total
            if k % POSE_EVERY == 0:  # fatigue (held in between) and the body poses
                kf = k // POSE_EVERY
                for j in range(nj):
                    rf[kf, 2 * j], rf[kf, 2 * j + 1] = pxj[j, _MA], pxj[j, _MF]
                _put(rf[kf], 2 * nj, xpos)
                _put(rf[kf], 2 * nj + nb3, xquat)
            # what the exo measures: encoders and the cuffs' torque on its joints
            _put(rk, nq + nv, pf)
            for j in range(nj):
                obs[_OTI, j] = cuff_torques(pf[ev[j]], qv[ev[j]], de[j])
                obs[_OQ, j], obs[_ODQ, j] = qp[eq[j]], qv[ev[j]]
            level = cs[_ASSIST]  # the level this command is computed with (the kernel updates it)
            controller_torque(kind, cc, ccj, cs, csj, obs, work)
            if ss[_STOPPED] == 0.0 and not within_limits(sc, scj, obs, tau):
                ss[_STOPPED] = 1.0
                row[_STOP], row[_T] = 1.0, t
                for j in range(nj):
                    ev_j = stops[i, j]
                    ev_j[_SQ], ev_j[_SDQ], ev_j[_STI], ev_j[_STAU] = obs[_OQ, j], obs[_ODQ, j], obs[_OTI, j], tau[j]
            if ss[_STOPPED] != 0.0:  # stopped: the transparent fallback, ramped to by the rate limit
                transparent_torque(fc, fcj, fs, fsj, obs, work)
                level = 0.0
            slew(sc, scj, ssj, tau)
            for j in range(nj):
                u[eu[j]] = tau[j]
                rc[k, c_tau + j] = tau[j]
            rc[k, c_level] = level
            for _ in range(steps[k]):
                _mj_step(m_ptr, d_ptr)
        else:
            if k1 >= n:
                row[_STATUS] = DONE
                row[_VALID] = n


def _argument_examples() -> tuple[object, ...]:
    """Arguments of the types :func:`~low_layer.stepping.simulate` passes to :func:`run_periods` (one row)."""
    return (
        0,
        1,
        np.zeros((1, len(SLOTS)), dtype=np.intp),
        np.zeros((1, len(SLOTS), 2), dtype=np.intp),
        np.zeros((len(INDEX_ROWS), 2), dtype=np.intp),
        np.zeros((1, len(ROW_FIELDS))),
        np.zeros((1, 2, len(STOP_FIELDS))),
        np.zeros((1, 1), dtype=np.int64),
        np.zeros((1, 2)),
        np.zeros(1, dtype=np.intp),
    )


def compile_pending() -> bool:
    """Whether the next block (:func:`~.block.run_block` or :func:`~.run_blocks`) compiles.

    ``True`` on a first run on this machine (or after the low layer's source changed, or with an
    empty ``NUMBA_CACHE_DIR``): the first block then takes about 20-35 s more while numba compiles
    the block loop and writes its cache. ``False`` once the loop is compiled in this process or
    cached on disk. Imports numba (about a second) but compiles and loads nothing.

    Examples
    --------
    >>> import low_layer
    >>> if low_layer.compile_pending():  # doctest: +SKIP
    ...     print("compiling the block loop (about 20-35 s on a first run)...")
    """
    return not cache_ready(run_periods, _argument_examples())
