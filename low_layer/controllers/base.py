"""The controller interface: what a controller sees, what it knows, and its one call.

A controller is built from its frozen parameters (one ``*Params`` dataclass per controller), the
:class:`Plant` (what the exo's maker and the clinic know: the exo's own rigid-body model and
frictions, its motor limits, the arm estimated from the patient's height and mass by Winter's
tables, and the cuffs' nominal stiffness) and an optional :class:`ControllerState` carried over from
the previous block. It is then called once per control period::

    tau = controller.torque(obs)        # obs: Observation, tau: ndarray (2,), N m, unsaturated

:class:`Observation` holds only what a real exoskeleton measures: its joint encoders (and their
differentiated velocities), the torque the cuffs apply to its joints (joint torque sensors or cuff
load cells), and the exercise reference it is playing. It never holds the patient's parameters,
muscle torques or fatigue. Saturation, rate limiting and safety stops are applied afterwards by
:class:`~low_layer.controllers.safety.Supervisor`, the same for every controller.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import ClassVar, Final, NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from low_layer.errors import LowLayerError, is_number

from ..anthropometry import anthropometry
from ..arm import ArmExo
from ..layout import Layout
from ..memo import BoundedMemo
from ..patient.joints import JOINT_KINDS
from ..rigid import RigidModel, rigid_dynamics
from ..serial_chain import chain_inverse_dynamics, chain_rows, largest_gravity
from .design import CoupledJoint

__all__ = [
    "Controller",
    "ControllerError",
    "ControllerParams",
    "ControllerState",
    "Observation",
    "Pair",
    "Plant",
    "OBSERVATION_ROWS",
    "STATE",
    "check_param",
    "check_per_joint",
    "observation_array",
    "spread",
]


Pair = tuple[float, ...]

#: A controller's state: the assistance level; per joint one value of its own (the adaptive
#: controller's support level, the tracking controller's error integral).
STATE: Final = Layout("controller state", scalars=("assistance",), joints=("memory",))
_ASSIST = STATE.index("assistance")
_MEMORY = STATE.index("memory")


class ControllerError(LowLayerError):
    """Bad controller name, parameters or state; the message names the field."""


def check_param(name: str, value: float, lo: float, hi: float = math.inf) -> None:
    """Raise :class:`ControllerError` unless ``lo <= value <= hi`` and finite (``hi`` may be inf)."""
    ok = is_number(value) and not math.isnan(value) and lo <= value <= hi
    if not ok or (math.isinf(value) and not math.isinf(hi)):
        raise ControllerError(f"{name}: must be a number in [{lo}, {hi}], got {value!r}")


def _length(values: object) -> int | None:
    """``len(values)`` of a sequence (tuple, list, array) of values; None for what is not one: a lone
    number, a str, a set (unordered), a 0-d array.
    """  # noqa: D205
    if isinstance(values, (str, bytes)) or not isinstance(values, (Sequence, np.ndarray)):
        return None
    try:
        return len(values)
    except TypeError:  # a 0-d array
        return None


def check_per_joint(name: str, values: tuple[float, ...], lo: float, hi: float = math.inf) -> None:
    """Raise :class:`ControllerError` unless ``values`` is a non-empty sequence (a ``(shoulder, elbow)``
    pair or one per joint) of numbers each passing :func:`check_param` (``name[j]`` names a bad one).
    """  # noqa: D205
    n = _length(values)
    if n is None or n < 1:
        raise ControllerError(f"{name}: expected a (shoulder, elbow) pair or one number per joint, got {values!r}")
    for j in range(n):
        check_param(f"{name}[{j}]", values[j], lo, hi)


class Observation(NamedTuple):
    """What the exoskeleton measures at one control step (joint order shoulder, elbow).

    Attributes
    ----------
    t : float
        Time since the block started, s.
    q, dq : tuple of float, length 2
        Exo joint angles (rad) and velocities (rad/s).
    tau_int : tuple of float, length 2
        Torque the cuffs apply to the exo joints, N m (positive = flexing the exo).
    q_ref, dq_ref, ddq_ref : tuple of float, length 2
        Exercise reference (rad, rad/s, rad/s^2).

    Notes
    -----
    The Python API's plain float pairs; the compiled kernels read the same fields (after ``t``) as
    the rows of one array, shape (len(:data:`OBSERVATION_ROWS`), n_joints) (:func:`observation_array`).
    """

    t: float
    q: Pair
    dq: Pair
    tau_int: Pair
    q_ref: Pair
    dq_ref: Pair
    ddq_ref: Pair


#: Rows of the observation array a compiled controller kernel reads, shape (6, n_joints): the fields
#: of :class:`Observation` after the time.
OBSERVATION_ROWS: Final = Observation._fields[1:]
_Q, _DQ, _TAU_INT, _QR, _DQR, _DDQR = range(len(OBSERVATION_ROWS))


def observation_array(obs: Observation) -> NDArray[np.float64]:
    """``obs`` as the array a kernel reads, shape (len(OBSERVATION_ROWS), n_joints)."""
    return np.array(obs[1:], dtype=np.float64)


@dataclass(frozen=True)
class ControllerParams:
    """Base of every controller's frozen parameters."""


@dataclass(frozen=True)
class ControllerState:
    """What a controller carries from one block to the next.

    Attributes
    ----------
    name : str
        Controller that produced the state.
    assistance : float
        Assistance level in [0, 1] (adaptive controllers), else the controller's nominal level.
    levels : tuple of float, length n_joints, optional
        Per-joint assistance levels in [0, 1] (default: ``assistance`` at both joints of the planar
        arm; a controller of another joint count then starts every joint at ``assistance``).
    """

    name: str = "transparent"
    assistance: float = 0.0
    levels: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not (is_number(self.assistance) and 0.0 <= self.assistance <= 1.0):
            raise ControllerError(f"assistance: must be in [0, 1], got {self.assistance!r}")
        if self.levels is not None and _length(self.levels) is None:
            raise ControllerError(f"levels: expected one value in [0, 1] per joint, got {self.levels!r}")
        levels = (self.assistance, self.assistance) if self.levels is None else tuple(self.levels)
        if len(levels) < 1 or not all(is_number(x) and 0.0 <= x <= 1.0 for x in levels):
            raise ControllerError(f"levels: expected one value in [0, 1] per joint, got {self.levels!r}")
        object.__setattr__(self, "levels", tuple(float(x) for x in levels))


def spread(
    values: tuple[float, ...], groups: tuple[int, ...], name: str = "values", joints: tuple[str, ...] = ()
) -> tuple[float, ...]:
    """One value per joint: ``values`` itself if it has one per joint, else a ``(shoulder, elbow)`` pair
    spread over the joints by their groups (0 shoulder, 1 elbow; :mod:`low_layer.patient.joints`).

    ``name`` is the parameter ``values`` came from and ``joints`` the joints' names, for the message.

    Raises
    ------
    ControllerError
        Naming ``name``, for another length or what is not a sequence.
    """  # noqa: D205
    n = len(groups)
    size = _length(values)
    if size == n:
        return tuple(float(x) for x in values)
    if size != 2:
        which = f": {', '.join(joints)}" if len(joints) == n else ""
        got = f"{size} ({values!r})" if size is not None else repr(values)
        raise ControllerError(
            f"{name}: expected {n} values (one per joint{which}) or a (shoulder, elbow) pair, got {got}"
        )
    return tuple(float(values[g]) for g in groups)


#: Reference pose for the linearized designs (upper arm 45 deg forward, elbow 90 deg).
DESIGN_POSE: Final = (0.785, 1.571)


@dataclass(frozen=True)
class Plant:
    """What a controller may know about the hardware and the patient.

    Attributes
    ----------
    exo : RigidModel or None
        The planar exo's own links, armature and frictions (identified by its maker); None on an arm
        of another shape (its :class:`exo_chain <low_layer.controllers.base.Plant>` holds them).
    arm : RigidModel or None
        The planar human arm estimated from the patient's height and mass (Winter's tables); None on
        an arm of another shape (:class:`arm_chain <low_layer.controllers.base.Plant>`).
    torque_limit : tuple of float, length n
        Motor torque limits, N m.
    joint_range : tuple of (float, float), length n
        Exo joint ranges, rad.
    cuff_stiffness, cuff_damping : tuple of float, length n
        Nominal rotational cuff stiffness (N m/rad) and damping (N m s/rad) about each joint.
    dt : float
        Control period, s.
    exo_chain, arm_chain : ndarray, shape (n, len(CHAIN_FIELDS))
        The exo's links and the estimated human arm as chains (:func:`~low_layer.serial_chain.chain_rows`),
        for the compiled dynamics of an arm of any shape.
    exo_damping, exo_frictionloss : tuple of float, length n
        The exo joints' viscous (N m s/rad) and Coulomb (N m) friction.
    joint_groups : tuple of int, length n
        Each joint's group, 0 shoulder, 1 elbow (:mod:`low_layer.patient.joints`): per-joint
        parameters given as ``(shoulder, elbow)`` pairs spread by it.
    design_pose : tuple of float, length n
        The pose of the linearized designs, rad.
    joint_names : tuple of str, length n
    gravity : tuple of float, length 3
        m/s^2.
    gravity_max : tuple of float, length n
        The estimated arm's largest gravity torque per joint over the exo's range, N m
        (:func:`~low_layer.serial_chain.largest_gravity`; empty for the planar plant, whose controllers
        use its closed form).
    """

    exo: RigidModel | None
    arm: RigidModel | None
    torque_limit: tuple[float, ...]
    joint_range: tuple[tuple[float, float], ...]
    cuff_stiffness: tuple[float, ...]
    cuff_damping: tuple[float, ...]
    dt: float
    exo_chain: NDArray[np.float64] = field(repr=False, compare=False, default_factory=lambda: np.zeros((0, 0)))
    arm_chain: NDArray[np.float64] = field(repr=False, compare=False, default_factory=lambda: np.zeros((0, 0)))
    exo_damping: tuple[float, ...] = ()
    exo_frictionloss: tuple[float, ...] = ()
    joint_groups: tuple[int, ...] = (0, 1)
    design_pose: tuple[float, ...] = DESIGN_POSE
    joint_names: tuple[str, ...] = ("shoulder", "elbow")
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    gravity_max: tuple[float, ...] = ()

    @property
    def closed_form(self) -> bool:
        """Whether this is the planar two-link plant of the closed forms (:mod:`low_layer.rigid`)."""
        return self.exo is not None and self.arm is not None

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.torque_limit)

    def per_joint(self, pair: tuple[float, ...], name: str = "values") -> tuple[float, ...]:
        """:func:`spread` of ``pair`` over this plant's joints (:class:`joint_groups <.Plant>`); ``name``: the
        parameter it came from, for the message (e.g. ``"ResistiveParams.damping"``).
        """  # noqa: D205
        return spread(pair, self.joint_groups, name, self.joint_names)

    @classmethod
    def from_arm(cls, arm: ArmExo, *, height: float, mass: float, dt: float) -> Plant:
        """Identify the plant from a compiled model (exo links, cuffs) and the patient's height and mass."""
        m = arm.model
        spec = arm.spec
        n = spec.n_joints
        if spec.closed_form:
            exo: RigidModel | None = RigidModel.exo_from_model(m)
            est: RigidModel | None = RigidModel.from_anthropometry(anthropometry(height, mass))
        else:
            exo = est = None
        # the model is built for this body: its human segments are Winter's for it, the estimate
        exo_chain, arm_chain = chain_rows(m, spec.exo_joints), chain_rows(m, spec.human_joints)
        exo_chain.setflags(write=False)
        arm_chain.setflags(write=False)
        dofs = [int(m.joint(j).dofadr[0]) for j in spec.exo_joints]
        groups = tuple(JOINT_KINDS[k].group for k in spec.joint_kinds)
        pose = tuple(float(x) for x in spec.design_pose)
        # cuff rotational stiffness/damping about each human joint: sum_t k_t (dL_t/dq_j)^2 at the design pose
        ix = arm.index
        hq, eq, ten = list(ix.human_qpos), list(ix.exo_qpos), list(ix.cuff_tendons)
        d = mujoco.MjData(m)
        d.qpos[hq] = pose
        d.qpos[eq] = pose
        mujoco.mj_forward(m, d)
        base = d.ten_length[ten].copy()
        eps = 1e-6
        jac = np.zeros((len(ten), n))
        for j in range(n):  # dL/dq_j of each cuff spring by finite differences
            d.qpos[hq[j]] += eps
            mujoco.mj_forward(m, d)
            jac[:, j] = (d.ten_length[ten] - base) / eps
            d.qpos[hq[j]] -= eps
        k = m.tendon_stiffness[ten]
        b = m.tendon_damping[ten]
        ks = tuple(float(x) for x in (k[:, None] * jac**2).sum(axis=0))
        bs = tuple(float(x) for x in (b[:, None] * jac**2).sum(axis=0))
        lim = tuple(float(x) for x in arm.exo_torque_limit)
        rng = tuple((float(lo), float(hi)) for lo, hi in arm.exo_range)
        g = tuple(float(x) for x in m.opt.gravity)
        gmax = () if spec.closed_form else largest_gravity(arm_chain, rng, g, pose)
        return cls(
            exo, est, lim, rng, ks, bs, float(dt), exo_chain, arm_chain,
            tuple(float(m.dof_damping[i]) for i in dofs), tuple(float(m.dof_frictionloss[i]) for i in dofs),
            groups, pose, tuple(spec.human_joints), (g[0], g[1], g[2]), gmax,
        )  # fmt: skip

    @functools.cached_property
    def _inertia_diagonals(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Diagonals of the exo's, the arm's and their sum's mass matrices at the design pose, kg m^2 (read-only).

        Computed once per plant (every block's controllers check their designs on it).
        """
        if self.exo is not None and self.arm is not None:  # the planar closed form, as it always was
            me, _ = rigid_dynamics(self.exo, DESIGN_POSE, (0.0, 0.0))
            mh, _ = rigid_dynamics(self.arm, DESIGN_POSE, (0.0, 0.0))
            mt, _ = rigid_dynamics(self.exo + self.arm, DESIGN_POSE, (0.0, 0.0))
            out = np.diag(me).copy(), np.diag(mh).copy(), np.diag(mt).copy()
        else:
            n, pose, zero = self.n_joints, np.asarray(self.design_pose), np.zeros(3)

            def diagonal(rows: NDArray[np.float64]) -> NDArray[np.float64]:
                return np.array(
                    [chain_inverse_dynamics(rows, pose, np.zeros(n), np.eye(n)[j], zero)[j] for j in range(n)]
                )

            me, mh = diagonal(self.exo_chain), diagonal(self.arm_chain)
            out = me, mh, me + mh
        for a in out:
            a.setflags(write=False)
        return out

    @functools.cached_property
    def designs(self) -> BoundedMemo[dict[str, object]]:
        """The controller designs made on this plant, by controller class and parameters (:class:`Controller`).

        A design depends on the plant and the parameters only; every block builds its controllers
        anew (their state is the block's), so each design is made and checked once per plant.
        """
        return BoundedMemo()

    @functools.cached_property
    def _coupled(self) -> tuple[CoupledJoint, ...]:
        me, mh, _ = self._inertia_diagonals
        damping = self.exo.damping if self.exo is not None else self.exo_damping
        return tuple(
            CoupledJoint(name, float(me[j]), float(mh[j]), self.cuff_stiffness[j], self.cuff_damping[j], damping[j])
            for j, name in enumerate(self.joint_names)
        )

    def coupled_joints(self) -> tuple[CoupledJoint, ...]:
        """Per-joint linearized exo-cuff-arm chains at the design pose (for stability checks; computed once)."""
        return self._coupled

    def total_inertia(self) -> NDArray[np.float64]:
        """Diagonal of the arm-plus-exo mass matrix at the design pose, kg m^2, shape (n,)."""
        return self._inertia_diagonals[2].copy()


class Controller(ABC):
    """Base class: parameters, plant, explicit state, and ``torque(obs)``.

    Attributes
    ----------
    params : ControllerParams
    plant : Plant
    assistance : float
        Current assistance level in [0, 1] (adaptive controllers update it in ``torque``).

    Parameters
    ----------
    params : ControllerParams
        The controller's own frozen parameters (its ``Params`` class).
    plant : Plant
    state : ControllerState, optional
        Carried over from the previous block; only ``assistance`` is used, by adaptive controllers.

    Raises
    ------
    ControllerError
        On parameters of the wrong type.
    UnstableDesignError
        If the closed loop designed from ``params`` is unstable (checked at construction).
    """

    name: ClassVar[str]
    Params: ClassVar[type[ControllerParams]]
    #: The controller's number in the compiled dispatch (:mod:`low_layer.controllers.kinds`).
    kind: ClassVar[int]
    #: The fields of the controller's constants (:mod:`low_layer.layout`), starting with
    #: :data:`~low_layer.controllers.compensation.COMPENSATION` for a controller that compensates the exo.
    layout: ClassVar[Layout]
    #: Constants of the controller's compiled kernel: scalars and per joint (set by ``_check_design``
    #: through ``_set_constants``; not to be changed).
    constants: NDArray[np.float64]
    joint_constants: NDArray[np.float64]

    def __init__(self, params: ControllerParams | None, plant: Plant, state: ControllerState | None = None) -> None:
        if params is None:
            params = self.Params()
        if not isinstance(params, self.Params):
            raise ControllerError(f"params: {self.name} expects {self.Params.__name__}, got {type(params).__name__}")
        self.params = params
        self.plant = plant
        # the kernel's state (:data:`STATE`): assistance level; per joint the controller's own value
        n = len(plant.torque_limit)
        self._s, self._sj = STATE.pack({"assistance": 0.0, "memory": (0.0,) * n}, n)
        self._s[_ASSIST] = self._initial_assistance(state)
        self._design()

    def _design(self) -> None:
        """:meth:`_check_design`, or what it set on this plant with these parameters before (:attr:`Plant.designs`)."""

        def design() -> dict[str, object]:
            before = set(vars(self))
            self._check_design()
            made = {k: v for k, v in vars(self).items() if k not in before}
            for v in made.values():  # shared by every controller of this design: read-only
                if isinstance(v, np.ndarray):
                    v.setflags(write=False)
            return made

        made = self.plant.designs.get_or_make((type(self), self.params), design)
        vars(self).update(made)

    @property
    def assistance(self) -> float:
        """Current assistance level in [0, 1] (adaptive controllers update it in ``torque``)."""
        return float(self._s[_ASSIST])

    def arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The constants and the state, scalars and per joint each (the state is this controller's own: a
        compiled loop advances it in place).
        """  # noqa: D205
        return self.constants, self.joint_constants, self._s, self._sj

    def _set_constants(self, values: dict[str, object]) -> None:
        """Pack the kernel's constants from ``values`` by name (:attr:`layout`)."""
        self.constants, self.joint_constants = self.layout.pack(values, len(self.plant.torque_limit))

    def _command(self, kernel: Callable[..., None], obs: Observation) -> Pair:
        """``kernel`` run on :meth:`arrays` and ``obs``: the command, N m."""
        work = np.empty((2, self._sj.shape[0]))
        kernel(self.constants, self.joint_constants, self._s, self._sj, observation_array(obs), work)
        return tuple(work[0].tolist())

    def _initial_assistance(self, state: ControllerState | None) -> float:
        return 0.0

    @abstractmethod
    def _check_design(self) -> None:
        """Design gains and raise :class:`UnstableDesignError` on an unstable closed loop."""

    @abstractmethod
    def torque(self, obs: Observation) -> Pair:
        """Desired exo torque ``(shoulder, elbow)``, N m, before saturation and rate limiting.

        Each controller's module has the formula as a compiled kernel
        ``kernel(c, cj, s, sj, obs, work)`` that writes the command to ``work[0]``
        (:data:`low_layer.controllers.kinds.KERNEL_ARGS`); ``torque`` calls it on
        :meth:`~low_layer.controllers.base.Controller.arrays`.
        """

    @property
    def state(self) -> ControllerState:
        """Snapshot to seed the next block."""
        return ControllerState(self.name, self.assistance)
