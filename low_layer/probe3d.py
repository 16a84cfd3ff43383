"""The unassisted probe on the 3D arm ``arm4``: the FM-UE arm items the model performs, NIHSS item 5, the work area.

A fixed set of short blocks of :func:`~low_layer.block.run_block` on ``arm4``, always the same, scored
by :func:`~low_layer.outcomes.probe3d_score.score_fm_items`. Every movement is unassisted: exo
``transparent``, patient ``active``, the patient told to try (effort reset to 1 at the start and before
each movement, as in :func:`~low_layer.probe.run_probe`); fatigue carries from block to block and from
``state``. Before each movement the examiner places the arm at its start: an exo-held block
(``passive_tracking``, patient ``passive``) from the arm at rest by the side (:data:`SIDE`), a
:data:`PLACE_REACH_TIME` reach to the start and a :data:`PLACE_TIME` hold, after which the exo lets go
(its torque ramped down by the supervisor's rate limit) and the patient moves. Joint order
``shoulder_flex``, ``shoulder_abd``, ``shoulder_rot``, ``elbow`` (positive: flexion, abduction,
internal rotation, elbow flexion), rad.

The postures (:func:`item_postures`) are the FM-UE items' (Fugl-Meyer et al. 1975; Gladstone et al.
2002), kept :data:`~low_layer.ik.TARGET_MARGIN` inside the exo's ranges (``ArmExo(...).exo_range``: flexion -40..120
deg, abduction -30..80, rotation -60..60, elbow 0..120; the supervisor stops a block 0.02 rad before a
stop). "Elbow at 0 deg" is :data:`ELBOW_STRAIGHT` (10 deg, :data:`low_layer.probe.HOLD_POSE`'s: off
the elbow's 0 stop):

- ``flexor_synergy``: from the arm by the side, elbow straight, to abduction 80 deg, external
  rotation 60 deg and elbow flexion 120 deg, each less the margin ("hand to ear"; FM asks for 90 deg
  of abduction);
- ``extensor_synergy``: from the flexor synergy's target to flexion 29 deg, adduction 30 deg and
  internal rotation 60 deg less the margin, elbow straight (hand toward the opposite knee);
- ``shoulder_flexion_0_90``: from the arm by the side to flexion 90 deg, elbow straight;
- ``shoulder_abduction_0_90``: from the arm by the side to abduction 80 deg less the margin (the exo's
  stop; FM asks for 90), elbow straight;
- ``shoulder_flexion_90_180``: from flexion 90 deg to 120 deg less the margin, elbow straight (the
  exo's stop: FM asks for 180, only 90-114 deg is tested);
- ``coordination``: from the hand on the knee to the face and back, five times.

Each movement is one minimum-jerk reach of :data:`REACH_TIME` and a hold of :data:`HOLD_TIME` (the
reference is what the patient intends; the arm gets as far as it can). Part D (``coordination``)
runs :data:`D_REPETITIONS` knee-face-knee cycles at a fast pace (:data:`D_REACH_TIME` per movement,
:data:`D_HOLD_TIME` at each end). Its targets are hand positions: the knee at :data:`KNEE` (fractions
of body height from the shoulder), the face at the nearest point straight ahead of the mouth
(:func:`low_layer.tasks.mouth_target`) the hand reaches within the exo's ranges (the arm has no
wrist and the exo's elbow stops at 120 deg: for the default body 0.24 m ahead of the mouth), both
found by :func:`low_layer.ik.solve_ik`.

Then NIHSS item 5 as in :func:`~low_layer.probe.run_probe`: the exo places the arm at 90 deg of
flexion, elbow straight (:data:`HOLD_POSE`), and lets go for a 10 s hold; the score reads the upper
arm's elevation over the last second. Last, the work area of Sukal et al. (2007) at loads 0 and 1
(:func:`~low_layer.work_area_test.run_work_area_test`, with its own fresh patient: it does not carry
the probe's fatigue): their ratio is :class:`Probe3D.work_area_ratio <low_layer.probe3d.Probe3D>`.

Blocks that end in a safety stop are scored as they are (the block runs to its end, the exo
transparent; :class:`Probe3D.statuses <low_layer.probe3d.Probe3D>` lists them); a block that diverges (a placement or a
movement) is a simulation failure, not patient behaviour: the probe stops there with :class:`Probe3DError`
naming the block, the patient, the seed, when and why.

``python -m low_layer.probe3d`` prints the item scores, the item total and the continuous proxy of the
three presets.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache
from types import MappingProxyType
from typing import Final

import mujoco
import numpy as np
from numpy.typing import NDArray

from low_layer.errors import LowLayerError

from .arm import ArmExo
from .block import run_block
from .exercise import LEAD_IN_TOLERANCE, JointExercise
from .ik import TARGET_MARGIN, UnreachableTargetError, shoulder_position, solve_ik
from .model import arm_spec
from .outcomes.fm_items import MOVEMENTS, CoordinationTrace, MovementTrace
from .outcomes.probe3d_score import FMItemScores, score_fm_items
from .patient import PATIENTS, PatientParams, PatientState
from .physics import block_physics
from .probe import require_scorable, run_probe
from .results import BlockResult, LowLevelState
from .tasks import mouth_target
from .work_area_test import run_work_area_test

__all__ = [
    "BLOCKS",
    "D_HOLD_TIME",
    "D_REACH_TIME",
    "D_REPETITIONS",
    "ELBOW_STRAIGHT",
    "HOLD_POSE",
    "HOLD_TIME",
    "KNEE",
    "PLACE_REACH_TIME",
    "PLACE_TIME",
    "REACH_TIME",
    "SIDE",
    "WORK_AREA_LOADS",
    "Probe3D",
    "Probe3DError",
    "coordination_targets",
    "elevation",
    "item_postures",
    "main",
    "run_probe3d",
]

ARM: Final = "arm4"
#: "Elbow at 0 deg": 10 deg, off the elbow's 0 stop (the planar probe's hold pose), rad.
ELBOW_STRAIGHT: Final = 0.17
#: Shoulder flexion of the extensor synergy's target (hand toward the knee), rad: 29 deg, assumption.
EXTENSOR_FLEXION: Final = 0.5
#: Each movement's minimum-jerk reach and the hold after it, s (assumptions: an unhurried FM-UE movement).
REACH_TIME, HOLD_TIME = 2.0, 1.0
#: Where every placement starts (at rest): the arm by the side, elbow straight, rad.
SIDE: Final = (0.0, 0.0, 0.0, ELBOW_STRAIGHT)
#: Exo placement from :data:`SIDE` to a movement's start: a reach (s, as the planar probe's positioning)
#: and a hold before the exo lets go (s).
PLACE_REACH_TIME, PLACE_TIME = 2.0, 1.0
#: Part D: knee-face-knee cycles (FM-UE: five).
D_REPETITIONS: Final = 5
#: Part D: each movement's reach and hold, s (assumption: a fast pace).
D_REACH_TIME, D_HOLD_TIME = 0.6, 0.9
#: The ipsilateral knee of the seated patient from the shoulder, fractions of body height (forward, medial +y,
#: up); assumption (seated: knee about a fifth of the height ahead of the shoulder, 0.3 below it).
KNEE: Final = (0.22, 0.03, -0.30)
#: Search for the face target ahead of the mouth: step and largest distance, m.
_FACE_STEP, _FACE_MAX = 0.01, 0.40
#: NIHSS item 5: flexion 90 deg, elbow straight; exo placement (3 s) and the hold (10 s), as ``run_probe``.
HOLD_POSE: Final = (math.pi / 2, 0.0, 0.0, ELBOW_STRAIGHT)
HOLD_TIME_NIHSS: Final = 10.0
#: Work-area loads: arm supported, arm unsupported (shares of its weight the patient holds).
WORK_AREA_LOADS: Final = (0.0, 1.0)
#: Block names in the order they run.
BLOCKS: Final = (*MOVEMENTS, "coordination", "nihss_hold")


class Probe3DError(LowLayerError):
    """Bad argument to the 3D probe, or a probe block that diverged; the message names it."""


@dataclass(frozen=True)
class Probe3D:
    """Outcome of :func:`run_probe3d`.

    Attributes
    ----------
    fm_proxy : float
        FM-UE proxy, 0..66, continuous in what the patient does: the items' measured quantities
        mapped to continuous points, the rest imputed
        (:func:`~low_layer.outcomes.probe3d_score.fm_proxy_points`).
    item_total : float
        The item-scored total, 0..66: the integer items, the rest imputed
        (:func:`~low_layer.outcomes.probe3d_score.fm_proxy`); the FM-UE
        (:func:`~low_layer.outcomes.fugl_meyer.fugl_meyer_ue`) reads it.
    nihss_motor_arm : int
        NIHSS item-5 estimate, 0..4.
    items : tuple of (str, int)
        The ten scored items (:data:`~low_layer.outcomes.fm_items.SCORED_ITEMS`), 0/1/2.
    fractions : tuple of (str, float)
        What each item read (reached fraction; part D: median miss in m, extra time in s).
    scored_points : int
        0..20.
    work_area_ratio : float
        Work area with the arm unsupported over supported (Sukal et al. 2007).
    work_areas : tuple of float
        The two areas, m^2, at :data:`WORK_AREA_LOADS`.
    statuses : tuple of (str, str)
        Each block's name (placements end in ``_place``) and status (``"ok"``, ``"safety_stop"``, ``"diverged"``).
    scores : FMItemScores
        The full scoring (hold angle and drift, part D's misses and lags).
    """

    fm_proxy: float
    item_total: float
    nihss_motor_arm: int
    items: tuple[tuple[str, int], ...]
    fractions: tuple[tuple[str, float], ...]
    scored_points: int
    work_area_ratio: float
    work_areas: tuple[float, ...]
    statuses: tuple[tuple[str, str], ...]
    scores: FMItemScores

    def item(self, name: str) -> int:
        """The score of one item of :data:`~low_layer.outcomes.fm_items.SCORED_ITEMS`."""
        return self.scores.item(name)


def _exo_range(height: float, mass: float) -> NDArray[np.float64]:
    return ArmExo(block_physics(height, mass, arm=ARM).model, arm_spec(ARM)).exo_range


def item_postures(exo_range: NDArray[np.float64]) -> MappingProxyType[str, tuple[tuple[float, ...], tuple[float, ...]]]:
    """Each movement's ``(start, target)`` posture (module table), :data:`~.TARGET_MARGIN` inside ``exo_range``.

    Parameters
    ----------
    exo_range : ndarray, shape (4, 2)
        The exo's joint ranges ``[[lo, hi], ...]``, rad (``ArmExo(...).exo_range``).

    Returns
    -------
    mapping of str to (tuple, tuple)
        Start and target, each shape (4,), rad, for every name of
        :data:`~low_layer.outcomes.fm_items.MOVEMENTS`.
    """
    r = np.asarray(exo_range, dtype=np.float64)
    if r.shape != (4, 2) or not np.isfinite(r).all():
        raise Probe3DError(f"exo_range: expected a finite (4, 2) array of ranges, got shape {r.shape}")
    lo, hi = r[:, 0] + TARGET_MARGIN, r[:, 1] - TARGET_MARGIN
    side = SIDE
    ear = (0.0, hi[1], lo[2], hi[3])
    knee = (EXTENSOR_FLEXION, lo[1], hi[2], ELBOW_STRAIGHT)
    forward = (math.pi / 2, 0.0, 0.0, ELBOW_STRAIGHT)
    postures = {
        "flexor_synergy": (side, ear),
        "extensor_synergy": (ear, knee),
        "shoulder_flexion_0_90": (side, forward),
        "shoulder_abduction_0_90": (side, (0.0, hi[1], 0.0, ELBOW_STRAIGHT)),
        "shoulder_flexion_90_180": (forward, (hi[0], 0.0, 0.0, ELBOW_STRAIGHT)),
    }
    out = {k: (tuple(float(x) for x in a), tuple(float(x) for x in b)) for k, (a, b) in postures.items()}
    for name, (a, b) in out.items():
        for p in (a, b):
            if not np.all((np.array(p) >= r[:, 0]) & (np.array(p) <= r[:, 1])):
                raise Probe3DError(f"exo_range: {name}'s posture {p} lies outside it")
    return MappingProxyType(out)


@lru_cache(maxsize=8)
def coordination_targets(height: float, mass: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Part D's knee and face postures and hand positions for a body (module notes).

    Returns
    -------
    q : ndarray, shape (2, 4)
        Joint angles at the knee and at the face, rad.
    hand : ndarray, shape (2, 3)
        The hand site's positions there, m (world frame).
    """
    model = block_physics(float(height), float(mass), arm=ARM).model
    knee = shoulder_position(model) + float(height) * np.array(KNEE)
    q_knee = solve_ik(model, knee, names=("knee",), limits="exo").q[0]
    mouth = mouth_target(model, float(height))
    for ahead in np.arange(0.0, _FACE_MAX + 1e-9, _FACE_STEP):
        face = mouth + np.array([ahead, 0.0, 0.0])
        try:
            q_face = solve_ik(model, face, names=("face",), limits="exo").q[0]
        except UnreachableTargetError:
            continue
        q, hand = np.stack([q_knee, q_face]), np.stack([knee, face])
        q.setflags(write=False)
        hand.setflags(write=False)
        return q, hand
    raise Probe3DError(f"height: no face target within {_FACE_MAX} m ahead of the mouth inside the exo's ranges")


def elevation(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """The upper arm's angle from hanging, rad: ``arccos(cos(flexion) cos(abduction))`` (the Cardan sequence).

    Parameters
    ----------
    q : ndarray, shape (T, 4)
        Joint angles, rad.

    Returns
    -------
    ndarray, shape (T,)
    """
    q = np.asarray(q, dtype=np.float64)
    return np.arccos(np.clip(np.cos(q[:, 0]) * np.cos(q[:, 1]), -1.0, 1.0))


def _hand_path(q: NDArray[np.float64], height: float, mass: float) -> NDArray[np.float64]:
    """The hand site's position at every sample of ``q`` (T, 4), m, shape (T, 3)."""
    model = block_physics(height, mass, arm=ARM).model
    data = mujoco.MjData(model)
    adr = [int(model.joint(j).qposadr[0]) for j in arm_spec(ARM).human_joints]
    site = model.site("hand").id
    out = np.empty((q.shape[0], 3))
    for i, row in enumerate(q):
        data.qpos[adr] = row
        mujoco.mj_kinematics(model, data)
        out[i] = data.site_xpos[site]
    return out


def _params(patient: object) -> PatientParams:
    if isinstance(patient, str):
        if patient not in PATIENTS:
            raise Probe3DError(f"patient: unknown preset {patient!r}; known: {sorted(PATIENTS)}")
        patient = PATIENTS[patient]
    if not isinstance(patient, PatientParams):
        raise Probe3DError(f"patient: expected a preset name or PatientParams, got {type(patient).__name__}")
    return patient


class _Session:
    """Runs the probe's blocks in turn, carrying the patient's fatigue and resetting its effort."""

    def __init__(self, params: PatientParams, patient_state: PatientState, seed: int, ranges: NDArray[np.float64]):
        self.params, self.patient, self.seed, self.ranges = params, patient_state, seed, ranges
        self.joints = arm_spec(ARM).human_joints
        self.statuses: list[tuple[str, str]] = []

    def _exercise(self, targets: tuple[tuple[float, ...], ...], reach: float, hold: float, name: str) -> JointExercise:
        return JointExercise(
            targets=targets,
            ranges=tuple((float(a), float(b)) for a, b in self.ranges),
            joints=self.joints,
            reach_time=reach,
            hold_time=hold,
            name=name,
        )

    def _run(self, controller: str, strategy: str, duration: float, state: LowLevelState, ex: JointExercise):
        result = run_block(controller, strategy, self.params, duration, self.seed, state, ex, arm=ARM)
        require_scorable(result, ex.name, self.params, self.seed, Probe3DError, "the FM-UE items")
        self.seed += 1
        self.patient = result.final_state.patient
        return result

    def place_and_move(
        self, name: str, targets: tuple[tuple[float, ...], ...], reach: float, hold: float, duration: float
    ) -> BlockResult:
        """The exo places the arm at ``targets[0]`` from the side (:data:`SIDE`); then the patient moves alone."""
        start = targets[0]
        if np.allclose(start, SIDE):
            held = self._exercise((SIDE, SIDE), 0.5, PLACE_TIME, f"{name}_place")
            place = PLACE_TIME
        else:
            held = self._exercise((SIDE, start), PLACE_REACH_TIME, PLACE_TIME, f"{name}_place")
            place = PLACE_REACH_TIME + PLACE_TIME
        fresh = LowLevelState(patient=self.patient, tau_exo=np.zeros(len(self.joints)))
        placed = self._run("passive_tracking", "passive", place, fresh, held)
        self.statuses.append((f"{name}_place", placed.status))
        q0 = placed.final_state.qpos[: len(self.joints)]
        lead = reach if np.max(np.abs(q0 - np.array(start))) > LEAD_IN_TOLERANCE else 0.0
        ex = self._exercise(targets, reach, hold, name)
        state = dataclasses.replace(placed.final_state, patient=dataclasses.replace(self.patient, effort=1.0))
        result = self._run("transparent", "active", lead + duration, state, ex)
        self.statuses.append((name, result.status))
        return result


def _lead_in(result: BlockResult, duration: float) -> int:
    """Samples of the lead-in at the start of ``result`` (its trace is ``duration`` s plus the lead-in)."""
    fs = 1.0 / float(result.trace.time[1] - result.trace.time[0])
    return max(result.trace.time.shape[0] - round(duration * fs), 0)


def run_probe3d(patient: str | PatientParams, state: LowLevelState | None = None, seed: int = 0) -> Probe3D:
    """Run the 3D arm's unassisted probe on ``patient`` and score it.

    Parameters
    ----------
    patient : str or PatientParams
        A preset name or the patient's (possibly recovered) parameters.
    state : LowLevelState, optional
        Where the patient is, from a block on ``arm4``: its fatigue carries into the probe; its effort
        is reset to 1 before each block; the arm is placed at each movement's start whatever the pose.
    seed : int
        Seed of the motor noise: the blocks use ``seed``, ``seed + 1``, ... in turn; the work-area
        test uses ``seed``.

    Returns
    -------
    Probe3D

    Raises
    ------
    Probe3DError
        A bad argument, or a block diverged (the message names the block, when and why; the probe
        stops there).
    """
    params = _params(patient)
    if state is not None and not isinstance(state, LowLevelState):
        raise Probe3DError(f"state: expected LowLevelState or None, got {type(state).__name__}")
    n = len(arm_spec(ARM).human_joints)
    if state is not None and state.patient.n_joints != n:
        raise Probe3DError(f"state: a state of {state.patient.n_joints} joints, arm {ARM!r} has {n}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise Probe3DError(f"seed: must be a non-negative int, got {seed!r}")
    h, m = float(params.body_height), float(params.body_mass)
    ranges = _exo_range(h, m)
    told = dataclasses.replace(PatientState.fresh(n) if state is None else state.patient, effort=1.0)
    session = _Session(params, told, int(seed), ranges)
    movements: dict[str, MovementTrace] = {}
    fs = 0.0
    for name, (start, target) in item_postures(ranges).items():
        duration = REACH_TIME + HOLD_TIME
        r = session.place_and_move(name, (start, target), REACH_TIME, HOLD_TIME, duration)
        fs = 1.0 / float(r.trace.time[1] - r.trace.time[0])
        movements[name] = MovementTrace(r.trace.q[_lead_in(r, duration) :], np.array(start), np.array(target))

    q_d, hand_d = coordination_targets(h, m)
    segments = 2 * D_REPETITIONS
    d_duration = segments * (D_REACH_TIME + D_HOLD_TIME)
    knee, face = (tuple(float(x) for x in row) for row in q_d)
    r = session.place_and_move("coordination", (knee, face), D_REACH_TIME, D_HOLD_TIME, d_duration)
    skip = _lead_in(r, d_duration)
    q_path = r.trace.q[skip:]
    starts = np.round(np.arange(segments) * (D_REACH_TIME + D_HOLD_TIME) * fs).astype(np.intp)
    coordination = CoordinationTrace(
        hand=_hand_path(q_path, h, m),
        targets=np.array([hand_d[(k + 1) % 2] for k in range(segments)]),
        aimed=np.arange(segments) % 2 == 0,
        starts=starts,
        reach_time=D_REACH_TIME,
        fs=fs,
    )

    r = session.place_and_move("nihss_hold", (HOLD_POSE, HOLD_POSE), 0.5, HOLD_TIME_NIHSS, 0.5 + HOLD_TIME_NIHSS)
    hold = elevation(r.trace.q[-round(HOLD_TIME_NIHSS * fs) :])
    scores = score_fm_items(movements, coordination, hold, float(elevation(np.array([HOLD_POSE]))[0]), fs)

    area = run_work_area_test(params, WORK_AREA_LOADS, int(seed))
    return Probe3D(
        fm_proxy=scores.fm_proxy,
        item_total=scores.item_total,
        nihss_motor_arm=scores.nihss_motor_arm,
        items=scores.items,
        fractions=scores.fractions,
        scored_points=scores.scored_points,
        work_area_ratio=float(area.ratios[-1]),
        work_areas=tuple(float(a) for a in area.areas),
        statuses=tuple(session.statuses),
        scores=scores,
    )


#: Short column labels of the printed table, one per item of ``SCORED_ITEMS``.
_LABELS: Final = ("abd", "ext", "elb", "add", "ext", "fl90", "ab90", "fl180", "dys", "time")


def main() -> None:
    """Print the item scores, item total, continuous proxy, NIHSS 5 and work-area ratio of the presets at seed 0.

    The last column is the planar arm's probe proxy (:func:`low_layer.probe.run_probe`) for comparison.
    """
    groups = "A.II flexor | A.II ext | A.III | A.IV | D"
    print(
        f"3D probe (arm4), seed 0: FM-UE items 0/1/2 ({groups}), item total and continuous proxy 0-66, "
        "NIHSS 5, work area unsupported/supported"
    )
    head = " ".join(f"{x:>5s}" for x in _LABELS)
    print(
        f"  {'patient':10s} {head} {'pts':>4s} {'items':>6s} {'fm_proxy':>8s} {'nihss':>5s} {'area':>6s} {'planar':>6s}"
    )
    probes = {name: run_probe3d(name, seed=0) for name in ("mild", "moderate", "severe")}
    for name, p in probes.items():
        cells = " ".join(f"{s:5d}" for _, s in p.items)
        planar = run_probe(name, seed=0).fm_proxy
        print(
            f"  {name:10s} {cells} {p.scored_points:4d} {p.item_total:6.1f} {p.fm_proxy:8.1f} {p.nihss_motor_arm:5d} "
            f"{p.work_area_ratio:6.3f} {planar:6.1f}"
        )
    print("  what the items read: reached fraction (A), median miss at the face in m and extra time in s (D):")
    for name, p in probes.items():
        print(f"  {name:10s} " + " ".join(f"{v:5.2f}" for _, v in p.fractions))
    print("  their continuous points 0..2 (the proxy's):")
    for name, p in probes.items():
        print(f"  {name:10s} " + " ".join(f"{v:5.2f}" for _, v in p.scores.points))
    print("  first fault of A III / A IV (flexion 0-90, abduction 0-90, flexion 90-180) and blocks not ok:")
    for name, p in probes.items():
        faults = ", ".join(f or "none" for _, f in p.scores.faults)
        odd = ", ".join(f"{b} {s}" for b, s in p.statuses if s != "ok") or "all ok"
        print(f"  {name:10s} {faults}; {odd}")


if __name__ == "__main__":
    main()
