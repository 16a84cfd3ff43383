"""The standard unassisted probe: a fixed clinical-style test of the arm, independent of the therapy.

Three blocks of :func:`~low_layer.block.run_block`, always the same (the probe never depends on
what the therapy did, except through the patient it meets):

1. **Reaches** (:data:`PROBE_REACHES`, 10 s): exo ``transparent``, patient ``active``, from rest at
   home (shoulder 17 deg, elbow 80 deg) to a forward reach (69 deg, 23 deg), home, and a high reach
   (92 deg, 11 deg) and home; 1.5 s minimum-jerk reaches, 1 s holds. The patient is told to try
   (effort level reset to 1: slacking from the therapy does not carry into a test); fatigue carries.
2. **Positioning** (:data:`POSITION_TIME`, 3 s): as the examiner places the arm for NIHSS item 5,
   the exo (``passive_tracking``) brings the arm to 90 deg shoulder flexion, elbow nearly straight
   (:data:`HOLD_POSE`), patient relaxed (``passive``).
3. **Hold** (:data:`HOLD_TIME` = 10 s, NIHSS item 5): the exo lets go (``transparent``, torque ramped
   down by the supervisor's rate limit), patient ``active`` holding the pose; drift is read from the
   last second.

The score (:class:`~low_layer.outcomes.probe_score.ProbeScore`) is computed by
:func:`~low_layer.outcomes.probe_score.score_probe`: active ROM, peak hand speed, SPARC and LDJ of
the reaches, hold drift, an NIHSS item-5 estimate and a Fugl-Meyer-like 0-66 proxy.

:func:`supported_rest` is the rest between blocks a clinic uses, built from the same step as the
positioning: the exo holds the arm where it is while the patient relaxes, so that a rest is never a
limp arm in a transparent exo, and the next block starts with the exo already carrying the arm.

A block that ends in a safety stop is scored as it is (the exo ramps to transparent and the block runs
to its end: what the patient then does is the test's outcome). A block that diverges is a simulation
failure, not patient behaviour (its trace stops early): the probe raises :class:`ProbeError` naming
the block, the patient, the seed, when and why, instead of scoring it.

:func:`fresh_probe` is the probe of a patient no block has touched yet (a study's baseline),
remembered in the process: a trial's policies, and a sensitivity study's parameter samples, meet the
same patient at enrolment with the same seed, so its baseline is run once.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from low_layer.errors import LowLayerError, is_number

from .anthropometry import ModelParameterError, anthropometry
from .arm import ArmExo
from .block import rest, run_block
from .exercise import DEFAULT_EXERCISES, Exercise, JointExercise
from .memo import BoundedMemo
from .model import DEFAULT_ARM, arm_spec
from .outcomes.probe_score import ProbeScore, score_probe
from .patient import PATIENTS, PatientParams, PatientState
from .physics import block_physics
from .results import BlockResult, LowLevelState

__all__ = [
    "HOLD_POSE",
    "HOLD_TIME",
    "POSITION_TIME",
    "PROBE_REACHES",
    "SETTLE_TIME",
    "FRESH_PROBES_KEPT",
    "ProbeError",
    "SupportedRest",
    "fresh_probe",
    "fresh_state",
    "require_scorable",
    "run_probe",
    "supported_rest",
]

#: The probe's reaches (joint targets ``(shoulder, elbow)``, rad): home, forward, home, high.
PROBE_REACHES: Final = Exercise(
    targets=((0.30, 1.40), (1.20, 0.40), (0.30, 1.40), (1.60, 0.20)),
    reach_time=1.5,
    hold_time=1.0,
    name="probe_reaches",
)
#: NIHSS item-5 posture: shoulder flexed 90 deg, elbow at 10 deg (kept off the 0 deg stop of the
#: human and exo elbows, which gravity pushes the straight forearm against), rad.
HOLD_POSE: Final = (math.pi / 2, 0.17)
#: Duration of the exo-guided positioning into :data:`HOLD_POSE`, s (2 s reach, 1 s settle).
POSITION_TIME: Final = 3.0
#: Unsupported hold, s (NIHSS item 5 counts 10 s).
HOLD_TIME: Final = 10.0

_POSITIONING: Final = Exercise(targets=(HOLD_POSE, HOLD_POSE), reach_time=2.0, hold_time=1.0, name="probe_position")
_HOLD: Final = Exercise(targets=(HOLD_POSE, HOLD_POSE), reach_time=0.5, hold_time=HOLD_TIME, name="probe_hold")
_HOLD_HOME: Final = PROBE_REACHES.targets[0]
_HOLD_BLOCK: Final = HOLD_TIME + 0.5  # room for a 0.5 s lead-in if positioning left the arm off the pose


class ProbeError(LowLayerError):
    """Bad argument to the probe, or a probe block that diverged; the message names it."""


def require_scorable(
    result: BlockResult, block: str, params: PatientParams, seed: int, error: type[LowLayerError], scored: str
) -> BlockResult:
    """``result``, unless its block diverged: then ``error``, one line naming the block, patient, seed, when and why.

    A diverged block's trace ends at the divergence (a safety stop's runs to the end and is scored):
    what it holds is the simulation failing, not the patient, so the probe cannot be scored from it.
    """
    if result.status != "diverged":
        return result
    event = next((e for e in result.events if e.kind == "diverged"), None)
    when = result.metrics.valid_duration if event is None else event.time
    why = "no divergence event" if event is None else event.message
    why = why.removeprefix("simulation diverged (").removesuffix("); block stopped")
    raise error(
        f"probe block {block!r} of patient {params.name!r} (seed {seed}) diverged at t = {when:g} s ({why}): "
        f"cannot score {scored}"
    )


def _params(patient: object) -> PatientParams:
    if isinstance(patient, str):
        if patient not in PATIENTS:
            raise ProbeError(f"patient: unknown preset {patient!r}; known: {sorted(PATIENTS)}")
        patient = PATIENTS[patient]
    if not isinstance(patient, PatientParams):
        raise ProbeError(f"patient: expected a preset name or PatientParams, got {type(patient).__name__}")
    return patient


def fresh_state(arm: str = DEFAULT_ARM) -> LowLevelState:
    """A fresh patient at rest on ``arm`` (:data:`~low_layer.model.ARMS`): what a block starts from by default."""
    try:
        n = arm_spec(arm).n_joints
    except ModelParameterError as exc:
        raise ProbeError(str(exc)) from None
    return LowLevelState(PatientState.fresh(n), tau_exo=np.zeros(n))


#: Fresh patients' probes a process keeps (:func:`fresh_probe`): a sensitivity study's whole cohort
#: (its samples run patient after patient), a trial's patient under every policy.
FRESH_PROBES_KEPT: Final = 64

#: The probes of fresh patients run in this process (:func:`fresh_probe`), by patient, seed and arm.
_FRESH_PROBES: Final[BoundedMemo[ProbeScore]] = BoundedMemo(FRESH_PROBES_KEPT)


def fresh_probe(patient: str | PatientParams, seed: int = 0, *, arm: str = DEFAULT_ARM) -> ProbeScore:
    """:func:`run_probe` of ``patient`` before any block (:func:`fresh_state`), run once per process for each input.

    A probe is a function of the patient, the state it meets, the seed and the arm; on a fresh state
    the patient's parameters, the seed and the arm say everything, so the score of an earlier call
    with the same three is returned (the same object: a frozen score, to be read, not changed; its
    arrays are read-only). The process keeps the last :data:`FRESH_PROBES_KEPT` of them.

    Parameters
    ----------
    patient : str or PatientParams
    seed : int
    arm : str

    Returns
    -------
    ProbeScore
        Equal to ``run_probe(patient, fresh_state(arm), seed, arm=arm)``.
    """
    params = _params(patient)

    def probe() -> ProbeScore:
        score = run_probe(params, fresh_state(arm), seed, arm=arm)
        _freeze(score)
        return score

    return _FRESH_PROBES.get_or_make((params, seed, arm), probe)


def _freeze(x: object) -> None:
    """Make every array inside ``x`` (a dataclass, mapping or sequence of them, at any depth) read-only."""
    if isinstance(x, np.ndarray):
        x.setflags(write=False)
    elif dataclasses.is_dataclass(x) and not isinstance(x, type):
        for f in dataclasses.fields(x):
            _freeze(getattr(x, f.name))
    elif isinstance(x, dict):
        for v in x.values():
            _freeze(v)
    elif isinstance(x, tuple | list):
        for v in x:
            _freeze(v)


def run_probe(
    patient: str | PatientParams, state: LowLevelState | None = None, seed: int = 0, *, arm: str = DEFAULT_ARM
) -> ProbeScore:
    """Run the standard unassisted probe on ``patient`` and score it.

    Parameters
    ----------
    patient : str or PatientParams
        A preset name or the patient's (possibly recovered) parameters.
    state : LowLevelState, optional
        Where the patient is: its fatigue carries into the probe; its effort level is reset to 1
        (the patient is told to try) and the arm starts at rest at home whatever the pose was.
    seed : int
        Seed of the patient's motor noise (the three blocks use ``seed``, ``seed + 1``, ``seed + 2``).
    arm : str
        The arm (:data:`~low_layer.model.ARMS`): the planar arm's probe is this module's; ``arm4``'s is
        :func:`low_layer.probe3d.run_probe3d` (the Fugl-Meyer arm items it can perform), which
        gives the same ``fm_proxy`` and ``nihss_motor_arm``.

    Returns
    -------
    ProbeScore

    Raises
    ------
    ProbeError
        A bad argument, or a block of the probe diverged (the message names the block, when and why;
        the probe stops there). The 3D arm's probe raises :class:`~low_layer.probe3d.Probe3DError`.
    """
    params = _params(patient)
    try:
        closed = arm_spec(arm).closed_form
    except ModelParameterError as exc:
        raise ProbeError(str(exc)) from None
    if not closed:
        from .probe3d import run_probe3d  # the 3D arm's items (imported only for it)

        return run_probe3d(params, state, seed)  # type: ignore[return-value]
    if state is not None and not isinstance(state, LowLevelState):
        raise ProbeError(f"state: expected LowLevelState or None, got {type(state).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ProbeError(f"seed: must be a non-negative int, got {seed!r}")
    seed = int(seed)
    patient_state = LowLevelState().patient if state is None else state.patient
    start = LowLevelState(patient=dataclasses.replace(patient_state, effort=1.0))

    def block(controller: str, strategy: str, duration: float, k: int, at: LowLevelState, ex: Exercise) -> BlockResult:
        result = run_block(controller, strategy, params, duration, seed + k, at, ex)
        return require_scorable(result, ex.name, params, seed + k, ProbeError, "the probe")

    reach = block("transparent", "active", PROBE_REACHES.period, 0, start, PROBE_REACHES)
    placed = block("passive_tracking", "passive", POSITION_TIME, 1, reach.final_state, _POSITIONING)
    hold = block("transparent", "active", _HOLD_BLOCK, 2, placed.final_state, _HOLD)
    body = anthropometry(params.body_height, params.body_mass)
    tr = reach.trace
    fs = 1.0 / float(tr.time[1] - tr.time[0])
    n_hold = round(HOLD_TIME * fs)
    return score_probe(
        tr.q,
        tr.dq,
        tr.q_ref,
        hold.trace.q[-n_hold:],
        HOLD_POSE[0],
        fs,
        body.upper_arm.length,
        body.forearm.length,
        statuses=(reach.status, placed.status, hold.status),
    )


#: Simulated part of a supported rest, s: the exo catches and holds the arm (the rest of the rest is
#: the closed-form 3CC-r recovery of :func:`~low_layer.block.rest`).
SETTLE_TIME: Final = 1.5


@dataclass(frozen=True)
class SupportedRest:
    """Outcome of :func:`supported_rest`.

    Attributes
    ----------
    final_state : LowLevelState
        Pass as ``state=`` to the next block: arm at rest where it was held, ``tau_exo`` the torque
        that holds it (the next controller takes over from it through the rate limit).
    status : str
        Status of the simulated hold (``"ok"``, or ``"safety_stop"`` / ``"diverged"`` if the hold
        itself failed).
    hold_torque : ndarray, shape (n_joints,)
        Exo torque holding the arm, N m.
    """

    final_state: LowLevelState
    status: str
    hold_torque: np.ndarray


def supported_rest(
    state: LowLevelState, duration: float, patient: str | PatientParams, seed: int = 0, *, arm: str = DEFAULT_ARM
) -> SupportedRest:
    """A rest of ``duration`` s with the arm held by the exo where it is, the patient relaxed.

    The first :data:`SETTLE_TIME` s are simulated (``passive_tracking`` holding the current human
    pose, patient ``passive``; the arm is taken from rest there, as a therapist stops it before a
    pause); the remainder is the closed-form 3CC-r recovery of :func:`~low_layer.block.rest` with
    the holding torque kept, so the next block starts supported.

    Parameters
    ----------
    state : LowLevelState
        Where the previous block left the patient (``final_state``).
    duration : float
        Rest, s, >= 0 (0 returns ``state`` unchanged).
    patient : str or PatientParams
    seed : int
        Seed of the simulated hold.
    arm : str
        The arm (:data:`~low_layer.model.ARMS`; default the planar arm); ``state`` is of it.

    Returns
    -------
    SupportedRest
    """
    if not isinstance(state, LowLevelState):
        raise ProbeError(f"state: expected LowLevelState, got {type(state).__name__}")
    if not (is_number(duration) and math.isfinite(duration) and duration >= 0):
        raise ProbeError(f"duration: must be a finite number >= 0 s, got {duration!r}")
    if duration == 0:
        return SupportedRest(state, "ok", np.asarray(state.tau_exo, dtype=np.float64))
    params = _params(patient)
    try:
        spec = arm_spec(arm)
    except ModelParameterError as exc:
        raise ProbeError(str(exc)) from None
    held_ex: Exercise | JointExercise
    if spec.closed_form:
        pose = _HOLD_HOME if state.qpos is None else (float(state.qpos[0]), float(state.qpos[1]))
        held_ex = Exercise(targets=(pose, pose), reach_time=0.5, hold_time=SETTLE_TIME, name="supported_rest")
    else:
        physics = block_physics(float(params.body_height), float(params.body_mass), arm=spec.name)
        arm_exo = ArmExo(physics.model, spec)
        ranges = arm_exo.human_range
        where = DEFAULT_EXERCISES[spec.name].target_array[0] if state.qpos is None else state.qpos
        q = np.asarray(where, dtype=np.float64)
        q = q[list(arm_exo.index.human_qpos)] if state.qpos is not None else q
        q = np.clip(q, ranges[:, 0], ranges[:, 1])
        held_ex = JointExercise(
            targets=(tuple(q.tolist()), tuple(q.tolist())),
            ranges=tuple((float(lo), float(hi)) for lo, hi in ranges),
            joints=spec.human_joints,
            reach_time=0.5,
            hold_time=SETTLE_TIME,
            name="supported_rest",
        )
    settle = min(float(duration), SETTLE_TIME)
    start = dataclasses.replace(state, qvel=None)
    held = run_block("passive_tracking", "passive", params, settle, seed, start, held_ex, arm=spec.name)
    fin = held.final_state
    rested = rest(fin, float(duration) - settle, params, arm=spec.name) if duration > settle else fin
    tau = np.asarray(fin.tau_exo, dtype=np.float64)
    final = LowLevelState(rested.patient, fin.controller, fin.qpos, None, tau, fin.memory)
    return SupportedRest(final, held.status, tau)
