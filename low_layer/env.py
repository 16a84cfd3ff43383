"""Gymnasium env ``camdp/ArmExo-v0``: command the exoskeleton's motors while the simulated patient moves.

A plain :class:`gymnasium.Env` that owns its ``MjModel`` (gymnasium's ``MujocoEnv`` needs an XML path
and ``imageio`` and would expose the patient's actuators as actions).
"""

from __future__ import annotations

import math
from typing import Any, Final, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from .anthropometry import ModelParameterError
from .arm import MAX_SPEED, ArmExo
from .block import resolve_exercise
from .errors import is_number
from .exercise import Exercise, JointExercise
from .model import DEFAULT_ARM, arm_spec
from .patient import Patient, PatientParams, Strategy
from .patient.generator import resolve_patient, resolve_strategy
from .physics import block_physics
from .rates import CONTROL_DT, PATIENT_DT, physics_steps
from .registration import ENV_ID, register_env
from .results import BlockError

__all__ = ["ENV_ID", "ArmExoEnv", "register_env"]

#: Bound of the interaction-torque observations, N m (values beyond are clipped).
OBS_TORQUE: Final = 200.0


class ArmExoEnv(gym.Env[NDArray[np.float64], NDArray[np.float32]]):
    """Drive the exoskeleton's motors (two on the planar arm, four on ``arm4``); the patient (hidden) acts inside.

    The arm follows a cyclic minimum-jerk reaching exercise; the agent plays the exo's controller at
    200 Hz (one step = 5 ms = 5 physics steps of 1 ms, Euler). The patient model runs at 100 Hz inside
    (see :mod:`low_layer.block` for why these rates are faithful).

    ## Action space

    ``Box(-1, 1, (n,), float32)``, n the arm's joints (2 on the planar arm, below; 4 on ``arm4``:
    shoulder flexion, abduction, rotation, elbow, limits 60, 60, 30, 30 N m): normalized exo motor
    torques; the applied torque is ``action * torque_limit`` (planar: 60 N m shoulder, 30 N m elbow).
    An action must be a numeric array (or sequence) of exactly that shape, finite, inside the box:
    anything else is refused with a :class:`~low_layer.results.BlockError` naming what is wrong.

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | exo shoulder torque / 60 N m | -1 | 1 | - |
    | 1 | exo elbow torque / 30 N m | -1 | 1 | - |

    ## Observation space

    ``Box(-high, high, (5 n,), float64)``, only what a real exo measures (never the patient's state);
    values are clipped to the bounds (planar arm below; ``arm4``: the same five groups of four, in its
    joint order):

    | Num | Observation | Bound | Unit |
    |-----|-------------|-------|------|
    | 0 | exo shoulder angle | 2 pi | rad |
    | 1 | exo elbow angle | 2 pi | rad |
    | 2 | exo shoulder angular velocity | 50 | rad/s |
    | 3 | exo elbow angular velocity | 50 | rad/s |
    | 4 | interaction torque on the exo shoulder (cuffs) | 200 | N m |
    | 5 | interaction torque on the exo elbow (cuffs) | 200 | N m |
    | 6 | reference shoulder angle | 2 pi | rad |
    | 7 | reference elbow angle | 2 pi | rad |
    | 8 | reference shoulder velocity | 50 | rad/s |
    | 9 | reference elbow velocity | 50 | rad/s |

    ## Rewards

    ``reward = -|q_human - q_ref|^2 - 1e-4 |tau_exo|^2 - 1e-3 |tau_interaction|^2`` (rad^2, N m^2):
    track the reference with the *human* arm (the simulator knows it), cheaply and gently.

    ## Starting state

    The arm and the exo at rest at the exercise's first target; a fresh patient.

    ## Episode end

    *Terminated* when the state diverges (non-finite, a joint faster than 50 rad/s) or an exo joint
    reaches its mechanical stop. *Truncated* after ``episode_duration`` seconds (default 20 s, 4000
    steps).

    After the episode ends (terminated or truncated), :meth:`step` raises
    ``gymnasium.error.ResetNeeded`` until :meth:`reset`.

    ## Arguments

    ``gymnasium.make("camdp/ArmExo-v0", patient="moderate", strategy="active", exercise=None,
    episode_duration=20.0, arm="arm_exo")`` (``arm="arm4"``: the four-joint 3D arm, its default
    exercise :data:`~low_layer.exercise.ARM4_EXERCISE`). The patient's motor noise uses the env's
    ``np_random``: the same ``reset(seed=...)`` and the same actions give the same observations, bit
    for bit; a seed is an int >= 0 or ``None``.

    ## Info

    ``tau_human`` (n,), ``tau_voluntary`` (n,), ``q_human`` (n,), ``tracking_error`` (rad),
    ``fatigue`` (mean fatigued fraction), ``time`` (s).
    """

    metadata: dict[str, Any] = {"render_modes": [], "render_fps": 200}  # noqa: RUF012

    def __init__(
        self,
        patient: str | PatientParams = "moderate",
        strategy: str | Strategy = "active",
        exercise: Exercise | JointExercise | None = None,
        episode_duration: float = 20.0,
        render_mode: str | None = None,
        arm: str = DEFAULT_ARM,
    ) -> None:
        self._strategy = resolve_strategy(strategy, error=BlockError)
        self._params = resolve_patient(patient, error=BlockError)
        if render_mode is not None:
            raise BlockError(f"render_mode: this env does not render, got {render_mode!r}")
        if not (is_number(episode_duration) and math.isfinite(episode_duration) and episode_duration > 0):
            raise BlockError(f"episode_duration: must be a finite number > 0 s, got {episode_duration!r}")
        try:
            spec = arm_spec(arm)
        except ModelParameterError as exc:
            raise BlockError(str(exc)) from None
        self.exercise, n_ex = resolve_exercise(exercise, spec)
        if n_ex != spec.n_joints:
            raise BlockError(f"exercise: expected an exercise of arm {spec.name!r}'s {spec.n_joints} joints")
        self.episode_duration = float(episode_duration)
        physics = block_physics(float(self._params.body_height), float(self._params.body_mass), arm=spec.name)
        self.model = physics.model
        self.arm = ArmExo(self.model, spec)
        self._patient_arm = physics.patient_arm
        n = self.n_joints = spec.n_joints
        self._limit = np.asarray(physics.plant.torque_limit, dtype=np.float64)
        self._range = np.asarray(physics.plant.joint_range, dtype=np.float64)
        self._patient_every = round(PATIENT_DT / CONTROL_DT)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self._obs_high = np.array(
            [2 * np.pi] * n + [MAX_SPEED] * n + [OBS_TORQUE] * n + [2 * np.pi] * n + [MAX_SPEED] * n
        )
        self.observation_space = spaces.Box(-self._obs_high, self._obs_high, dtype=np.float64)
        self._patient: Patient | None = None
        self._ended = False
        self._k = 0
        self._tau_h = np.zeros(n)
        self._tau_v = np.zeros(n)

    def _reference(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        q, dq, ddq = self.exercise.reference(t)
        return q, dq, ddq

    def _obs(self) -> NDArray[np.float64]:
        q_ref, dq_ref, _ = self._reference(self._k * CONTROL_DT)
        arm = self.arm
        obs = np.concatenate([arm.q_exo(), arm.dq_exo(), arm.exo_interaction_torque(), q_ref, dq_ref])
        return np.clip(obs, -self._obs_high, self._obs_high)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Start a new episode (see the class docstring)."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0):
            raise BlockError(f"seed: must be an int >= 0 or None, got {seed!r}")
        super().reset(seed=None if seed is None else int(seed))
        self._ended = False
        self.arm.reset()
        self.arm.set_pose(self.exercise.target_array[0])
        self._patient = Patient(self._params, self._strategy, dt=PATIENT_DT, rng=self.np_random, arm=self._patient_arm)
        self._k = 0
        self._tau_h = np.zeros(self.n_joints)
        self._tau_v = np.zeros(self.n_joints)
        return self._obs(), self._info(0.0)

    def _check_action(self, action: object) -> NDArray[np.float64]:
        """``action`` as float64 normalized torques, shape (2,); :class:`BlockError` unless in the action space."""
        try:
            a = np.asarray(action)
        except (TypeError, ValueError):
            raise BlockError(
                f"action: expected a numeric array of shape {self.action_space.shape}, got {action!r}"
            ) from None
        if a.dtype.kind not in "iuf":
            raise BlockError(
                f"action: expected a numeric array of shape {self.action_space.shape}, got dtype {a.dtype} ({action!r})"
            )
        if a.shape != self.action_space.shape:
            raise BlockError(f"action: expected shape {self.action_space.shape}, got shape {a.shape}")
        a = a.astype(np.float64)
        if not np.isfinite(a).all():
            raise BlockError(f"action: must be finite, got {a.tolist()}")
        if np.any(np.abs(a) > 1.0):
            raise BlockError(f"action: must be inside the action space [-1, 1], got {a.tolist()}")
        return a

    def _info(self, err: float) -> dict[str, Any]:
        assert self._patient is not None
        return {
            "tau_human": self._tau_h.copy(),
            "tau_voluntary": self._tau_v.copy(),
            "q_human": self.arm.q(),
            "tracking_error": float(err),
            "fatigue": float(self._patient.fatigued_fraction),
            "time": self._k * CONTROL_DT,
        }

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float64], SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply the normalized exo torques for one 5 ms control period."""
        if self._patient is None:
            raise gym.error.ResetNeeded("step: call reset() before step()")
        if self._ended:
            raise gym.error.ResetNeeded("step: the episode has ended (terminated or truncated); call reset() first")
        tau_exo = self._check_action(action) * self._limit
        t = self._k * CONTROL_DT
        q_ref, dq_ref, ddq_ref = self._reference(t)
        arm = self.arm
        if self._k % self._patient_every == 0:
            pt = self._patient.torque(t, arm.q(), arm.dq(), q_ref, dq_ref, ddq_ref)
            self._tau_h, self._tau_v = pt.total, pt.voluntary
        arm.set_torques(self._tau_h, tau_exo)
        arm.step(int(physics_steps(1, self.model.opt.timestep, start=self._k)[0]))
        self._k += 1
        diverged = arm.divergence(MAX_SPEED) is not None
        q_exo = arm.q_exo() if not diverged else np.zeros(self.n_joints)
        at_stop = bool(((q_exo <= self._range[:, 0]) | (q_exo >= self._range[:, 1])).any())
        terminated = diverged or at_stop
        truncated = self._k * CONTROL_DT >= self.episode_duration - 1e-9
        self._ended = terminated or truncated
        if diverged:
            obs = np.zeros(5 * self.n_joints)
            reward = -10.0
            err = 0.0
        else:
            obs = self._obs()
            q_now, _, _ = self._reference(self._k * CONTROL_DT)
            e = arm.q() - q_now
            err = float(np.sqrt(e @ e))
            ti = arm.interaction_torque()
            reward = -float(e @ e) - 1e-4 * float(tau_exo @ tau_exo) - 1e-3 * float(ti @ ti)
        return obs, reward, terminated, truncated, self._info(err)
