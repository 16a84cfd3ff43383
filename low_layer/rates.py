"""The block's rates: physics, controller, patient, trace and poses, and the physics steps per control period.

Rates (why they are faithful)
-----------------------------
- **Physics: 1 kHz, Euler** (``timestep`` 1 ms in the MJCF). The fastest mode of the model, the arm
  against the exo through the cuffs, is about 75 rad/s (12 Hz, damping ratio 0.5; from
  ``mjd_transitionFD``), so ``|s| dt`` = 0.08. The timestep study (``benchmarks/bench_timestep.py``,
  table in ``assets/arm_exo/README.md``) keeps 20 s blocks within 0.07 deg RMS and 3 % peak
  interaction torque of a 0.25 ms RK4 reference with every rating unchanged; ``implicitfast`` at
  1 ms is 0.95 deg off. Other timesteps and integrators: :func:`low_layer.physics.block_physics`.
- **Controllers: 200 Hz** (:data:`CONTROL_DT` = 5 ms, ``mj_step`` five times in between, torque
  held). The assistance loops are slow by design (impedance 1 Hz, tracking 2.5 Hz, far below the
  100 Hz Nyquist rate) and every gain set is checked for stability *as sampled at 5 ms with a
  zero-order hold* on the exo-cuff-arm chain (:mod:`low_layer.controllers.design`). Real exos close
  their current loops at 1-10 kHz and their outer loops at ~1 kHz (ARMin, ANYexo); the motor's
  current loop is taken as ideal here, and the outer loop's 2.5 ms mean hold delay costs less than
  5 deg of phase at 5 Hz.
- **Patient: 100 Hz** (:data:`PATIENT_DT` = 10 ms, torque held between updates). Voluntary human
  motor control has a bandwidth below ~10 Hz; muscle activation itself filters commands with a
  time constant of ~30-50 ms; the stretch-reflex latency (30-50 ms) is resolved in 10 ms steps
  (40 ms = 4 steps). Faster updates would change nothing a muscle can produce.
- **Trace: the control rate** (200 Hz); **body poses: 50 Hz** (:data:`POSE_DT`), enough for 3D
  playback. MuJoCo's warning counters are read every :data:`WARN_EVERY` control periods (100 ms).
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CONTROL_DT",
    "MAX_DURATION",
    "PATIENT_DT",
    "PATIENT_EVERY",
    "POSE_DT",
    "POSE_EVERY",
    "WARN_EVERY",
    "physics_steps",
]

#: Controller period, s (200 Hz).
CONTROL_DT: Final = 0.005
#: Patient model period, s (100 Hz); a multiple of :data:`CONTROL_DT`.
PATIENT_DT: Final = 0.010
#: Body-pose sampling period for 3D logging, s (50 Hz); a multiple of :data:`CONTROL_DT`.
POSE_DT: Final = 0.020
#: Longest block accepted, s.
MAX_DURATION: Final = 3600.0

#: Control periods per patient update.
PATIENT_EVERY: Final = round(PATIENT_DT / CONTROL_DT)
#: Control periods per pose sample.
POSE_EVERY: Final = round(POSE_DT / CONTROL_DT)
#: Control periods per check of MuJoCo's warnings.
WARN_EVERY: Final = 20


def physics_steps(n: int, timestep: float, start: int = 0) -> NDArray[np.intp]:
    """Physics steps after each of the control steps ``start .. start + n - 1``, shape (n,).

    Control step ``k`` happens at ``k CONTROL_DT``; the physics advances to the last step of
    ``timestep`` not after the next control instant, ``floor((k + 1) CONTROL_DT / timestep)``. When
    the timestep divides the control period (1 ms: 5 steps each) every period gets the same count;
    otherwise (2 ms, 4 ms) the counts alternate so that the controller and the patient stay at
    200 Hz and 100 Hz on average, with a hold jitter of at most one physics step.
    """
    edges = np.floor(np.arange(start, start + n + 1) * (CONTROL_DT / timestep) + 1e-9).astype(np.intp)
    return np.diff(edges)
