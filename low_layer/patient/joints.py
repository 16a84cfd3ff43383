"""The patient's joints on an arm of any shape: which anatomical motion each joint is (:data:`~.JOINT_KINDS`).

:class:`~low_layer.patient.params.PatientParams` describes a patient by ``(shoulder, elbow)`` pairs, the
joints the clinical scales and the cited studies measure. An arm of other joints (``arm4``: shoulder
flexion, abduction and rotation, elbow flexion) says what each of its joints is
(:class:`low_layer.model.ArmSpec.joint_kinds <low_layer.model.ArmSpec>`); :func:`per_joint` then gives every joint its
group's value, and the kind gives the spastic muscle group's stretch direction and the hypertonic spring's
resting angle.

The planar arm's two kinds keep the values of :mod:`.spasticity` (bit for bit). For the shoulder's
abduction and rotation the cited studies give no separate paresis, fatigue or tone values: they
take the shoulder's (an assumption, said in ``low_layer/patient/README.md``); their stretch
directions follow the hemiparetic posture of spastic shoulder adductors and internal rotators with a
flexed elbow (Brunnstrom 1970, *Movement Therapy in Hemiplegia*).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Final

import numpy as np
from numpy.typing import NDArray

from ..memo import BoundedMemo
from ..serial_chain import CHAIN_FIELDS, chain_inverse_dynamics, chain_rows
from .spasticity import REST_ANGLE, STRETCH_DIRECTION
from .state import PatientError

if TYPE_CHECKING:
    import mujoco

    from ..model import ArmSpec

__all__ = ["JOINT_KINDS", "PLANAR", "PLANAR_ARM", "JointKind", "PatientArm", "joint_kinds", "per_joint"]


@dataclass(frozen=True)
class JointKind:
    """What a joint is to the patient model.

    Attributes
    ----------
    group : int
        Index into the patient's ``(shoulder, elbow)`` pairs: 0 shoulder, 1 elbow.
    stretch_direction : float
        +1 or -1: the sign of the motion that stretches the joint's spastic muscle group.
    rest_angle : float
        Resting angle of the hypertonic spring, rad.
    """

    group: int
    stretch_direction: float
    rest_angle: float


#: Every joint kind by name. Planar: ``shoulder_flexion``, ``elbow_flexion`` (:mod:`.spasticity`'s
#: values). ``arm4`` adds abduction (abducting stretches the spastic adductors) and internal rotation
#: (external rotation, negative, stretches the spastic internal rotators); both rest near the
#: shoulder's planar resting angle (an assumption: the hemiparetic arm rests adducted, slightly
#: internally rotated).
JOINT_KINDS: Final = MappingProxyType(
    {
        "shoulder_flexion": JointKind(0, STRETCH_DIRECTION[0], REST_ANGLE[0]),
        "shoulder_abduction": JointKind(0, 1.0, REST_ANGLE[0]),
        "shoulder_rotation": JointKind(0, -1.0, REST_ANGLE[0]),
        "elbow_flexion": JointKind(1, STRETCH_DIRECTION[1], REST_ANGLE[1]),
    }
)

#: The planar arm's joints.
PLANAR: Final = ("shoulder_flexion", "elbow_flexion")


def joint_kinds(names: Sequence[str]) -> tuple[JointKind, ...]:
    """The :class:`JointKind` of each name (raises :class:`~.PatientError` naming an unknown one)."""
    out = []
    for k, name in enumerate(names):
        if name not in JOINT_KINDS:
            raise PatientError(f"joint_kinds[{k}]: unknown joint kind {name!r}; known: {list(JOINT_KINDS)}")
        out.append(JOINT_KINDS[name])
    if not out:
        raise PatientError("joint_kinds: expected at least one joint")
    return tuple(out)


def per_joint(pair: Sequence[float], kinds: Sequence[JointKind]) -> tuple[float, ...]:
    """A ``(shoulder, elbow)`` pair as one value per joint, by each joint's group."""
    return tuple(float(pair[k.group]) for k in kinds)


@dataclass(frozen=True)
class PatientArm:
    """The arm a patient moves, as the patient model needs it.

    Attributes
    ----------
    kinds : tuple of str, length n
        Each joint's kind (:data:`JOINT_KINDS`).
    chain : ndarray, shape (n, len(CHAIN_FIELDS)), or None
        The believed arm's chain rows (:func:`low_layer.serial_chain.chain_rows` of the human arm of
        the model built for the patient's body: Winter's segments); None for the planar arm, whose
        believed dynamics are the closed form of :mod:`.intention`.
    gain_scale : tuple of float, length n
        Each joint's intention gains relative to its group's (:class:`~low_layer.patient.params.PatientParams`
        ``kp``, ``kd``): the ratio of the joint's believed inertia to that of its group's first joint
        at the arm's design pose, so every joint's believed loop has the natural frequency and damping
        ratio of the planar joint the cited gains were measured at (an assumption for the joints no
        study measured; 1 for the planar arm).
    gravity : tuple of float, length 3
        Gravitational acceleration, m/s^2.
    drive_compensation : float
        How far a patient on this arm raises its drive to make up for weakness, in [0, 1]
        (:mod:`.paresis`), unless its :class:`~low_layer.patient.params.PatientParams` say otherwise: 0 on
        the planar arm (its calibration and every seeded planar result rest on the strength-scaled
        command), 1 on any other (weakness as a lower maximum, the paresis module's reasons).
    """

    kinds: tuple[str, ...]
    chain: NDArray[np.float64] | None
    gain_scale: tuple[float, ...]
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    drive_compensation: float = 1.0

    def __post_init__(self) -> None:
        n = len(joint_kinds(self.kinds))
        if len(self.gain_scale) != n or not all(math.isfinite(g) and g > 0 for g in self.gain_scale):
            raise PatientError(f"gain_scale: expected {n} finite numbers > 0, got {self.gain_scale!r}")
        if self.chain is None:
            if tuple(self.kinds) != PLANAR:
                raise PatientError(
                    f"chain: an arm of joints {self.kinds} needs its chain (only the planar arm has none)"
                )
        elif np.shape(self.chain) != (n, len(CHAIN_FIELDS)):
            raise PatientError(f"chain: expected shape ({n}, {len(CHAIN_FIELDS)}), got {np.shape(self.chain)}")
        if not (math.isfinite(self.drive_compensation) and 0.0 <= self.drive_compensation <= 1.0):
            raise PatientError(f"drive_compensation: expected a number in [0, 1], got {self.drive_compensation!r}")

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.kinds)

    @functools.cached_property
    def constants(self) -> BoundedMemo[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """The patients' kernel constants on this arm, by patient, strategy and step.

        Kept by :func:`~low_layer.patient.generator.patient_constants`.
        """
        return BoundedMemo()

    @classmethod
    def of(cls, model: mujoco.MjModel, spec: ArmSpec, rows: NDArray[np.float64] | None = None) -> PatientArm:
        """The patient's arm in a compiled model of ``spec`` (built for the patient's body).

        ``rows``: the human arm's chain rows if already read (the plant's ``arm_chain``), else read here.
        """
        if spec.closed_form:
            return cls(tuple(spec.joint_kinds), None, (1.0,) * spec.n_joints, _gravity(model), 0.0)
        if rows is None:
            rows = chain_rows(model, spec.human_joints)
            rows.setflags(write=False)
        n = spec.n_joints
        pose = np.asarray(spec.design_pose, dtype=np.float64)
        inertia = np.array(
            [chain_inverse_dynamics(rows, pose, np.zeros(n), np.eye(n)[j], (0.0, 0.0, 0.0))[j] for j in range(n)]
        )
        kinds = joint_kinds(spec.joint_kinds)
        first = {k.group: j for j, k in reversed(list(enumerate(kinds)))}
        scale = tuple(float(inertia[j] / inertia[first[k.group]]) for j, k in enumerate(kinds))
        return cls(tuple(spec.joint_kinds), rows, scale, _gravity(model))


def _gravity(model: mujoco.MjModel) -> tuple[float, float, float]:
    g = [float(x) for x in model.opt.gravity]
    return g[0], g[1], g[2]


#: The planar arm (closed-form belief, the cited gains as they are).
PLANAR_ARM: Final = PatientArm(PLANAR, None, (1.0, 1.0), drive_compensation=0.0)
