"""The compiled model a block runs on: MuJoCo model and the plant its controllers know, per body and arm (cached)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Final

import mujoco
import numpy as np

from .anthropometry import DEFAULT_HEIGHT, DEFAULT_MASS, ModelParameterError
from .arm import ArmExo
from .controllers import Plant
from .errors import is_number
from .model import _ARMS, ARMS, BUILT_IN_ARMS, DEFAULT_ARM, INTEGRATORS, ArmSpec, arm_spec, build_model
from .patient.joints import PLANAR_ARM, PatientArm, joint_kinds
from .rates import CONTROL_DT
from .serial_chain import chain_rows

__all__ = ["BlockPhysics", "block_physics", "register_arm", "unregister_arm"]


@dataclass(frozen=True)
class BlockPhysics:
    """A compiled model for a body and the plant its controllers know (shared, never mutated).

    Attributes
    ----------
    model : mujoco.MjModel
    plant : Plant
    spec : ArmSpec
        The arm the model is of (:data:`~low_layer.model.ARMS`).
    patient_arm : PatientArm
        The arm as the patient model moves it (:class:`~low_layer.patient.joints.PatientArm`).
    """

    model: mujoco.MjModel
    plant: Plant
    spec: ArmSpec = ARMS[DEFAULT_ARM]
    patient_arm: PatientArm = PLANAR_ARM

    def arm(self) -> ArmExo:
        """An arm of this model at its home keyframe, for one block: its ``MjData`` spare (:meth:`recycle`) or new.

        Building an ``MjData`` and looking the arm's addresses up cost more than resetting a spare data
        (about 0.5 ms against a few microseconds on ``arm4``); a reset data is a new one's equal, so a
        block's result does not depend on which it got.
        """
        try:
            data = self._spare.pop()
        except IndexError:  # none spare (or another thread took the last)
            data = None
        return self._template.twin(data)

    def recycle(self, arm: ArmExo) -> None:
        """Keep ``arm``'s ``MjData`` for a later :meth:`arm` (``arm`` is not to be used after this)."""
        if arm.model is self.model and arm.data is not self._template.data and len(self._spare) < SPARE_DATA:
            self._spare.append(arm.data)

    @cached_property
    def _template(self) -> ArmExo:
        """The arm whose addresses and ranges :meth:`arm` shares."""
        return ArmExo(self.model, self.spec)

    @cached_property
    def _spare(self) -> list[mujoco.MjData]:
        """Data of finished blocks, reset before reuse."""
        return []


#: Spare ``MjData`` a :class:`BlockPhysics` keeps at most (one per block of a batch run at once).
SPARE_DATA: Final = 64


def block_physics(
    height: float,
    mass: float,
    timestep: float | None = None,
    integrator: str | None = None,
    arm: str = DEFAULT_ARM,
) -> BlockPhysics:
    """Compiled model and identified plant for a body, physics options and arm (cached).

    Parameters
    ----------
    height, mass : float
        Body height (m) and mass (kg).
    timestep, integrator : optional
        Physics options of :func:`~low_layer.model.build_model` (default: the MJCF's).
    arm : str
        A name in :data:`~low_layer.model.ARMS` (default the planar arm).

    Raises
    ------
    ModelParameterError
        On a bad body, physics option or arm name.
    """
    arm_spec(arm)  # the arguments are checked before the cache hashes them
    for name, value in (("height", height), ("mass", mass), ("timestep", timestep)):
        if value is not None and not is_number(value):
            raise ModelParameterError(f"{name}: must be a number, got {value!r}")
    if integrator is not None and not isinstance(integrator, str):
        raise ModelParameterError(f"integrator: unknown integrator {integrator!r}; known: {list(INTEGRATORS)}")
    return _physics(height, mass, timestep, integrator, arm)


@lru_cache(maxsize=32)
def _physics(height: float, mass: float, timestep: float | None, integrator: str | None, arm: str) -> BlockPhysics:
    """:func:`block_physics` of checked arguments, cached."""
    spec = arm_spec(arm)
    model = build_model(height=height, mass=mass, timestep=timestep, integrator=integrator, arm=arm)
    plant = Plant.from_arm(ArmExo(model, spec), height=height, mass=mass, dt=CONTROL_DT)
    return BlockPhysics(model, plant, spec, PatientArm.of(model, spec, plant.arm_chain))


def register_arm(spec: ArmSpec, *, replace: bool = False) -> ArmSpec:
    """Make an arm-exoskeleton model of your own run by name, with the project's patient and controllers.

    The :class:`~low_layer.model.ArmSpec` is the joint map: the MJCF files, the human and the exo
    joints (hinges, proximal to distal, each a serial chain hanging from a body no joint moves; the
    exo's aligned with the human's, joint for joint), their motors, the cuff tendons that couple
    them, the bodies to log, each joint's anatomical kind (:data:`low_layer.patient.joints.JOINT_KINDS`:
    which of the patient's shoulder or elbow parameters it takes) and the pose the controller designs
    are checked at. The model needs a keyframe ``home``, and is compiled as written
    (``scaled_to_body`` is ignored: its human segments are the body it describes). After this,
    ``run_block(..., arm=spec.name, exercise=JointExercise(...))``, ``run_blocks`` and the Gymnasium
    env (given an exercise) take the name. Episodes and studies need a default exercise, an unassisted
    probe and a clinical rating, which only the built-in arms have: their configs refuse a
    registered arm saying so.

    Parameters
    ----------
    spec : ArmSpec
        ``closed_form`` must be False (the closed forms are the planar arm's).
    replace : bool
        Replace an arm of that name registered before (never a built-in one).

    Returns
    -------
    ArmSpec
        As registered (``scaled_to_body`` False).

    Raises
    ------
    ModelParameterError
        Naming the arm and what is wrong: a built-in or taken name, a model that does not compile,
        an element the map names that the model lacks, joints that are not serial chains of hinges,
        no ``home`` keyframe, joint kinds or a design pose of another length, a hinge without a range,
        a motor that is not a plain ``motor`` of gear 1 on the joint the map pairs it with or has no
        ``ctrlrange`` around 0, no cuff tendon or one without stiffness, no body to log.
    """
    if not isinstance(spec, ArmSpec):
        raise ModelParameterError(f"spec: expected an ArmSpec, got {type(spec).__name__}")
    name = spec.name
    if not isinstance(name, str) or not name.strip():
        raise ModelParameterError(f"spec.name: expected a non-empty name, got {name!r}")
    if name in BUILT_IN_ARMS:
        raise ModelParameterError(f"arm {name!r}: a built-in arm's name")
    if name in ARMS and not replace:
        raise ModelParameterError(f"arm {name!r}: already registered (replace=True to replace it)")
    if spec.closed_form:
        raise ModelParameterError(f"arm {name!r}: closed_form is the planar arm's; a registered arm uses its chains")
    spec = dataclasses.replace(spec, scaled_to_body=False)
    n = spec.n_joints
    for field_name in ("joint_kinds", "design_pose"):
        if len(getattr(spec, field_name)) != n:
            raise ModelParameterError(
                f"arm {name!r}: {field_name} has {len(getattr(spec, field_name))} entries, {n} joints"
            )
    for group in (("human_joints", "exo_joints"), ("human_actuators", "exo_actuators"), ("cuff_tendons",)):
        names = [x for field_name in group for x in getattr(spec, field_name)]
        twice = sorted({x for x in names if names.count(x) > 1})
        if twice:
            raise ModelParameterError(f"arm {name!r}: {' / '.join(group)} name {twice[0]!r} more than once")
    pose = np.asarray(spec.design_pose, dtype=np.float64)
    if not np.all(np.isfinite(pose)):
        raise ModelParameterError(f"arm {name!r}: design_pose {list(spec.design_pose)} is not finite")
    try:
        joint_kinds(spec.joint_kinds)
        model = mujoco.MjModel.from_xml_path(str(spec.scene_xml))
        if "home" not in {model.key(k).name for k in range(model.nkey)}:
            raise ValueError("the model has no keyframe 'home' (where a block starts by default)")
        arm = ArmExo(model, spec)
        _check_joint_map(model, spec)
        chain_rows(model, spec.human_joints)
        chain_rows(model, spec.exo_joints)
        lo, hi = arm.exo_range.T
        if not np.all((pose >= lo) & (pose <= hi)):
            ranges = ", ".join(f"[{a:.3g}, {b:.3g}]" for a, b in zip(lo, hi, strict=True))
            raise ValueError(f"design_pose {[float(x) for x in pose]} is outside the exo's ranges {ranges} rad")
        Plant.from_arm(arm, height=DEFAULT_HEIGHT, mass=DEFAULT_MASS, dt=CONTROL_DT)
    except (ValueError, KeyError) as exc:
        message = " ".join(str(exc).strip(chr(34)).split()).removeprefix(f"arm {name!r}: ")  # MuJoCo's: one line
        raise ModelParameterError(f"arm {name!r}: {message}") from None
    _ARMS[name] = spec
    _physics.cache_clear()
    return spec


def _check_joint_map(model: mujoco.MjModel, spec: ArmSpec) -> None:
    """Raise ``ValueError`` naming the element if the map's motors, joints, cuffs or bodies cannot run a block.

    Each motor must apply its control as the torque on its own joint (a ``motor`` on that hinge, gear 1,
    no dynamics or bias: the patient's and the controllers' torques are logged and limited as
    ``ctrl``) within a ``ctrlrange`` around 0; every joint needs a range (the safety supervisor and
    the design pose are checked against the exo's); the cuffs must be stiff; a block logs at least one body.
    """
    if not spec.body_names:
        raise ValueError("body_names: expected at least one body to log")
    if not spec.cuff_tendons:
        raise ValueError("cuff_tendons: expected at least one cuff tendon (they couple the human and the exo)")
    for t in spec.cuff_tendons:
        k = float(np.ravel(model.tendon_stiffness[model.tendon(t).id])[0])
        if not k > 0.0:
            raise ValueError(f"cuff tendon {t!r}: expected a stiffness > 0, got {k:g}")
    for joints, motors in ((spec.human_joints, spec.human_actuators), (spec.exo_joints, spec.exo_actuators)):
        for joint, motor in zip(joints, motors, strict=True):
            j, a = model.joint(joint).id, model.actuator(motor).id
            if not model.jnt_limited[j]:
                raise ValueError(f"joint {joint!r}: has no range (set range= on the hinge)")
            joint_driven = int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
            driven = int(model.actuator_trnid[a, 0]) if joint_driven else -1
            if driven != j:
                target = repr(model.joint(driven).name) if driven >= 0 else "no joint"
                raise ValueError(f"actuator {motor!r}: drives {target}, the map pairs it with joint {joint!r}")
            gear, gain = model.actuator_gear[a], model.actuator_gainprm[a]
            direct = (
                gear[0] == 1.0
                and not np.any(gear[1:])
                and int(model.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
                and gain[0] == 1.0
                and int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
                and int(model.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE)
            )
            if not direct:
                raise ValueError(
                    f"actuator {motor!r}: expected a motor with gear 1 (its ctrl is the joint torque), got gear "
                    f"{gear[0]:g}, gain {gain[0]:g}"
                )
            lo, hi = (float(x) for x in model.actuator_ctrlrange[a])
            if not (model.actuator_ctrllimited[a] and lo < 0.0 < hi):
                raise ValueError(f"actuator {motor!r}: expected a ctrlrange around 0 (its torque limits, N m)")


def unregister_arm(name: str) -> None:
    """Forget an arm :func:`register_arm` added (a built-in arm cannot be removed)."""
    if name in BUILT_IN_ARMS:
        raise ModelParameterError(f"arm {name!r}: a built-in arm cannot be unregistered")
    if name not in ARMS:
        raise ModelParameterError(f"arm {name!r}: not registered; registered: {list(ARMS)}")
    del _ARMS[name]
    _physics.cache_clear()
