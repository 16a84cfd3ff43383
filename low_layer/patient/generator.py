"""The patient torque generator: intention -> slacking effort -> paresis and fatigue -> + reflex, tone, noise.

One call of :meth:`Patient.torque` per control step, at a fixed ``dt``::

    e, de      = q_ref - q, dq_ref - dq
    u          = drive * effort * [Kp' e + Kd' de + feedforward(q_ref, dq_ref, ddq_ref)]   (intention, strategy)
    tau_vol    = strength * clip(u, +-(1 - MF) tau_max)                                    (paresis, fatigue)
    tau_reflex = -d G' [d dq(t - delay) - v_th]_+  - K (q - q_rest) - B dq                 (spasticity, tone)
    tau_noise  = noise_cv * |tau_vol| * z(t)                                               (signal-dependent noise)
    total      = tau_vol + tau_reflex + tau_noise

then the internal states advance by ``dt``: the fatigue compartments under target load
``min(|u| / tau_max + cocontraction, 1)``, the effort level under the error (continuous slacking
mode), the reflex delay line, and the noise processes. ``Kp' = impedance_scale Kp`` and
``G' = reflex_scale G`` come from the strategy.

Each effect's formula is written once, in its module, as a compiled (``numba.njit``) function of
one joint in plain floats (:func:`~.paresis.paretic`, :func:`~.paresis.target_load`,
:func:`~.spasticity.stretch_reflex`, :func:`~.spasticity.tone`, :func:`~.noise.noise_torque`,
:func:`~.slacking.continuous_update`, :func:`~.fatigue.step`, :func:`~.intention.intention_command`);
:func:`~.kernel.patient_step` composes them on the patient's float64 arrays, and both
:meth:`Patient.step` and the compiled block loop run it. A new effect is a module with its formula
and one line in :func:`~.kernel.patient_step` (its constants: a name in :data:`~.kernel.CONSTANTS` and an
entry in :class:`Patient.__init__ <low_layer.patient.generator.Patient>`).
"""

from __future__ import annotations

import math
from typing import Final, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from low_layer.errors import is_number

from ..serial_chain import CHAIN_FIELDS
from .fatigue import rest as fatigue_rest
from .intention import BELIEF_FIELDS, ArmBelief, IntentionUnit
from .joints import PLANAR_ARM, PatientArm, joint_kinds, per_joint
from .kernel import CONSTANTS, INPUTS, OUTPUTS, STATE, observe_repetition, patient_step
from .noise import NormalPairs, ou_coefficients
from .params import PATIENTS, PatientParams
from .slacking import continuous_alpha
from .spasticity import delay_history, delay_steps
from .state import PatientError, PatientState
from .strategies import STRATEGIES, Strategy

Pair = tuple[float, ...]

__all__ = ["MAX_DT", "Patient", "PatientError", "PatientState", "PatientTorque", "resolve_patient", "resolve_strategy"]

#: Largest step accepted: the reflex delay (30-50 ms) must span at least one step.
MAX_DT: Final = 0.05

_EFFORT, _TIME, _SLOT = STATE.indices("effort", "time", "slot")
_MA, _MF, _Z = STATE.indices("ma", "mf", "z")
_F, _R = CONSTANTS.indices("fatigue_F", "fatigue_R")


def patient_constants(
    p: PatientParams, s: Strategy, dt: float, arm: PatientArm
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The constants of :func:`~.kernel.patient_step` (:data:`~.kernel.CONSTANTS`, scalars and per joint), read-only.

    They depend on the patient, the strategy, the step and the arm only, and every block builds its
    patient anew: they are computed once per arm for each (``p``, ``s``, ``dt``) and shared
    (:attr:`~.joints.PatientArm.constants`).
    """
    return arm.constants.get_or_make((p, s, dt), lambda: _pack_constants(p, s, dt, arm))


def _pack_constants(
    p: PatientParams, s: Strategy, dt: float, arm: PatientArm
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`patient_constants` computed."""
    nj = arm.n_joints
    belief = ArmBelief.from_body(p.body_mass, p.body_height)
    u = IntentionUnit(p.kp, p.kd, belief, p.gravity_belief, p.inertia_belief, s.impedance_scale)
    noise_a, noise_b = ou_coefficients(dt, p.noise_time_constant)
    kinds = joint_kinds(arm.kinds)

    def each(pair: Pair | tuple[float, ...]) -> tuple[float, ...]:
        return per_joint(pair, kinds)

    kp: object
    kd: object
    if arm.chain is None:  # the planar arm: the closed form's gains, as they are
        kp, kd = u.kp, u.kd
        chain: object = np.zeros((nj, len(CHAIN_FIELDS)))
    else:
        kp = tuple(g * x for g, x in zip(arm.gain_scale, each(u.kp.tolist()), strict=True))
        kd = tuple(g * x for g, x in zip(arm.gain_scale, each(u.kd.tolist()), strict=True))
        chain = arm.chain
    belief_chain = {f"belief_{f}": tuple(np.asarray(chain)[:, i].tolist()) for i, f in enumerate(CHAIN_FIELDS)}
    constants = {
        **belief_chain,
        "general": float(arm.chain is not None),
        "gravity_x": arm.gravity[0],
        "gravity_y": arm.gravity[1],
        "gravity_z": arm.gravity[2],
        **dict(zip(BELIEF_FIELDS, u.belief.tolist(), strict=True)),
        "cocontraction": s.cocontraction,
        "noise_cv": p.noise_cv,
        "noise_floor": p.noise_floor,
        "noise_a": noise_a,
        "noise_b": noise_b,
        "slacking_alpha": continuous_alpha(p.slacking_forgetting, dt, p.repetition_time),
        "error_saturation": p.slacking_error_saturation,
        "effort_floor": p.slacking_floor,
        "forgetting": p.slacking_forgetting,
        "adapt": float(s.slacking_adapts and p.slacking_mode == "continuous"),
        "per_repetition": float(p.slacking_mode == "per_repetition" and s.slacking_adapts),
        "dt": dt,
        "rest_multiplier": p.rest_multiplier,
        "rest_load": p.rest_load,
        "synergy_coupling": p.synergy_coupling,
        "synergy_threshold": p.synergy_threshold,
        "synergy_abduction": _index(arm.kinds, "shoulder_abduction"),
        "synergy_elbow": _index(arm.kinds, "elbow_flexion"),
        "drive_compensation": arm.drive_compensation if p.drive_compensation is None else p.drive_compensation,
        "kp": kp,
        "kd": kd,
        "drive": each(s.drive),
        "tau_max": each(p.tau_max),
        "strength": each(p.strength),
        "reflex_gain": each(tuple(g * s.reflex_scale for g in p.reflex_gain)),
        "reflex_threshold": each(p.reflex_threshold),
        "reflex_angle": each(p.reflex_angle_threshold),
        "stretch_direction": tuple(k.stretch_direction for k in kinds),
        "tone_stiffness": each(p.tone_stiffness),
        "tone_damping": each(p.tone_damping),
        "rest_angle": tuple(k.rest_angle for k in kinds),
        "fatigue_F": each(p.fatigue_F),
        "fatigue_R": each(p.fatigue_R),
    }
    c, cj = CONSTANTS.pack(constants, nj)
    c.setflags(write=False)
    cj.setflags(write=False)
    return c, cj


class PatientTorque(NamedTuple):
    """Joint torques from the patient at one step, each shape (2,) ``(shoulder, elbow)``, N m.

    Attributes
    ----------
    voluntary : ndarray, shape (2,)
        Voluntary torque after paresis and fatigue (noise excluded).
    reflex : ndarray, shape (2,)
        Involuntary torque: delayed stretch reflex plus hypertonic tone (spring-damper).
    noise : ndarray, shape (2,)
        Signal-dependent motor noise.
    total : ndarray, shape (2,)
        ``voluntary + reflex + noise``: what to apply at the human joints.
    """

    voluntary: NDArray[np.float64]
    reflex: NDArray[np.float64]
    noise: NDArray[np.float64]
    total: NDArray[np.float64]


def _floats(x: ArrayLike) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(x, dtype=np.float64).reshape(-1).tolist())


def _index(kinds: tuple[str, ...], kind: str) -> float:
    """Position of a joint kind in an arm's joints, -1 if the arm has none (a float: a kernel constant)."""
    return float(kinds.index(kind)) if kind in kinds else -1.0


def resolve_patient(
    value: object, *, argument: str = "patient", error: type[ValueError] = PatientError
) -> PatientParams:
    """A :class:`~.PatientParams` from itself or a preset name of :data:`~.PATIENTS`.

    Raises ``error`` (a ``ValueError`` subclass) naming ``argument`` on an unknown name or a wrong type.
    """
    if isinstance(value, str):
        if value not in PATIENTS:
            raise error(f"{argument}: unknown patient {value!r}; known: {sorted(PATIENTS)}")
        value = PATIENTS[value]
    if not isinstance(value, PatientParams):
        raise error(f"{argument}: expected PatientParams or a preset name, got {type(value).__name__}")
    return value


def resolve_strategy(value: object, *, argument: str = "strategy", error: type[ValueError] = PatientError) -> Strategy:
    """A :class:`~.Strategy` from itself or a name of :data:`~.strategies.STRATEGIES`.

    Errors as :func:`resolve_patient`.
    """
    if isinstance(value, str):
        if value not in STRATEGIES:
            raise error(f"{argument}: unknown strategy {value!r}; known: {sorted(STRATEGIES)}")
        value = STRATEGIES[value]
    if not isinstance(value, Strategy):
        raise error(f"{argument}: expected Strategy or a name, got {type(value).__name__}")
    return value


class Patient:
    """The simulated stroke patient, stepped at a fixed ``dt``.

    Parameters
    ----------
    params : PatientParams or str
        The patient, or a preset name from :data:`~low_layer.patient.params.PATIENTS`.
    strategy : Strategy or str
        How they engage this block, or a name from :data:`~low_layer.patient.strategies.STRATEGIES`.
    dt : float
        Step between ``torque`` calls, s, in (0, 0.05].
    rng : numpy.random.Generator
        Source of the motor noise (the same generator state gives the same torques, bit for bit).
    state : PatientState, optional
        State carried over from a previous block (default: fresh, full effort).
    arm : PatientArm, optional
        The arm moved (:class:`~low_layer.patient.joints.PatientArm`; default the planar arm):
        each joint takes its group's ``(shoulder, elbow)`` parameters, and the believed arm is its chain.

    Notes
    -----
    ``torque`` is the hot path (a few microseconds; ``benchmarks/bench_patient.py``). The slacking law
    runs inside it unless ``params.slacking_mode == "per_repetition"``, in which case the runner calls
    :meth:`observe_assistance` after each repetition (it is a no-op in continuous mode, so a runner may
    always call it).
    """

    def __init__(
        self,
        params: PatientParams | str,
        strategy: Strategy | str,
        *,
        dt: float,
        rng: np.random.Generator,
        state: PatientState | None = None,
        arm: PatientArm = PLANAR_ARM,
    ) -> None:
        params = resolve_patient(params, argument="params")
        strategy = resolve_strategy(strategy)
        if not (is_number(dt) and math.isfinite(dt) and 0 < dt <= MAX_DT):
            raise PatientError(f"dt: must be in (0, {MAX_DT}] s, got {dt!r}")
        if not isinstance(rng, np.random.Generator):
            raise PatientError(f"rng: expected numpy.random.Generator, got {type(rng).__name__}")
        if not isinstance(arm, PatientArm):
            raise PatientError(f"arm: expected PatientArm, got {type(arm).__name__}")
        nj = arm.n_joints
        if state is None:
            state = PatientState.fresh(nj)
        if not isinstance(state, PatientState):
            raise PatientError(f"state: expected PatientState, got {type(state).__name__}")
        if state.n_joints != nj:
            joints = ", ".join(arm.kinds)
            raise PatientError(f"state: a patient of {state.n_joints} joints, this arm has {nj} ({joints})")
        p, s = params, strategy
        self.params: Final = p
        self.strategy: Final = s
        self.dt: Final = float(dt)
        self.arm: Final = arm
        self._c, self._cj = patient_constants(p, s, self.dt, arm)
        fat = state.fatigue
        carried = {"effort": state.effort, "time": state.time, "slot": 0.0, "z": state.noise_state}
        self._x, self._xj = STATE.pack({**carried, "ma": fat[:, 0], "mf": fat[:, 2]}, nj)
        n = delay_steps(p.reflex_delay, self.dt)
        history = np.asarray(state.reflex_history, dtype=np.float64)
        self._line = history.copy() if history.shape[0] == n else np.zeros((n, nj))
        self._sensed = np.empty((len(INPUTS), nj))
        self._out = np.empty((len(OUTPUTS), nj))
        self._xi = NormalPairs(rng, nj)

    # -- hot path ---------------------------------------------------------------------------

    def step(self, q: Pair, dq: Pair, q_ref: Pair, dq_ref: Pair, ddq_ref: Pair) -> tuple[Pair, Pair, Pair]:
        """Patient joint torques now as float pairs, then advance every internal state by ``dt``.

        :func:`~low_layer.patient.kernel.patient_step` on this patient's arrays, with the next pair
        of normal draws.

        Parameters
        ----------
        q, dq : tuple of float, length n_joints
            Human joint angles (rad) and velocities (rad/s) (planar arm: ``(shoulder, elbow)``).
        q_ref, dq_ref, ddq_ref : tuple of float, length n_joints
            Exercise reference now.

        Returns
        -------
        voluntary, reflex, noise : tuple of float, length n_joints
            N m, as in :class:`PatientTorque` (the total is their sum).
        """
        sensed, out = self._sensed, self._out
        sensed[:] = (q, dq, q_ref, dq_ref, ddq_ref)
        patient_step(self._c, self._cj, self._x, self._xj, self._line, self._xi.next_row(), sensed, out)
        vol, ref, noise = out.tolist()
        return tuple(vol), tuple(ref), tuple(noise)

    def arrays(self) -> tuple[NDArray[np.float64], ...]:
        """Constants ``(c, cj)``, state ``(x, xj)`` and reflex delay line, the arrays of :func:`~.kernel.patient_step`.

        The state and the line are this patient's own (a compiled loop advances them in place);
        the constants are not to be changed (layouts: :data:`~.kernel.CONSTANTS`, :data:`~.kernel.STATE`).
        """
        return self._c, self._cj, self._x, self._xj, self._line

    def draws(self, n: int) -> NDArray[np.float64]:
        """The next ``n`` pairs of normal draws of the motor noise, shape (n, 2), as :meth:`step` would take them."""
        return self._xi.take(n)

    def torque(
        self, t: float, q: ArrayLike, dq: ArrayLike, q_ref: ArrayLike, dq_ref: ArrayLike, ddq_ref: ArrayLike
    ) -> PatientTorque:
        """Patient joint torques now, then advance every internal state by ``dt``.

        Parameters
        ----------
        t : float
            Simulated time of this step, s (bookkeeping only: the patient advances by ``dt``).
        q, dq : array_like, shape (2,)
            Human joint angles (rad) and velocities (rad/s), ``(shoulder, elbow)``.
        q_ref, dq_ref, ddq_ref : array_like, shape (2,)
            Exercise reference at ``t`` (see
            :class:`low_layer.exercise.Exercise.reference <low_layer.exercise.Exercise>`).

        Returns
        -------
        PatientTorque
            ``voluntary``, ``reflex``, ``noise``, ``total``, each shape (2,), N m.
        """
        vol, ref, noise = (
            np.array(x) for x in self.step(_floats(q), _floats(dq), _floats(q_ref), _floats(dq_ref), _floats(ddq_ref))
        )
        return PatientTorque(vol, ref, noise, vol + ref + noise)

    # -- slower API -------------------------------------------------------------------------

    def observe_assistance(self, error: float) -> float:
        """Per-repetition slacking update with the repetition's RMS tracking error (rad).

        Only in ``slacking_mode == "per_repetition"`` (and for a strategy whose effort adapts);
        otherwise a no-op, because ``torque`` already adapts the effort continuously.

        Returns
        -------
        float
            The effort level after the update.
        """
        if not (is_number(error) and math.isfinite(error) and error >= 0):
            raise PatientError(f"error: RMS tracking error must be a finite number >= 0 rad, got {error!r}")
        return float(observe_repetition(self._c, self._x, float(error)))

    def rest(self, duration: float) -> None:
        """A pause of ``duration`` s with the arm supported: fatigue recovers (3CC-r, closed form),
        the reflex delay line and noise settle; the effort level is kept.
        """  # noqa: D205
        if not (is_number(duration) and math.isfinite(duration) and duration >= 0):
            raise PatientError(f"duration: must be a finite number >= 0 s, got {duration!r}")
        p, x, xj, cj = self.params, self._x, self._xj, self._cj
        after = fatigue_rest(self.fatigue, cj[:, _F].copy(), cj[:, _R].copy(), p.rest_multiplier, float(duration))
        xj[:, _MA], xj[:, _MF] = after[:, 0], after[:, 2]
        self._line[:] = 0.0
        x[_SLOT] = 0.0  # the delay line's next slot
        xj[:, _Z] = 0.0  # the noise processes
        x[_TIME] += float(duration)

    @property
    def effort(self) -> float:
        """Current slacking effort level in [0, 1]."""
        return float(self._x[_EFFORT])

    @property
    def fatigue(self) -> NDArray[np.float64]:
        """Current ``[MA, MR, MF]`` per joint, shape (n_joints, 3) (a fresh array; cheaper than ``state``)."""
        ma, mf = self._xj[:, _MA], self._xj[:, _MF]
        return np.stack([ma, 1.0 - ma - mf, mf], axis=-1)

    @property
    def active_fatigued(self) -> tuple[float, float, float, float]:
        """Current ``(MA, MF)`` of the shoulder, then of the elbow, as floats (cheaper than :attr:`fatigue`)."""
        (ma0, mf0), (ma1, mf1) = self._xj[:, [_MA, _MF]].tolist()
        return ma0, mf0, ma1, mf1

    @property
    def fatigued_fraction(self) -> float:
        """Current mean fatigued fraction over the joints."""
        return float(self._xj[:, _MF].sum()) / self._xj.shape[0]

    @property
    def time(self) -> float:
        """Simulated time lived through, s."""
        return float(self._x[_TIME])

    @property
    def state(self) -> PatientState:
        """Snapshot of everything that carries over to the next block."""
        return PatientState(
            fatigue=self.fatigue,
            effort=self.effort,
            reflex_history=delay_history(self._line, int(self._x[_SLOT])),
            noise_state=self._xj[:, _Z].copy(),
            time=self.time,
        )
