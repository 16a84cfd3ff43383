"""One exercise block: the patient and one controller drive the arm-exo model for ``duration`` seconds.

The rates (physics 1 kHz, controllers 200 Hz, patient 100 Hz, trace 200 Hz, poses 50 Hz) and why
they are faithful: :mod:`low_layer.rates`.

``benchmarks/bench_block.py`` measures a block against bare ``mj_step`` of the same model.

Divergence (non-finite state, a joint faster than 50 rad/s, or a MuJoCo warning) stops the block
with status ``"diverged"``; metrics are computed over the valid part and are always finite. A safety
stop (:mod:`low_layer.controllers.safety`) ramps the exo to transparent and lets the block finish
with status ``"safety_stop"``.

:func:`run_block` reads as its steps: check the arguments (:func:`check_block_args`), set up the
components (:func:`~low_layer.stepping.setup_block`: arm, patient, controller, supervisor, and the
reference of :func:`~low_layer.exercise.block_reference`), and run it
(:func:`~low_layer.stepping.simulate`: the compiled loop of :mod:`low_layer.loop`, then the trace,
the metrics of :func:`~low_layer.metrics.block_metrics` and the final state). What a block returns
(:class:`~low_layer.results.BlockResult`, :class:`~low_layer.results.LowLevelState`, ...) is
defined in :mod:`low_layer.results`, its metrics in :mod:`low_layer.metrics`.
"""

from __future__ import annotations

import math

import numpy as np

from .anthropometry import ModelParameterError
from .controllers import ControllerParams, SafetyLimits, resolve_controller
from .errors import is_number
from .exercise import DEFAULT_EXERCISES, Exercise, JointExercise
from .model import DEFAULT_ARM, ArmSpec, arm_spec
from .patient import Patient, PatientParams, Strategy
from .patient.generator import resolve_patient, resolve_strategy
from .patient.joints import PLANAR_ARM
from .physics import BlockPhysics, block_physics
from .rates import CONTROL_DT, MAX_DURATION, PATIENT_DT
from .results import BlockError, BlockResult, LowLevelState
from .stepping import setup_block, simulate

__all__ = ["check_block_args", "resolve_exercise", "rest", "run_block"]


def check_block_args(
    controller: object,
    strategy: object,
    patient: object,
    duration: object,
    seed: object,
    state: object,
    exercise: object,
    safety: object,
    arm: object = DEFAULT_ARM,
) -> tuple[str, Strategy, PatientParams, Exercise | JointExercise]:
    """Validate :func:`run_block`'s arguments; the resolved controller name, strategy, patient and exercise.

    Raises
    ------
    ValueError
        (:class:`~low_layer.results.BlockError` or a controller/patient error) naming the argument.
    """
    resolve_controller(controller)
    strat = resolve_strategy(strategy, error=BlockError)
    params = resolve_patient(patient, error=BlockError)
    if not (is_number(duration) and math.isfinite(duration) and CONTROL_DT <= duration <= MAX_DURATION):
        raise BlockError(
            f"duration: must be a finite number in [{CONTROL_DT}, {MAX_DURATION}] s (one control period to an hour), "
            f"got {duration!r}"
        )
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise BlockError(f"seed: must be a non-negative int, got {seed!r}")
    if state is not None and not isinstance(state, LowLevelState):
        raise BlockError(f"state: expected LowLevelState or None, got {type(state).__name__}")
    try:
        spec = arm_spec(arm)  # type: ignore[arg-type]
    except ModelParameterError as exc:
        raise BlockError(str(exc)) from None
    exercise, n_ex = resolve_exercise(exercise, spec)
    if n_ex != spec.n_joints:
        raise BlockError(f"exercise: {exercise.name!r} has {n_ex} joints, arm {spec.name!r} has {spec.n_joints}")
    if safety is not None and not isinstance(safety, SafetyLimits):
        raise BlockError(f"safety: expected SafetyLimits or None, got {type(safety).__name__}")
    return str(controller), strat, params, exercise


def resolve_exercise(exercise: object, spec: ArmSpec) -> tuple[Exercise | JointExercise, int]:
    """The exercise a block of arm ``spec`` runs (its default for None) and the exercise's joint count.

    Raises
    ------
    BlockError
        For None on an arm without a default exercise, or what is not an exercise.
    """
    if exercise is None:
        if spec.name not in DEFAULT_EXERCISES:
            raise BlockError(f"exercise: arm {spec.name!r} has no default exercise; give a JointExercise")
        exercise = DEFAULT_EXERCISES[spec.name]
    if not isinstance(exercise, Exercise | JointExercise):
        raise BlockError(f"exercise: expected Exercise, JointExercise or None, got {type(exercise).__name__}")
    return exercise, 2 if isinstance(exercise, Exercise) else exercise.n_joints


def rest(
    state: LowLevelState, duration: float, patient: str | PatientParams = "moderate", *, arm: str = DEFAULT_ARM
) -> LowLevelState:
    """The state after a pause of ``duration`` s with the arm supported: fatigue recovers (3CC-r).

    Parameters
    ----------
    state : LowLevelState
    duration : float
        Rest, s, >= 0.
    patient : str or PatientParams
        The patient (recovery rates).
    arm : str
        The arm the state is of (:data:`~low_layer.model.ARMS`; default the planar arm).

    Returns
    -------
    LowLevelState
        Same arm pose at rest, exo torque zero, patient state recovered.
    """
    if not isinstance(state, LowLevelState):
        raise BlockError(f"state: expected LowLevelState (a block's final_state), got {type(state).__name__}")
    params = resolve_patient(patient, error=BlockError)
    try:
        spec = arm_spec(arm)
    except ModelParameterError as exc:
        raise BlockError(str(exc)) from None
    if spec.closed_form:
        joints = PLANAR_ARM
    else:
        joints = block_physics(float(params.body_height), float(params.body_mass), arm=spec.name).patient_arm
    if state.patient.n_joints != joints.n_joints:
        raise BlockError(f"state: a state of {state.patient.n_joints} joints, arm {spec.name!r} has {joints.n_joints}")
    p = Patient(params, "passive", dt=PATIENT_DT, rng=np.random.default_rng(0), state=state.patient, arm=joints)
    p.rest(duration)
    return LowLevelState(p.state, state.controller, state.qpos, None, np.zeros(joints.n_joints), state.memory)


def run_block(
    controller: str = "assist_as_needed",
    strategy: str | Strategy = "active",
    patient: str | PatientParams = "moderate",
    duration: float = 20.0,
    seed: int = 0,
    state: LowLevelState | None = None,
    exercise: Exercise | JointExercise | None = None,
    *,
    controller_params: ControllerParams | None = None,
    safety: SafetyLimits | None = None,
    physics: BlockPhysics | None = None,
    arm: str = DEFAULT_ARM,
) -> BlockResult:
    """Simulate one exercise block.

    Parameters
    ----------
    controller : str
        A name in :data:`low_layer.CONTROLLERS <low_layer.controllers.CONTROLLERS>`.
    strategy : str or Strategy
        A name in :data:`low_layer.STRATEGIES <low_layer.patient.strategies.STRATEGIES>` (the patient agent's action).
    patient : str or PatientParams
        A name in :data:`low_layer.PATIENTS <low_layer.patient.params.PATIENTS>` or custom parameters (their body height
        and mass also scale the model).
    duration : float
        Simulated seconds, in [0.005, 3600]: whole control periods of 5 ms are simulated, the nearest
        number to ``duration`` (``result.duration`` is the value asked for).
    seed : int
        Seed of the patient's motor noise; the same arguments give the same result, bit for bit.
    state : LowLevelState, optional
        Carried over from the previous block (``result.final_state``). Default: a fresh patient with
        the arm at rest at the exercise's first target.
    exercise : Exercise or JointExercise, optional
        Default the arm's (:data:`low_layer.exercise.DEFAULT_EXERCISES`: the planar arm's
        :data:`~low_layer.exercise.DEFAULT_EXERCISE`); the reference restarts at ``t = 0``, after a
        minimum-jerk lead-in back to the first target when ``state`` leaves the arm elsewhere.
    controller_params : ControllerParams, optional
        Non-default parameters of the controller (its own ``Params`` class).
    safety : SafetyLimits, optional
        Non-default safety limits.
    physics : BlockPhysics, optional
        Another compiled model (:func:`~low_layer.physics.block_physics` with a timestep or integrator; the timestep
        study uses it). Default: the MJCF's physics for the patient's body and the arm.
    arm : str
        A name in :data:`low_layer.model.ARMS`: ``"arm_exo"`` (the default, planar) or ``"arm4"`` (the
        four-joint 3D arm). ``physics``, ``state`` and ``exercise`` must be of that arm.

    Returns
    -------
    BlockResult

    Raises
    ------
    ValueError
        (:class:`~low_layer.results.BlockError`, :class:`~low_layer.controllers.base.ControllerError`, patient errors)
        on a bad argument, naming it; :class:`~low_layer.controllers.design.UnstableDesignError` on an unstable
        controller design.

    Examples
    --------
    >>> moved = run_block("passive_tracking", "passive", "severe", duration=4.0)
    >>> free = run_block("transparent", "passive", "severe", duration=4.0)
    >>> moved.status, moved.metrics.tracking_rmse < free.metrics.tracking_rmse
    ('ok', True)
    """
    name, strat, params, exercise = check_block_args(
        controller, strategy, patient, duration, seed, state, exercise, safety, arm
    )
    if physics is None:
        physics = block_physics(float(params.body_height), float(params.body_mass), arm=arm)
    elif not isinstance(physics, BlockPhysics):
        raise BlockError(f"physics: expected BlockPhysics or None, got {type(physics).__name__}")
    elif physics.spec.name != arm:
        raise BlockError(f"physics: compiled for arm {physics.spec.name!r}, the block runs arm {arm!r}")
    setup = setup_block(name, strat, params, duration, seed, state, exercise, controller_params, safety, physics)
    return simulate([setup])[0]
