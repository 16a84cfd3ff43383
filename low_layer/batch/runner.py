"""Many blocks stepped together: :func:`~.run_blocks` gives what :func:`~.block.run_block` gives for each.

MuJoCo steps one ``MjData`` at a time, and the block loop feeds back into the physics every
control period (5 ms), so each block keeps its own ``MjData`` (and model, for its body). The batch
is run by the same driver and compiled loop as a single block (:func:`low_layer.stepping.simulate`,
:mod:`low_layer.loop`): every block's control periods, ``mj_step`` included, run in compiled code,
the Python driver returning only every 100 ms (MuJoCo's warning counters, safety-stop and
divergence messages). What a batch saves is the Python work per call and per chunk; a block's
numbers do not depend on what it runs with. ``mujoco.rollout`` does not fit: it plays open-loop
controls, and returns neither ``qfrc_passive`` (the cuff torque sensing), nor body poses, nor
MuJoCo's warning counters.

Per block: the arguments are checked by :func:`~low_layer.block.check_block_args` and the block set
up by :func:`~low_layer.stepping.setup_block`. Blocks of different lengths, patients, bodies,
controllers, strategies, seeds and arms mix freely (the blocks of each arm step together); a block
that finishes or diverges drops out (a safety stop keeps running, ramped to transparent, as in
``run_block``).

``benchmarks/bench_batch.py`` measures the wall time per block against bare ``mj_step`` of the
same blocks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..block import check_block_args
from ..controllers import ControllerParams, SafetyLimits
from ..exercise import Exercise, JointExercise
from ..model import DEFAULT_ARM
from ..patient import PatientParams, Strategy
from ..physics import block_physics
from ..results import BlockError, BlockResult, LowLevelState
from ..stepping import BlockSetup, setup_block, simulate

__all__ = ["BlockJob", "run_blocks"]


@dataclass(frozen=True)
class BlockJob:
    """One block to run: :func:`~low_layer.block.run_block`'s arguments (same names and defaults).

    Attributes
    ----------
    controller : str
    strategy : str or Strategy
    patient : str or PatientParams
    duration : float
        s, in (0, 3600].
    seed : int
    state : LowLevelState, optional
    exercise : Exercise or JointExercise, optional
    controller_params : ControllerParams, optional
    safety : SafetyLimits, optional
    arm : str
        A name in :data:`low_layer.model.ARMS` (default the planar arm).
    """

    controller: str = "assist_as_needed"
    strategy: str | Strategy = "active"
    patient: str | PatientParams = "moderate"
    duration: float = 20.0
    seed: int = 0
    state: LowLevelState | None = None
    exercise: Exercise | JointExercise | None = None
    controller_params: ControllerParams | None = None
    safety: SafetyLimits | None = None
    arm: str = DEFAULT_ARM


def _set_up(i: int, job: object) -> BlockSetup:
    """Job ``i`` checked and set up (an error names the job)."""
    if not isinstance(job, BlockJob):
        raise BlockError(f"jobs[{i}]: expected BlockJob, got {type(job).__name__}")
    try:
        j = job
        name, strat, params, exercise = check_block_args(
            j.controller, j.strategy, j.patient, j.duration, j.seed, j.state, j.exercise, j.safety, j.arm
        )
        physics = block_physics(float(params.body_height), float(params.body_mass), arm=job.arm)
        return setup_block(
            name, strat, params, job.duration, job.seed, job.state, exercise, job.controller_params, job.safety, physics
        )
    except ValueError as err:  # the same error class, saying which job
        raise type(err)(f"jobs[{i}]: {err}") from None


def run_blocks(jobs: Sequence[BlockJob]) -> list[BlockResult]:
    """Simulate many independent blocks together; the result of each is that of ``run_block`` alone.

    Parameters
    ----------
    jobs : sequence of BlockJob
        The blocks, in any mix of controllers, strategies, patients (and bodies), durations, seeds,
        carried-over states, exercises, controller parameters and safety limits.

    Returns
    -------
    list of BlockResult
        In the order of ``jobs``; ``run_blocks(jobs)[i]`` equals ``run_block(**fields of jobs[i])``
        (every trace array, metric, event and final-state field; ``tests/low_layer/test_batch.py``).

    Raises
    ------
    ValueError
        As :func:`~low_layer.block.run_block` for a bad job, its message starting ``jobs[i]:``.

    Examples
    --------
    >>> a, b = run_blocks([BlockJob("transparent", duration=1.0), BlockJob("resistive", seed=3, duration=0.5)])
    >>> a.status, b.seed
    ('ok', 3)
    """
    if isinstance(jobs, BlockJob) or not isinstance(jobs, Sequence):
        raise BlockError(f"jobs: expected a sequence of BlockJob, got {type(jobs).__name__}")
    setups = [_set_up(i, job) for i, job in enumerate(jobs)]
    arms = [s.arm.spec.name for s in setups]
    if len(set(arms)) <= 1:
        return simulate(setups)
    # arms of different joint counts step apart (the compiled loop runs one joint layout); order kept
    results: list[BlockResult | None] = [None] * len(setups)
    for name in dict.fromkeys(arms):
        rows = [i for i, a in enumerate(arms) if a == name]
        for i, r in zip(rows, simulate([setups[i] for i in rows]), strict=True):
            results[i] = r
    return [r for r in results if r is not None]
