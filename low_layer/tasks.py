"""Tasks in 3D for ``arm4``: hand targets around the shoulder, turned into joint-space exercises by inverse kinematics.

A task is a hand target (the ``hand`` site) placed relative to the shoulder in body-scaled units, so
that every body gets the same task: reaches are fractions of the **arm length** ``L`` (shoulder to
the ``hand`` site with the arm straight, ``0.44 H`` in Winter's fractions: upper arm ``0.186 H``,
forearm ``0.146 H``, hand ``0.108 H``), the mouth is a point given in fractions of the body height
``H``. A damped-least-squares inverse kinematics (:func:`low_layer.ik.solve_ik`) on the human joints of the
compiled model finds the joint angles that put the hand there, inside the exoskeleton's ranges (the
exo must follow the arm, and its ranges lie inside the human's) or, on request, the human ranges.
Each task function returns a :class:`~low_layer.exercise.JointExercise` that goes from the home pose
to the target and back with minimum-jerk reaches in joint space (so the hand's path is not straight).
Explained, with the measure of the workspace these tasks span, in ``docs/explanation/tasks-3d.md``.

Frame (``assets/arm4/README.md``): ``x`` forward, ``y`` to the body's left (medial for this right
arm), ``z`` up; the shoulder is the joint centre of the three shoulder hinges (body ``upper_arm``).

Targets (relative to the shoulder) and their sources:

- ``forward``: ``0.9 L`` straight ahead at shoulder height. Distance: targets at about 90 % of arm's
  length (Michaelsen et al. 2004, Exp Brain Res 157:162, and reaching protocols after stroke
  generally); height: assumption.
- ``lateral``: ``0.9 L`` at 45 deg to the sagittal midline on the arm's side (``-y``), at shoulder
  height. Direction and distance: Michaelsen et al. 2004's ipsilateral target; height: assumption.
- ``up``: ``0.9 L`` forward and 45 deg above horizontal. Assumption (a high shelf; 3D reaches to
  targets at arm's length at several heights: Vandenberghe et al. 2010, Gait Posture 32:500).
- ``mouth``: ``(0.060, 0.1295, 0.077) H`` forward, medial, up. Medial: half the shoulder breadth
  ``0.259 H``; up: the lips at ``0.895 H`` (chin ``0.870 H`` plus ``0.025 H``, the latter an
  assumption) less the shoulder's ``0.818 H`` (Winter 2009, Fig. 4.1, after Drillis & Contini);
  forward: assumption (the lips about half a head depth in front of the shoulder).

Why 45 deg and not straight lateral: the exo's abduction stops at 80 deg (``README``, gimbal lock),
and with the elbow flexed in the sagittal plane a hand straight to the side at shoulder height needs
about 90 deg of external rotation (the exo allows 60 deg). Straight up is not a target for the same
reason (the exo's flexion stops at 120 deg).

**Home pose**: the model's ``home`` keyframe, upper arm hanging along the trunk and the elbow at 90
deg (forearm forward). It is the start position of seated reaching studies (hand near the lap or on
the table, upper arm vertical; an assumption of a common protocol rather than one study's number),
it lies well inside every exo range, and a block that starts from the keyframe
(:meth:`low_layer.arm.ArmExo.reset`) then needs no lead-in (:func:`~low_layer.exercise.block_reference`).
The elbow is flexed rather than straight because a straight hanging arm sits on the elbow's stop (0
rad), where the stop's constraint force would mix with the patient's and the controller's torques.

**Hand to mouth on this exo**: without a wrist (the hand is fixed to the forearm, fingers straight),
the ``hand`` site reaches the mouth only with about 140 deg of elbow flexion; the exo's elbow stops at
120 deg (ARMin III, as assumed in ``assets/arm4/README.md``). :func:`hand_to_mouth_exercise`
therefore solves on the human ranges (``limits="human"``, its only default that differs) and
``limits="exo"`` raises :class:`~low_layer.ik.UnreachableTargetError`; the exercise's ``ranges`` say which
limits it was built for. Healthy people need 130 deg or less, because the wrist and the forearm's
rotation bring the hand to the face (Morrey et al. 1981, J Bone Joint Surg Am 63:872: activities of
daily living within 30-130 deg of elbow flexion).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from types import MappingProxyType
from typing import Final

import mujoco
import numpy as np
from numpy.typing import NDArray

from low_layer.anthropometry import DEFAULT_HEIGHT, DEFAULT_MASS
from low_layer.errors import is_number
from low_layer.exercise import JointExercise
from low_layer.ik import (
    ARM,
    Limits,
    TaskError,
    UnreachableTargetError,
    arm_length,
    home_pose,
    joint_limits,
    shoulder_position,
    solve_ik,
)
from low_layer.model import arm_spec, build_model

__all__ = [
    "DIRECTIONS",
    "HOLD_TIME",
    "MOUTH",
    "REACH_FRACTION",
    "REACH_TIME",
    "TASKS",
    "TaskError",
    "UnreachableTargetError",
    "center_out_exercise",
    "hand_to_mouth_exercise",
    "mouth_target",
    "reach_exercise",
    "reach_target",
]

#: Reach distance as a fraction of the arm length (Michaelsen et al. 2004: targets at ~90 % of arm's length).
REACH_FRACTION: Final = 0.9

_S45: Final = float(np.sqrt(0.5))
#: Unit directions of the reach targets from the shoulder (model frame: x forward, y left, z up).
DIRECTIONS: Final = MappingProxyType(
    {
        "forward": (1.0, 0.0, 0.0),
        "lateral": (_S45, -_S45, 0.0),
        "up": (_S45, 0.0, _S45),
    }
)
#: The mouth relative to the shoulder, fractions of body height (forward, medial +y, up); see the module notes.
MOUTH: Final = (0.060, 0.1295, 0.077)
#: Default minimum-jerk reach, s: the largest joint excursion of these tasks (reach up, 1.8 rad of
#: shoulder flexion) then peaks at 1.7 rad/s, near the planar exercise's therapy pace (~1.3 rad/s).
REACH_TIME: Final = 2.0
#: Default hold at each target, s (the planar exercise's).
HOLD_TIME: Final = 0.5


def _body(height: float, mass: float) -> mujoco.MjModel:
    return build_model(height=height, mass=mass, scene=False, arm=ARM)


def reach_target(model: mujoco.MjModel, direction: str, fraction: float = REACH_FRACTION) -> NDArray[np.float64]:
    """Hand target of a reach: ``fraction`` of the arm length from the shoulder along a :data:`DIRECTIONS` entry.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled ``arm4`` model (its body sets the arm length).
    direction : str
        A key of :data:`DIRECTIONS`.
    fraction : float
        Distance as a fraction of :func:`~low_layer.ik.arm_length`, in (0, 1].

    Returns
    -------
    ndarray, shape (3,)
        World frame, m.
    """
    if direction not in DIRECTIONS:
        raise TaskError(f"direction: unknown reach direction {direction!r}; known: {list(DIRECTIONS)}")
    if not (is_number(fraction) and 0 < fraction <= 1):
        raise TaskError(f"fraction: must be a number in (0, 1] of the arm length, got {fraction!r}")
    return shoulder_position(model) + fraction * arm_length(model) * np.array(DIRECTIONS[direction])


def mouth_target(model: mujoco.MjModel, height: float) -> NDArray[np.float64]:
    """The mouth of a body of ``height`` (m) in the world frame, from :data:`MOUTH`, shape (3,), m."""
    if not (is_number(height) and np.isfinite(height) and height > 0):
        raise TaskError(f"height: must be a finite number > 0 m, got {height!r}")
    return shoulder_position(model) + height * np.array(MOUTH)


def _exercise(
    model: mujoco.MjModel,
    targets: NDArray[np.float64],
    names: tuple[str, ...],
    limits: Limits,
    reach_time: float,
    hold_time: float,
    name: str,
) -> JointExercise:
    """Home, then each target in turn with home between them: ``home, t0, home, t1, ...`` (out and back)."""
    spec = arm_spec(ARM)
    sol = solve_ik(model, targets, names=names, limits=limits)
    home = np.clip(home_pose(model, spec), *joint_limits(model, limits, spec).T)
    rows = [row for q in sol.q for row in (home, q)]
    return JointExercise(
        targets=tuple(tuple(float(v) for v in r) for r in rows),
        ranges=tuple((float(lo), float(hi)) for lo, hi in joint_limits(model, limits, spec)),
        joints=spec.human_joints,
        reach_time=reach_time,
        hold_time=hold_time,
        name=name,
    )


def reach_exercise(
    direction: str,
    height: float = DEFAULT_HEIGHT,
    mass: float = DEFAULT_MASS,
    *,
    fraction: float = REACH_FRACTION,
    limits: Limits = "exo",
    reach_time: float = REACH_TIME,
    hold_time: float = HOLD_TIME,
) -> JointExercise:
    """Reach from home to a target in one direction and back, for a body of given height and mass.

    Parameters
    ----------
    direction : {"forward", "lateral", "up"}
        A key of :data:`DIRECTIONS`.
    height, mass : float
        Body height (m) and mass (kg), as :func:`low_layer.model.build_model`.
    fraction : float
        Reach distance as a fraction of the arm length, in (0, 1] (default :data:`REACH_FRACTION`).
    limits : {"exo", "human"}
        The ranges the joint targets keep to and the exercise validates against.
    reach_time, hold_time : float
        Minimum-jerk reach and hold, s (defaults :data:`REACH_TIME`, :data:`HOLD_TIME`).

    Returns
    -------
    JointExercise
        Targets ``(home, target)``, shape (2, 4), in ``arm_spec("arm4").human_joints`` order;
        name ``reach_<direction>``.
    """
    model = _body(height, mass)
    target = reach_target(model, direction, fraction)[None, :]
    return _exercise(model, target, (direction,), limits, reach_time, hold_time, f"reach_{direction}")


def center_out_exercise(
    height: float = DEFAULT_HEIGHT,
    mass: float = DEFAULT_MASS,
    *,
    directions: Sequence[str] = ("forward", "lateral", "up"),
    fraction: float = REACH_FRACTION,
    limits: Limits = "exo",
    reach_time: float = REACH_TIME,
    hold_time: float = HOLD_TIME,
) -> JointExercise:
    """Centre-out reaching: home, then each direction's target with a return home between them.

    Parameters as :func:`reach_exercise`; ``directions`` is a non-empty sequence of :data:`DIRECTIONS` keys.

    Returns
    -------
    JointExercise
        Targets ``(home, t_0, home, t_1, ...)``, shape (2 D, 4); name ``center_out``.
    """
    if isinstance(directions, str) or len(directions) == 0:
        raise TaskError(f"directions: expected a non-empty sequence of {list(DIRECTIONS)}, got {directions!r}")
    model = _body(height, mass)
    targets = np.array([reach_target(model, d, fraction) for d in directions])
    return _exercise(model, targets, tuple(directions), limits, reach_time, hold_time, "center_out")


def hand_to_mouth_exercise(
    height: float = DEFAULT_HEIGHT,
    mass: float = DEFAULT_MASS,
    *,
    limits: Limits = "human",
    reach_time: float = REACH_TIME,
    hold_time: float = HOLD_TIME,
) -> JointExercise:
    """Hand to mouth and back (an activity of daily living: eating, drinking).

    The target is :func:`mouth_target`. The default ``limits="human"`` differs from the reaches':
    this arm has no wrist, so the hand site needs about 140 deg of elbow flexion at the mouth, past
    the exo's 120 deg stop; ``limits="exo"`` raises :class:`~low_layer.ik.UnreachableTargetError` on this exo (see
    the module notes). Other parameters and the return as :func:`reach_exercise`; name ``hand_to_mouth``.
    """
    model = _body(height, mass)
    target = mouth_target(model, height)[None, :]
    return _exercise(model, target, ("mouth",), limits, reach_time, hold_time, "hand_to_mouth")


def _reach(direction: str) -> Callable[..., JointExercise]:
    def build(height: float = DEFAULT_HEIGHT, mass: float = DEFAULT_MASS, **kwargs: object) -> JointExercise:
        return reach_exercise(direction, height, mass, **kwargs)  # type: ignore[arg-type]

    build.__name__ = f"reach_{direction}"
    build.__doc__ = f"``reach_exercise({direction!r}, height, mass, **kwargs)``."
    return build


#: Every task by name: ``TASKS[name](height, mass, **kwargs) -> JointExercise`` (read-only).
TASKS: Final[MappingProxyType[str, Callable[..., JointExercise]]] = MappingProxyType(
    {
        **{f"reach_{d}": _reach(d) for d in DIRECTIONS},
        "center_out": center_out_exercise,
        "hand_to_mouth": hand_to_mouth_exercise,
    }
)
