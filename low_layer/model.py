"""The MuJoCo arm-exo models in ``assets/``: their files, their element names, and their compilation.

Two arms, by name (:data:`ARMS`, :class:`ArmSpec`):

- ``arm_exo`` (the default, ``assets/arm_exo/``): a two-joint human arm in the sagittal plane
  (hinges ``shoulder``, ``elbow``), a two-joint exoskeleton (``exo_shoulder``, ``exo_elbow``) and four
  cuff springs (spatial tendons) that couple them; the module constants :data:`HUMAN_JOINTS`,
  :data:`EXO_JOINTS`, ... name its elements;
- ``arm4`` (``assets/arm4/``): a four-joint human arm in 3D (shoulder flexion, abduction and
  internal rotation, elbow flexion), a four-joint exoskeleton aligned with it and eight cuff springs.

:func:`load_model` compiles an arm's scene as written (the default body, 1.75 m, 75 kg);
:func:`build_model` rescales the human body with :class:`mujoco.MjSpec` to a given height and mass
(:func:`low_layer.anthropometry.anthropometry`) and fits the exoskeleton's links and cuffs to it;
it also sets another physics timestep or integrator on the spec (the timestep study,
``benchmarks/bench_timestep.py``, builds its variants so).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Final

import mujoco

from .anthropometry import (
    DEFAULT_HEIGHT,
    DEFAULT_MASS,
    SEGMENT_RADIUS,
    Anthropometry,
    ModelParameterError,
    anthropometry,
)
from .errors import is_number

__all__ = [
    "ARMS",
    "ASSET_DIR",
    "DEFAULT_ARM",
    "INTEGRATORS",
    "MAX_TIMESTEP",
    "MIN_TIMESTEP",
    "BODY_NAMES",
    "CUFF_TENDONS",
    "EXO_ACTUATORS",
    "EXO_JOINTS",
    "HUMAN_ACTUATORS",
    "HUMAN_JOINTS",
    "MODEL_XML",
    "SCENE_XML",
    "ArmSpec",
    "arm_spec",
    "build_model",
    "load_model",
]


def _asset_dir(name: str = "arm_exo") -> Path:
    """``assets/<name>`` of the repository, or ``low_layer/assets/<name>`` inside an installed wheel."""
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "assets" / name, here / "assets" / name):
        if (candidate / f"{name}.xml").is_file():
            return candidate
    raise FileNotFoundError(
        f"{name} model files not found next to {here} (looked in ../assets/{name} and assets/{name}): "
        "reinstall the package from its repository (pip install .) or run from a clone"
    )


ASSET_DIR: Final = _asset_dir()
SCENE_XML: Final = ASSET_DIR / "scene.xml"
MODEL_XML: Final = ASSET_DIR / "arm_exo.xml"

#: The human arm's hinges in ``arm_exo``.
HUMAN_JOINTS: Final = ("shoulder", "elbow")
#: The exoskeleton's joints in ``arm_exo``.
EXO_JOINTS: Final = ("exo_shoulder", "exo_elbow")
HUMAN_ACTUATORS: Final = ("human_shoulder", "human_elbow")
EXO_ACTUATORS: Final = ("exo_shoulder", "exo_elbow")
CUFF_TENDONS: Final = ("cuff_upper_axial", "cuff_upper_normal", "cuff_forearm_axial", "cuff_forearm_normal")
#: Bodies whose poses are logged for 3D playback.
BODY_NAMES: Final = ("upper_arm", "forearm", "exo_upper_arm", "exo_forearm")


@dataclass(frozen=True)
class ArmSpec:
    """One arm-exo model: its files and the names of its elements (the joint map).

    Joints, actuators and cuff tendons are listed in the model's own order; ``human_joints[i]``,
    ``exo_joints[i]``, ``human_actuators[i]`` and ``exo_actuators[i]`` are the same joint.

    Attributes
    ----------
    name : str
        The arm's name (the folder and model name in ``assets/``).
    asset_dir, model_xml, scene_xml : Path
        The folder, the model alone and the scene (floor, light) that includes it.
    human_joints, exo_joints : tuple of str, length n
        Hinges of the human arm and of the exoskeleton, proximal to distal.
    human_actuators, exo_actuators : tuple of str, length n
        The motors at those joints (patient muscle torque, exo motor torque).
    cuff_tendons : tuple of str
        The cuffs' spring tendons.
    body_names : tuple of str
        Bodies whose poses are logged for 3D playback.
    joint_kinds : tuple of str, length n
        The anatomical motion of each joint, a name in
        :data:`low_layer.patient.joints.JOINT_KINDS` (which of the patient's shoulder or elbow
        parameters it takes, and its spasticity's stretch direction and resting angle).
    design_pose : tuple of float, length n
        Joint angles, rad, at which the controllers' linearized designs are checked.
    closed_form : bool
        The planar two-link arm whose closed-form dynamics the controllers and the patient use (bit
        for bit the planar results); any other arm uses the compiled chain dynamics of
        :mod:`low_layer.serial_chain`.
    scaled_to_body : bool
        :func:`build_model` refits the human segments to the patient's height and mass (the built-in
        arms, whose element names it knows); False: the model is compiled as written, whatever the
        body (an arm brought by a user, :func:`low_layer.physics.register_arm`).
    """

    name: str
    asset_dir: Path
    model_xml: Path
    scene_xml: Path
    human_joints: tuple[str, ...]
    exo_joints: tuple[str, ...]
    human_actuators: tuple[str, ...]
    exo_actuators: tuple[str, ...]
    cuff_tendons: tuple[str, ...]
    body_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    design_pose: tuple[float, ...]
    closed_form: bool = False
    scaled_to_body: bool = False

    @property
    def n_joints(self) -> int:
        """Number of human joints (equal to the exo's)."""
        return len(self.human_joints)


def _arm4_spec() -> ArmSpec:
    folder = _asset_dir("arm4")
    human = ("shoulder_flex", "shoulder_abd", "shoulder_rot", "elbow")
    cuffs = tuple(
        f"cuff_{cuff}_{spring}"
        for cuff in ("upper", "forearm")
        for spring in ("axial", "normal", "lateral_front", "lateral_back")
    )
    return ArmSpec(
        name="arm4",
        asset_dir=folder,
        model_xml=folder / "arm4.xml",
        scene_xml=folder / "scene.xml",
        human_joints=human,
        exo_joints=tuple(f"exo_{j}" for j in human),
        human_actuators=tuple(f"human_{j}" for j in human),
        exo_actuators=tuple(f"exo_{j}" for j in human),
        cuff_tendons=cuffs,
        body_names=BODY_NAMES,
        joint_kinds=("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion"),
        # upper arm 45 deg forward and 17 deg out to the side, elbow 90 deg: mid-range of a reach
        design_pose=(0.785, 0.3, 0.0, 1.571),
        scaled_to_body=True,
    )


#: The planar arm, :func:`build_model`'s and :func:`load_model`'s default.
DEFAULT_ARM: Final = "arm_exo"
_ARMS: dict[str, ArmSpec] = {}
#: Every arm by name (read-only; :func:`low_layer.physics.register_arm` adds one).
ARMS: Final = MappingProxyType(_ARMS)
_ARMS.update(
    {
        "arm_exo": ArmSpec(
            name="arm_exo",
            asset_dir=ASSET_DIR,
            model_xml=MODEL_XML,
            scene_xml=SCENE_XML,
            human_joints=HUMAN_JOINTS,
            exo_joints=EXO_JOINTS,
            human_actuators=HUMAN_ACTUATORS,
            exo_actuators=EXO_ACTUATORS,
            cuff_tendons=CUFF_TENDONS,
            body_names=BODY_NAMES,
            joint_kinds=("shoulder_flexion", "elbow_flexion"),
            design_pose=(0.785, 1.571),  # upper arm 45 deg forward, elbow 90 deg
            closed_form=True,
            scaled_to_body=True,
        ),
        "arm4": _arm4_spec(),
    }
)
#: The arms shipped with the package (:func:`low_layer.physics.register_arm` adds others to :data:`ARMS`).
BUILT_IN_ARMS: Final = ("arm_exo", "arm4")


def arm_spec(arm: str) -> ArmSpec:
    """The :class:`ArmSpec` of an arm name in :data:`ARMS`.

    Raises
    ------
    ModelParameterError
        On a name not in :data:`ARMS` (the message lists the known arms).
    """
    if not isinstance(arm, str) or arm not in ARMS:
        raise ModelParameterError(f"arm: unknown arm {arm!r}; known: {list(ARMS)}")
    return ARMS[arm]


#: Integrators :func:`build_model` accepts, by MJCF name.
INTEGRATORS: Final = MappingProxyType(
    {
        "Euler": mujoco.mjtIntegrator.mjINT_EULER,
        "RK4": mujoco.mjtIntegrator.mjINT_RK4,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    }
)
#: Largest physics step accepted, s (the controller period, 5 ms, must be a whole number of steps).
MAX_TIMESTEP: Final = 0.005
#: Smallest physics step accepted, s: 500 steps a control period, 2 million for a 20 s block (tens of
#: seconds); a finer step is almost surely a unit slip (ms for s) and would run for hours.
MIN_TIMESTEP: Final = 1e-5

_CUFF_FRACTION: Final = {"upper_arm": 0.5, "forearm": 0.7}  # cuff centre along the segment
_CUFF_HALF: Final = 0.05  # half rest length of each cuff spring, m (arm4: also the lateral pair's lever arm)
# Lateral offset (m, in the exo link's body frame) of the exo link and of the cuff centre, the arm's
# axis: the planar exo's bodies sit 0.1 m lateral to the arm, arm4's exo bodies at the arm's joints.
_EXO_LINK_Y: Final = {"arm_exo": 0.0, "arm4": -0.1}
_CUFF_Y: Final = {"arm_exo": 0.1, "arm4": 0.0}


def build_model(
    height: float = DEFAULT_HEIGHT,
    mass: float = DEFAULT_MASS,
    *,
    scene: bool = True,
    timestep: float | None = None,
    integrator: str | None = None,
    arm: str = DEFAULT_ARM,
) -> mujoco.MjModel:
    """Compile an arm-exo model for a body of given height and mass, optionally another physics step.

    The human segments get Winter's masses, lengths, COMs and inertias; the exoskeleton's links are
    adjusted to the arm's segment lengths (as a real exo's telescopic links are) and its cuffs moved
    to the same fractions of the segments. Link masses of the exo do not change.

    Parameters
    ----------
    height : float
        Body height, m.
    mass : float
        Body mass, kg.
    scene : bool
        Compile the arm's ``scene.xml`` (floor, light) rather than the model alone.
    timestep : float, optional
        Physics step, s, in [:data:`MIN_TIMESTEP`, :data:`MAX_TIMESTEP`] (default: the MJCF's, see the model README
        for the timestep study that chose it).
    integrator : str, optional
        A name in :data:`INTEGRATORS` (default: the MJCF's).
    arm : str
        A name in :data:`ARMS` (default :data:`DEFAULT_ARM`, the planar arm).

    Returns
    -------
    mujoco.MjModel

    Raises
    ------
    ModelParameterError
        On a bad height, mass, timestep, integrator or arm name.
    """
    which = arm_spec(arm)
    body = anthropometry(height, mass)
    source = which.scene_xml if scene else which.model_xml
    try:
        spec = mujoco.MjSpec.from_file(str(source))
    except ValueError as exc:
        raise ModelParameterError(f"arm {which.name!r}: {source}: {exc}") from None
    if timestep is not None:
        ok = is_number(timestep) and math.isfinite(timestep) and MIN_TIMESTEP <= timestep <= MAX_TIMESTEP
        if not ok:
            raise ModelParameterError(
                f"timestep: must be a number in [{MIN_TIMESTEP:g}, {MAX_TIMESTEP}] s, got {timestep!r}"
            )
        spec.option.timestep = float(timestep)
    if integrator is not None:
        if integrator not in INTEGRATORS:
            raise ModelParameterError(f"integrator: unknown integrator {integrator!r}; known: {list(INTEGRATORS)}")
        spec.option.integrator = INTEGRATORS[integrator]
    if which.scaled_to_body:
        _fit_human(spec, body, height)
        _fit_exo(spec, body, which.name)
        if which.name == "arm4":
            _fit_lateral_cuffs(spec, body)
    try:
        return spec.compile()
    except ValueError as exc:
        raise ModelParameterError(f"arm {which.name!r}: {source}: {exc}") from None


def _fit_human(spec: mujoco.MjSpec, body: Anthropometry, height: float) -> None:
    """Write Winter's segments of ``body`` into the human bodies of ``spec`` (both arms name them alike)."""
    spec.body("torso").pos = [0.0, 0.0, body.shoulder_height]
    lu, lf = body.upper_arm.length, body.forearm.length
    for name, seg in (("upper_arm", body.upper_arm), ("forearm", body.forearm)):
        b = spec.body(name)
        b.mass = seg.mass
        b.ipos = [0.0, 0.0, -seg.com]
        b.inertia = [seg.inertia, seg.inertia, seg.inertia_axial]
        g = spec.geom(name)
        g.fromto = [0.0, 0.0, 0.0, 0.0, 0.0, -seg.length]
        g.size = [SEGMENT_RADIUS[name] * height / DEFAULT_HEIGHT, 0.0, 0.0]
    spec.body("forearm").pos = [0.0, 0.0, -lu]
    spec.geom("hand").pos = [0.0, 0.0, -(lf + 0.0545 * height / DEFAULT_HEIGHT)]
    spec.site("hand").pos = [0.0, 0.0, -(lf + 0.108 * height)]


def _fit_exo(spec: mujoco.MjSpec, body: Anthropometry, arm: str) -> None:
    """Fit the exo's links to the arm's segments and put the axial and normal cuff springs on them."""
    lu, lf = body.upper_arm.length, body.forearm.length
    ly, cy = _EXO_LINK_Y[arm], _CUFF_Y[arm]
    spec.body("exo_forearm").pos = [0.0, 0.0, -lu]
    spec.body("exo_upper_arm").ipos = [0.0, ly, -lu / 2]
    spec.body("exo_forearm").ipos = [0.0, ly, -lf / 2]
    spec.geom("exo_upper_arm").pos = [0.0, ly, -lu / 2]
    spec.geom("exo_upper_arm").size = [0.015, 0.015, lu / 2]
    spec.geom("exo_forearm").pos = [0.0, ly, -lf / 2]
    spec.geom("exo_forearm").size = [0.012, 0.012, lf / 2]
    for cuff, seg_len in (("upper", lu), ("forearm", lf)):
        zc = -_CUFF_FRACTION["upper_arm" if cuff == "upper" else "forearm"] * seg_len
        spec.geom(f"cuff_{cuff}").pos = [0.0, cy, zc]
        spec.site(f"cuff_{cuff}_axial_exo").pos = [0.0, cy, zc + _CUFF_HALF]
        spec.site(f"cuff_{cuff}_normal_exo").pos = [_CUFF_HALF, cy, zc]
        spec.site(f"cuff_{cuff}_axial_human").pos = [0.0, 0.0, zc - _CUFF_HALF]
        spec.site(f"cuff_{cuff}_normal_human").pos = [-_CUFF_HALF, 0.0, zc]


def _fit_lateral_cuffs(spec: mujoco.MjSpec, body: Anthropometry) -> None:
    """arm4: move the cuffs' lateral spring pairs and the struts that carry the cuffs to the fitted cuffs."""
    h = _CUFF_HALF
    for cuff, segment, seg in (("upper", "upper_arm", body.upper_arm), ("forearm", "forearm", body.forearm)):
        zc = -_CUFF_FRACTION[segment] * seg.length
        spec.geom(f"exo_{segment}_strut").pos = [0.0, _EXO_LINK_Y["arm4"] + 0.0225, zc]
        for side, x in (("front", h), ("back", -h)):
            spec.site(f"cuff_{cuff}_lateral_{side}_exo").pos = [x, -h, zc]
            spec.site(f"cuff_{cuff}_lateral_{side}_human").pos = [x, h, zc]


def load_model(arm: str = DEFAULT_ARM) -> mujoco.MjModel:
    """An arm's scene for the default body (1.75 m, 75 kg), compiled from its ``scene.xml`` as written.

    Parameters
    ----------
    arm : str
        A name in :data:`ARMS` (default: ``assets/arm_exo/scene.xml``, the planar arm).

    Raises
    ------
    ModelParameterError
        On an arm name not in :data:`ARMS`.
    """
    return mujoco.MjModel.from_xml_path(str(arm_spec(arm).scene_xml))
