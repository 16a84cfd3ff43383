"""The human arm's segments from body height and mass: Winter's anthropometric fractions.

:func:`anthropometry` gives each segment's mass, length, centre of mass and inertias
(:class:`Segment`, :class:`Anthropometry`) for a body of given height and mass (Winter 2009,
*Biomechanics and Motor Control of Human Movement*, Table 4.1). The MuJoCo model is rescaled with
these numbers (:func:`low_layer.model.build_model`) and a controller estimates the patient's arm
from them (:meth:`low_layer.rigid.RigidModel.from_anthropometry`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from low_layer.errors import LowLayerError, is_number

__all__ = [
    "DEFAULT_HEIGHT",
    "DEFAULT_MASS",
    "SEGMENT_RADIUS",
    "Anthropometry",
    "ModelParameterError",
    "Segment",
    "anthropometry",
]

#: Height (m) and mass (kg) of the default body, the one ``assets/arm_exo/`` is written for.
DEFAULT_HEIGHT: Final = 1.75
DEFAULT_MASS: Final = 75.0

# Winter (2009), Table 4.1: segment mass / body mass, segment length / height, COM from the proximal
# joint / segment length, radius of gyration about the COM / segment length. The forearm body carries
# forearm and hand ("forearm and hand" row, length elbow-ulnar styloid).
_WINTER: Final = {
    "upper_arm": (0.028, 0.186, 0.436, 0.322),
    "forearm": (0.022, 0.146, 0.682, 0.468),
}
_SHOULDER_HEIGHT: Final = 0.818  # acromion height / body height (Winter 2009, Fig. 4.1)
#: Segment radius at 1.75 m, m (scaled with height): for the axial inertia and the capsule geoms.
SEGMENT_RADIUS: Final = {"upper_arm": 0.045, "forearm": 0.035}


class ModelParameterError(LowLayerError):
    """A body or model parameter is out of its valid range; the message names it."""


@dataclass(frozen=True)
class Segment:
    """Rigid-body parameters of one arm segment.

    Attributes
    ----------
    mass : float
        kg.
    length : float
        Joint-to-joint (or joint-to-wrist) length, m.
    com : float
        Distance of the centre of mass from the proximal joint along the segment, m.
    inertia : float
        Moment of inertia about the COM, transverse axes, kg m^2.
    inertia_axial : float
        Moment of inertia about the long axis (cylinder approximation), kg m^2.
    """

    mass: float
    length: float
    com: float
    inertia: float
    inertia_axial: float


@dataclass(frozen=True)
class Anthropometry:
    """Arm segments of a body of given height and mass (Winter 2009).

    Attributes
    ----------
    height, mass : float
        Body height (m) and mass (kg).
    upper_arm, forearm : Segment
        The forearm segment includes the hand.
    shoulder_height : float
        Height of the shoulder joint above the floor (standing), m.
    """

    height: float
    mass: float
    upper_arm: Segment
    forearm: Segment
    shoulder_height: float


def _check_positive(name: str, value: float, lo: float, hi: float) -> float:
    if not is_number(value) or not math.isfinite(value) or not lo <= value <= hi:
        shown = float(value) if is_number(value) else repr(value)
        raise ModelParameterError(f"{name}: must be a finite number in [{lo}, {hi}], got {shown}")
    return float(value)


def anthropometry(height: float = DEFAULT_HEIGHT, mass: float = DEFAULT_MASS) -> Anthropometry:
    """Segment parameters from Winter's anthropometric fractions.

    Parameters
    ----------
    height : float
        Body height, m, in [1.0, 2.3].
    mass : float
        Body mass, kg, in [20, 250].

    Returns
    -------
    Anthropometry

    Raises
    ------
    ModelParameterError
        If ``height`` or ``mass`` is not finite or out of range (e.g. a negative mass).
    """
    height = _check_positive("height", height, 1.0, 2.3)
    mass = _check_positive("mass", mass, 20.0, 250.0)
    segs = {}
    for name, (fm, fl, fc, fr) in _WINTER.items():
        m, length = fm * mass, fl * height
        radius = SEGMENT_RADIUS[name] * height / DEFAULT_HEIGHT
        segs[name] = Segment(m, length, fc * length, m * (fr * length) ** 2, 0.5 * m * radius**2)
    return Anthropometry(height, mass, segs["upper_arm"], segs["forearm"], _SHOULDER_HEIGHT * height)
