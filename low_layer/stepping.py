"""Setting blocks up and running them: the one driver of the compiled loop, for one block or a batch.

:func:`setup_block` places the arm and builds the patient, the controller, its transparent
fallback and the supervisor from the carried-over state, and plans the reference
(:class:`BlockSetup`). :func:`simulate` runs any number of set-up blocks together through the
compiled loop (:func:`low_layer.loop.run_periods`; every block keeps its own ``MjData``), reads
MuJoCo's warning counters every :data:`~low_layer.rates.WARN_EVERY` control periods, describes safety
stops (:meth:`~low_layer.controllers.safety.Supervisor.violation`) and divergences
(:func:`~low_layer.arm.divergence`), and assembles each block's trace, metrics and final state.
:func:`~low_layer.block.run_block` is :func:`simulate` of one block and
:func:`~low_layer.batch.runner.run_blocks` of many: a block's result does not depend on what it is run with.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .arm import MAX_SPEED, ArmExo, cuff_torques, divergence
from .controllers import (
    Controller,
    ControllerParams,
    ControllerState,
    Observation,
    SafetyLimits,
    Supervisor,
    Transparent,
    make_controller,
)
from .exercise import BlockReference, Exercise, JointExercise, block_reference
from .loop import (
    DIVERGED,
    FATIGUE_RECORD,
    INDEX_ROWS,
    PATIENT_RECORD,
    ROW_FIELDS,
    SCRATCH_ROWS,
    SLOTS,
    STOP_FIELDS,
    WARNED,
    run_periods,
)
from .metrics import block_metrics
from .patient import Patient, PatientParams, PatientState, Strategy
from .rates import CONTROL_DT, PATIENT_DT, PATIENT_EVERY, POSE_EVERY, physics_steps
from .results import BlockError, BlockEvent, BlockResult, BlockTrace, LowLevelState, readonly

if TYPE_CHECKING:
    from .physics import BlockPhysics

__all__ = ["BlockSetup", "setup_block", "simulate"]

_STATUS, _N, _VALID, _PER_REP, _SEG_REP, _STOP, _T = (
    ROW_FIELDS.index(f) for f in ("status", "n", "valid", "per_rep", "seg_rep", "stop", "t")
)
_SLOT_MODEL, _SLOT_DATA, _SLOT_QPOS, _SLOT_XPOS, _SLOT_XQUAT, _SLOT_WARN = (
    SLOTS.index(f) for f in ("model", "data", "qpos", "xpos", "xquat", "warnings")
)


@dataclass
class BlockSetup:
    """A block ready to run (:func:`setup_block`): what it is, and the components it is run with.

    Attributes
    ----------
    controller, strategy, patient_params, duration, seed
        The block's resolved arguments.
    arm : ArmExo
        Its own ``MjData``, placed at the start state.
    patient, controller_obj, fallback, supervisor
        The components (the fallback is the transparent controller a safety stop switches to).
    reference : BlockReference
        The exercise's reference at every control period.
    substeps : ndarray, shape (n,)
        Physics steps after each control period.
    memory : dict
        Controller states carried over, by controller name.
    qpos_start : ndarray, shape (nq,)
    physics : BlockPhysics
        The compiled model the arm is of (its ``MjData`` goes back to it when the block has run).
    """

    controller: str
    strategy: Strategy
    patient_params: PatientParams
    duration: float
    seed: int
    arm: ArmExo
    patient: Patient
    controller_obj: Controller
    fallback: Transparent
    supervisor: Supervisor
    reference: BlockReference
    substeps: NDArray[np.intp]
    memory: dict[str, ControllerState]
    qpos_start: NDArray[np.float64]
    physics: BlockPhysics

    @property
    def periods(self) -> int:
        """Control periods in the block."""
        return int(self.substeps.shape[0])


def setup_block(
    name: str,
    strat: Strategy,
    params: PatientParams,
    duration: float,
    seed: int,
    state: LowLevelState | None,
    exercise: Exercise | JointExercise,
    controller_params: ControllerParams | None,
    safety: SafetyLimits | None,
    physics: BlockPhysics,
) -> BlockSetup:
    """Place the arm, build patient, controller and supervisor from the carried-over state, plan the reference.

    The arguments are :func:`~low_layer.block.run_block`'s, checked (:func:`~low_layer.block.check_block_args`).
    """
    arm = physics.arm()
    n = physics.spec.n_joints
    state_in = LowLevelState(PatientState.fresh(n), tau_exo=np.zeros(n)) if state is None else state
    _check_state(state_in, arm)
    _check_targets(exercise, arm, placed=state_in.qpos is None)
    if state_in.qpos is None:
        arm.set_pose(exercise.target_array[0])
        if state_in.qvel is not None:
            arm.reset(qpos=arm.qpos(), qvel=state_in.qvel)
    else:
        arm.reset(qpos=state_in.qpos, qvel=state_in.qvel)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    pat = Patient(params, strat, dt=PATIENT_DT, rng=rng, state=state_in.patient, arm=physics.patient_arm)
    memory = {m.name: m for m in state_in.memory}
    memory.setdefault(state_in.controller.name, state_in.controller)
    plant = physics.plant
    ctrl = make_controller(name, plant, controller_params, memory.get(name))
    sup = Supervisor(
        plant.torque_limit,
        plant.joint_range,
        CONTROL_DT,
        safety,
        tau0=state_in.tau_exo,
        joint_groups=plant.joint_groups,
        joint_names=plant.joint_names,
    )
    n_ctrl = max(1, round(duration / CONTROL_DT))
    ref = block_reference(exercise, np.arange(n_ctrl) * CONTROL_DT, arm.q())
    steps = physics_steps(n_ctrl, physics.model.opt.timestep)
    fallback = Transparent(None, plant)
    return BlockSetup(
        name,
        strat,
        params,
        float(duration),
        int(seed),
        arm,
        pat,
        ctrl,
        fallback,
        sup,
        ref,
        steps,
        memory,
        arm.qpos(),
        physics,
    )


def _check_state(state: LowLevelState, arm: ArmExo) -> None:
    """Raise :class:`BlockError` if a carried-over state is of another arm than the block's."""
    n, m = arm.spec.n_joints, arm.model
    got = {
        "state.patient": state.patient.n_joints,
        "state.tau_exo": len(state.tau_exo),
    }
    for name, k in got.items():
        if k != n:
            raise BlockError(f"{name}: a state of {k} joints, this block's arm {arm.spec.name!r} has {n}")
    for name, value, size in (("state.qpos", state.qpos, m.nq), ("state.qvel", state.qvel, m.nv)):
        if value is not None and len(value) != size:
            raise BlockError(f"{name}: expected {size} values for arm {arm.spec.name!r}, got {len(value)}")


def _check_targets(exercise: Exercise | JointExercise, arm: ArmExo, *, placed: bool) -> None:
    """Raise :class:`BlockError` for a target outside the arm's joint ranges (the human's; the exo's too
    for the first target when the block places the arm there).

    A target the exo cannot reach is a test of its safety stop (the supervisor stops at the exo's
    range); one the human joint cannot reach, or a start pose outside either, is not a motion.
    """  # noqa: D205
    targets = np.asarray(exercise.target_array, dtype=np.float64)
    checks = [("the human", arm.human_range, targets)]
    if placed:
        checks.append(("the exo", arm.exo_range, targets[:1]))
    for who, ranges, rows in checks:
        lo, hi = ranges[:, 0], ranges[:, 1]
        bad = np.argwhere((rows < lo - 1e-9) | (rows > hi + 1e-9))
        if bad.size:
            k, j = (int(x) for x in bad[0])
            joint = arm.spec.human_joints[j] if who == "the human" else arm.spec.exo_joints[j]
            raise BlockError(
                f"exercise: {exercise.name!r} target {k} puts joint {joint!r} at {rows[k, j]:.4g} rad, outside "
                f"{who}'s range [{lo[j]:.4g}, {hi[j]:.4g}] on arm {arm.spec.name!r}"
            )


def _index(setups: Sequence[BlockSetup]) -> NDArray[np.intp]:
    """The loop's address table (:data:`~low_layer.loop.INDEX_ROWS`), shape (6, n_joints), shared by the batch."""
    ix = setups[0].arm.index
    if any(s.arm.index != ix for s in setups):
        raise BlockError("jobs: models with different joint or actuator addresses cannot share a batch")
    return np.array([getattr(ix, r) for r in INDEX_ROWS], dtype=np.intp)


def simulate(setups: Sequence[BlockSetup]) -> list[BlockResult]:
    """Run set-up blocks together; the result of each, in order (each as if run alone, bit for bit).

    The setups are spent: their arms' ``MjData`` go back to their physics
    (:meth:`BlockPhysics.recycle <low_layer.physics.BlockPhysics.recycle>`) for later blocks.
    """
    if not setups:
        return []
    index = _index(setups)
    arms = [s.arm for s in setups]
    datas = [a.data for a in arms]
    m0 = arms[0].model
    nq, nv, nbody, nj = m0.nq, m0.nv, m0.nbody, index.shape[1]
    ev = list(arms[0].index.exo_dof)
    rows = np.zeros((len(setups), len(ROW_FIELDS)))
    stops = np.zeros((len(setups), nj, len(STOP_FIELDS)))
    records = []
    for i, s in enumerate(setups):
        n = s.periods
        rows[i, _N] = n
        rows[i, _PER_REP] = float(s.patient_params.slacking_mode == "per_repetition" and s.strategy.slacking_adapts)
        rows[i, _SEG_REP] = float(s.reference.repetition[0])
        records.append(
            (
                np.zeros((n, nq + 2 * nv + nj + 1)),
                np.zeros((-(-n // PATIENT_EVERY), len(PATIENT_RECORD) * nj)),
                np.zeros((-(-n // POSE_EVERY), len(FATIGUE_RECORD) * nj + 7 * nbody)),
            )
        )
    for a in arms:
        a.new_warnings()  # count MuJoCo warnings from here
    keep: list[NDArray[np.generic]] = []  # every array the loop is given by address, alive until it returns
    scratch = np.zeros((SCRATCH_ROWS, nj))  # the loop's scratch, shared by the rows
    ptrs = np.zeros((len(setups), len(SLOTS)), dtype=np.intp)
    dims = np.zeros((len(setups), len(SLOTS), 2), dtype=np.intp)
    for i, s in enumerate(setups):
        d = s.arm.data
        ref = s.reference
        arrays = (
            d.qpos, d.qvel, d.qfrc_passive, d.ctrl, d.xpos, d.xquat,
            np.concatenate([ref.q, ref.dq, ref.ddq], axis=1),
            np.ascontiguousarray(ref.repetition, dtype=np.intp),
            np.ascontiguousarray(s.substeps, dtype=np.intp),
            *s.patient.arrays(),
            s.patient.draws(-(-s.periods // PATIENT_EVERY)),
            *s.controller_obj.arrays(), *s.fallback.arrays(), *s.supervisor.arrays(),
            *records[i],
            scratch,
        )  # fmt: skip
        for slot, x in enumerate(arrays, start=_SLOT_QPOS):
            if not x.flags.c_contiguous:
                raise BlockError(f"jobs[{i}]: {SLOTS[slot]} is not a contiguous array")
            flat = x.ndim == 1 or slot in (_SLOT_XPOS, _SLOT_XQUAT)
            ptrs[i, slot], dims[i, slot] = x.ctypes.data, (x.size, 1) if flat else x.shape
            keep.append(x)
        warn = d.warning.number  # a view into mjData: mjWarningStat {lastinfo, number}, stride 2 int32
        ptrs[i, _SLOT_WARN], dims[i, _SLOT_WARN] = warn.ctypes.data, (2 * warn.shape[0] - 1, 1)
        keep.append(warn)
        ptrs[i, _SLOT_MODEL], ptrs[i, _SLOT_DATA] = s.arm.model._address, d._address
    run_periods(
        0,
        max(s.periods for s in setups),
        ptrs,
        dims,
        index,
        rows,
        stops,
        np.array([d.warning.number for d in datas], dtype=np.int64),
        np.array([a.model.dof_damping[ev] for a in arms], dtype=np.float64),
        np.array([s.controller_obj.kind for s in setups], dtype=np.intp),
    )
    del keep
    results = [_result(s, records[i], rows[i], _events(s, rows[i], stops[i])) for i, s in enumerate(setups)]
    for s in setups:  # the blocks are done with their data
        s.physics.recycle(s.arm)
    return results


def _events(s: BlockSetup, row: NDArray[np.float64], stop: NDArray[np.float64]) -> list[BlockEvent]:
    """The block's events after its loop, in time order: a safety stop, then a divergence (state or warning).

    ``stop``: the observation a safety stop latched on, shape (n_joints, len(STOP_FIELDS)).
    """
    events = []
    if row[_STOP]:
        q, dq, ti, tau = (tuple(stop[:, STOP_FIELDS.index(f)].tolist()) for f in ("q", "dq", "tau_int", "tau"))
        zero = (0.0,) * len(q)
        obs = Observation(float(row[_T]), q, dq, ti, zero, zero, zero)
        s.supervisor.event = ev = s.supervisor.violation(obs, tau)
        events.append(BlockEvent(ev.time, f"safety_stop:{ev.kind}", ev.message + "; ramping to transparent"))
    t = int(row[_VALID]) * CONTROL_DT
    if row[_STATUS] == DIVERGED:
        why = divergence(s.arm.data.qpos, s.arm.data.qvel, MAX_SPEED)
        events.append(BlockEvent(t, "diverged", f"simulation diverged ({why}); block stopped"))
    elif row[_STATUS] == WARNED:
        warns = s.arm.new_warnings()
        events.append(BlockEvent(t, "mujoco_warning", f"MuJoCo warnings raised: {list(warns)}"))
        why = "MuJoCo warning: " + ", ".join(warns)
        events.append(BlockEvent(t, "diverged", f"simulation diverged ({why}); block stopped"))
    return events


def _columns(a: NDArray[np.float64], index: Sequence[int], offset: int = 0) -> NDArray[np.float64]:
    """Columns ``offset + index`` of a 2-D array, a contiguous copy (numpy's take is faster than copying a slice)."""
    return a[:, [offset + k for k in index]]


def _trace(
    s: BlockSetup, rc: NDArray[np.float64], rp: NDArray[np.float64], rf: NDArray[np.float64], n: int
) -> BlockTrace:
    """The block's :class:`~low_layer.results.BlockTrace` from the loop's records of ``n`` periods (vectorized)."""
    m, ix = s.arm.model, s.arm.index
    nq, nv, nb, nj = m.nq, m.nv, m.nbody, len(ix.human_qpos)
    rc, rp, rf = rc[:n], rp[: -(-n // PATIENT_EVERY)], rf[: -(-n // POSE_EVERY)]
    hv = ix.human_dof
    # the cuffs' torque on the human joints (elementwise: computed on those columns alone)
    tau_int = cuff_torques(
        _columns(rc, hv, nq + nv), _columns(rc, hv, nq), np.ascontiguousarray(m.dof_damping[list(hv)])
    )
    nf = len(FATIGUE_RECORD) * nj
    ma_mf = rf[:, :nf].reshape(-1, nj, len(FATIGUE_RECORD))  # (frame, joint, [MA, MF])
    # (frame, held period, joint, [MA, MR, MF]): each frame's fractions held until the next frame
    fatigue = np.empty((ma_mf.shape[0], POSE_EVERY, nj, 3))
    ma, mf = ma_mf[:, None, :, 0], ma_mf[:, None, :, 1]
    fatigue[..., 0], fatigue[..., 1], fatigue[..., 2] = ma, 1.0 - ma - mf, mf
    poses = rf[:, nf:]

    def held(name: str) -> NDArray[np.float64]:
        col = PATIENT_RECORD.index(name) * nj
        return readonly(np.repeat(rp[:, col : col + nj], PATIENT_EVERY, axis=0)[:n])

    c_tau = nq + 2 * nv
    bodies = ix.bodies
    return BlockTrace(
        time=readonly(np.arange(n) * CONTROL_DT),
        q=readonly(_columns(rc, ix.human_qpos)),
        dq=readonly(_columns(rc, hv, nq)),
        q_ref=readonly(s.reference.q[:n]),
        q_exo=readonly(_columns(rc, ix.exo_qpos)),
        tau_human=held("total"),
        tau_voluntary=held("voluntary"),
        tau_reflex=held("reflex"),
        tau_exo=readonly(_columns(rc, range(nj), c_tau)),
        tau_interaction=readonly(tau_int),
        fatigue=readonly(fatigue.reshape(-1, nj, 3)[:n]),
        assistance=readonly(rc[:, c_tau + nj]),
        body_names=tuple(s.arm.spec.body_names),
        body_time=readonly(np.arange(0, n, POSE_EVERY) * CONTROL_DT),
        body_pos=readonly(_columns(poses, [3 * b + k for b in bodies for k in range(3)]).reshape(-1, len(bodies), 3)),
        body_quat=readonly(
            _columns(poses, [4 * b + k for b in bodies for k in range(4)], 3 * nb).reshape(-1, len(bodies), 4)
        ),
    )


def _final_state(s: BlockSetup, rc: NDArray[np.float64], n: int, diverged: bool) -> LowLevelState:
    """What carries over: patient and controller state, the arm's pose, the last torque, controller memory.

    After a divergence the arm restarts at rest at the last valid pose (zeros if none is finite).
    """
    nq = len(s.qpos_start)
    if diverged:
        qpos = rc[n - 1, :nq].copy() if n else s.qpos_start.copy()
        if not np.isfinite(qpos).all():
            qpos = np.zeros(nq)
        qvel, tau_last = np.zeros(s.arm.model.nv), np.zeros(len(s.arm.index.exo_qpos))
    else:
        qpos, qvel, tau_last = s.arm.qpos(), s.arm.qvel(), np.asarray(s.supervisor.last, dtype=np.float64)
    cstate = s.controller_obj.state
    memory = dict(s.memory)
    memory[cstate.name] = cstate
    return LowLevelState(s.patient.state, cstate, qpos, qvel, tau_last, tuple(memory.values()))


def _result(
    s: BlockSetup, rec: tuple[NDArray[np.float64], ...], row: NDArray[np.float64], events: list[BlockEvent]
) -> BlockResult:
    """What a block returns after its loop (``row``: its loop state, :data:`~low_layer.loop.ROW_FIELDS`)."""
    n = int(row[_VALID])
    diverged = row[_STATUS] in (DIVERGED, WARNED)
    status = "diverged" if diverged else "safety_stop" if row[_STOP] else "ok"
    trace = _trace(s, rec[0], rec[1], rec[2], n)
    metrics = block_metrics(
        trace,
        fatigue=s.patient.fatigued_fraction,
        assistance=s.controller_obj.assistance,
        effort_level=s.patient.effort,
        valid_duration=n * CONTROL_DT if diverged else s.duration,
    )
    return BlockResult(
        controller=s.controller,
        strategy=s.strategy.name,
        patient=s.patient_params.name,
        seed=s.seed,
        duration=s.duration,
        status=status,
        events=tuple(events),
        metrics=metrics,
        trace=trace,
        final_state=_final_state(s, rec[0], n, diverged),
        arm=s.arm.spec.name,
    )
