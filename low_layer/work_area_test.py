"""The work-area test of Sukal, Ellis & Dewald (2007) on the 3D arm: reachable area against shoulder-abduction load.

The patient sweeps the hand as far out as it can around the shoulder, in a horizontal band below
shoulder height, from straight ahead to out to the side and back, while the exoskeleton carries a
fixed share ``1 - load`` of the arm's weight at every joint; the patient holds the rest. At
``load = 0`` the arm is fully supported (as on the ACT3D's table), at ``load = 1`` the patient
lifts its own arm. The work area is the convex hull of the hand's path on the horizontal plane
(:func:`~low_layer.outcomes.work_area.work_area`); Sukal et al. report it shrinking with the load
in paretic arms and not in controls, the flexion synergy (:mod:`low_layer.patient.synergy`)
dragging the elbow into flexion as the abduction effort grows.

The protocol, as far as it is the paper's and where it is ours:

- the sweep: hand targets at 95 % of the arm's length from the shoulder, 0.25 arm lengths below
  it, at 0, 30 and 60 deg from straight ahead towards the arm's side (the exo's 80 deg abduction and
  120 deg flexion stops leave no reach at or above shoulder height to the side); the paper's
  participants traced the boundary of the area they could reach; ours aim beyond it, so the
  elbow's extension decides how far out the hand gets. Ours, an assumption;
- the support: :class:`~low_layer.controllers.assist_as_needed.AssistAsNeeded` with the per-joint weight support
  fixed at ``1 - load`` (no learning, no forgetting, no guidance): the exo carries that share of
  the arm's gravity torque the plant estimates, the ACT3D's admittance-controlled table in effect (a
  weak viscous guidance, omega_n 2 rad/s, is left: the design check refuses a marginal loop);
- loads as shares of the limb's weight, 0 to 1 (the paper and Ellis et al. 2008 go up to twice the
  limb weight, which the exo here cannot add).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import mujoco
import numpy as np
from numpy.typing import NDArray

from low_layer.errors import LowLayerError, is_number

from .block import run_block
from .controllers import AssistAsNeededParams
from .exercise import JointExercise
from .ik import arm_length, home_pose, joint_limits, shoulder_position, solve_ik
from .model import arm_spec
from .outcomes.work_area import work_area
from .patient import PATIENTS, PatientParams
from .physics import block_physics
from .results import BlockResult

__all__ = ["SWEEP_ANGLES", "WorkAreaTestError", "WorkAreaTest", "hand_path", "run_work_area_test", "sweep_exercise"]

#: Directions of the sweep's hand targets, deg from straight ahead towards the arm's side.
SWEEP_ANGLES: Final = (0.0, 30.0, 60.0)
#: Distance of the targets from the shoulder, in arm lengths (beyond what a flexed elbow reaches).
SWEEP_REACH: Final = 0.95
#: Height of the targets below the shoulder, in arm lengths.
SWEEP_DROP: Final = 0.25
#: Reach and hold of each sweep segment, s.
SWEEP_REACH_TIME, SWEEP_HOLD_TIME = 2.0, 1.0
#: Hand samples per second for the area (the recorded pose rate).
SAMPLE_RATE: Final = 50.0


class WorkAreaTestError(LowLayerError):
    """Bad argument to the work-area test; the message names it."""


@dataclass(frozen=True)
class WorkAreaTest:
    """A work-area test's results.

    Attributes
    ----------
    patient : str
    loads : tuple of float
        Shares of the arm's weight the patient held.
    areas : tuple of float
        Work area at each load, m^2.
    ratios : tuple of float
        Each area over the area at the first load (the arm supported, if it is 0).
    blocks : tuple of BlockResult
        The blocks, one per load.
    """

    patient: str
    loads: tuple[float, ...]
    areas: tuple[float, ...]
    ratios: tuple[float, ...]
    blocks: tuple[BlockResult, ...]


def sweep_exercise(height: float = 1.75, mass: float = 75.0) -> JointExercise:
    """The sweep's joint-space exercise for a body: home, then each target of :data:`SWEEP_ANGLES`, back."""
    model = block_physics(float(height), float(mass), arm="arm4").model
    shoulder, length = shoulder_position(model), arm_length(model)
    angles = np.deg2rad(np.array(SWEEP_ANGLES))
    radius = np.sqrt(SWEEP_REACH**2 - SWEEP_DROP**2) * length
    # towards the arm's side: -y (the right arm; +y is medial, assets/arm4/README.md)
    targets = shoulder + np.stack(
        [radius * np.cos(angles), -radius * np.sin(angles), np.full_like(angles, -SWEEP_DROP * length)], axis=1
    )
    names = tuple(f"sweep {a:g} deg" for a in SWEEP_ANGLES)
    q = solve_ik(model, targets, names=names, limits="exo").q
    home = np.clip(home_pose(model), *joint_limits(model, "exo").T)
    path = (home, *q, *q[-2::-1])
    return JointExercise(
        targets=tuple(tuple(float(x) for x in row) for row in path),
        ranges=tuple((float(lo), float(hi)) for lo, hi in joint_limits(model, "exo", margin=0.0)),
        joints=arm_spec("arm4").human_joints,
        reach_time=SWEEP_REACH_TIME,
        hold_time=SWEEP_HOLD_TIME,
        name="work_area_sweep",
    )


def hand_path(result: BlockResult, height: float = 1.75, mass: float = 75.0) -> NDArray[np.float64]:
    """The hand site's positions along an ``arm4`` block, m, shape (N, 3), at :data:`SAMPLE_RATE`."""
    model = block_physics(float(height), float(mass), arm="arm4").model
    data = mujoco.MjData(model)
    adr = [int(model.joint(j).qposadr[0]) for j in arm_spec("arm4").human_joints]
    step = max(1, round(1.0 / (SAMPLE_RATE * float(result.trace.time[1] - result.trace.time[0]))))
    site = model.site("hand").id
    out = []
    for q in result.trace.q[::step]:
        data.qpos[adr] = q
        mujoco.mj_kinematics(model, data)
        out.append(data.site_xpos[site].copy())
    return np.array(out)


def run_work_area_test(
    patient: str | PatientParams, loads: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0), seed: int = 0
) -> WorkAreaTest:
    """Sweep the hand at each shoulder-abduction load on ``arm4``; the work areas.

    Parameters
    ----------
    patient : str or PatientParams
        A preset name or parameters.
    loads : tuple of float
        Shares of the arm's weight the patient holds, each in [0, 1].
    seed : int
        Seed of the motor noise (the same for every load).

    Returns
    -------
    WorkAreaTest
    """
    if isinstance(patient, str):
        if patient not in PATIENTS:
            raise WorkAreaTestError(f"patient: unknown preset {patient!r}; known: {sorted(PATIENTS)}")
        patient = PATIENTS[patient]
    if not isinstance(patient, PatientParams):
        raise WorkAreaTestError(f"patient: expected a preset name or PatientParams, got {type(patient).__name__}")
    if not loads or not all(is_number(x) and 0.0 <= x <= 1.0 for x in loads):
        raise WorkAreaTestError(f"loads: expected shares of the arm's weight in [0, 1], got {loads!r}")
    h, m = float(patient.body_height), float(patient.body_mass)
    exercise = sweep_exercise(h, m)
    blocks, areas = [], []
    for load in loads:
        support = AssistAsNeededParams(
            initial_assistance=1.0 - float(load), learning_rate=0.0, forgetting_rate=0.0, deadband=1.0, omega_n=2.0
        )
        # the patient expects to hold the share of the weight it holds (its internal model adapted to the
        # support, as after the paper's practice at each load), not the whole arm on top of the exo's share
        held = patient.replace(gravity_belief=patient.gravity_belief * float(load))
        r = run_block(
            "assist_as_needed",
            "active",
            held,
            exercise.period,
            seed,
            exercise=exercise,
            controller_params=support,
            arm="arm4",
        )
        blocks.append(r)
        areas.append(work_area(hand_path(r, h, m)))
    ratios = tuple(a / areas[0] for a in areas)
    return WorkAreaTest(patient.name, tuple(float(x) for x in loads), tuple(areas), ratios, tuple(blocks))


def main() -> None:
    """Print the work-area ratios of the presets, a severe arm without the synergy and a healthy arm."""
    healthy = PatientParams(name="healthy", strength=(1.0, 1.0), noise_cv=0.02)
    severe_flat = PATIENTS["severe"].replace(name="severe, no synergy", synergy_coupling=0.0)
    cases = (PATIENTS["mild"], PATIENTS["moderate"], PATIENTS["severe"], severe_flat, healthy)
    loads = (0.0, 0.25, 0.5, 0.75, 1.0)
    print("work area / work area with the arm supported, arm4, seed 0; loads = share of the arm's weight held")
    print(f"  {'patient':22s} {'coupling':>8s} " + " ".join(f"{x:>6.2f}" for x in loads) + "   area at 0 (m^2)")
    for p in cases:
        t = run_work_area_test(p, loads)
        ratios = " ".join(f"{r:6.3f}" for r in t.ratios)
        print(f"  {p.name:22s} {p.synergy_coupling:8.3f} {ratios}   {t.areas[0]:.4f}")


if __name__ == "__main__":
    main()
