"""The batched block runner gives, for every job, exactly what ``run_block`` gives for it alone."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numba import njit

from low_layer import BlockResult, LowLevelState, run_block
from low_layer.batch import BlockJob, run_blocks
from low_layer.controllers import ControllerState, SafetyLimits
from low_layer.controllers.assist_as_needed import AssistAsNeededParams
from low_layer.controllers.resistive import ResistiveParams
from low_layer.exercise import Exercise
from low_layer.patient import PATIENTS, sample_cohort
from low_layer.results import BlockError


def _alone(job: BlockJob) -> BlockResult:
    return run_block(**{f.name: getattr(job, f.name) for f in dataclasses.fields(job)})


def _same_arrays(a: object, b: object, where: str) -> None:
    """Every field of two frozen dataclasses equal (arrays by value and shape, others by ``==``)."""
    assert type(a) is type(b), where
    for f in dataclasses.fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.shape == y.shape and x.dtype == y.dtype, f"{where}.{f.name}: {x.shape} vs {y.shape}"
            assert np.array_equal(x, y, equal_nan=True), f"{where}.{f.name}: max diff {np.nanmax(np.abs(x - y))}"
        elif dataclasses.is_dataclass(x):
            _same_arrays(x, y, f"{where}.{f.name}")
        else:
            assert x == y, f"{where}.{f.name}: {x!r} vs {y!r}"


def _same(alone: BlockResult, batched: BlockResult, where: str) -> None:
    for name in ("controller", "strategy", "patient", "seed", "duration", "status", "events", "metrics"):
        assert getattr(alone, name) == getattr(batched, name), f"{where}.{name}"
    _same_arrays(alone.trace, batched.trace, f"{where}.trace")
    fa, fb = alone.final_state, batched.final_state
    _same_arrays(fa.patient, fb.patient, f"{where}.final_state.patient")
    assert fa.controller == fb.controller and fa.memory == fb.memory, where
    for name in ("qpos", "qvel", "tau_exo"):
        assert np.array_equal(getattr(fa, name), getattr(fb, name)), f"{where}.final_state.{name}"


def _mixed_jobs() -> list[BlockJob]:
    """Every controller and strategy, the presets and sampled patients (other bodies), several lengths,
    carried-over states, custom parameters, a safety stop, two divergences (at once and after a safety stop),
    per-repetition slacking, a motor-noise floor, reflex delay lines of other lengths (and none)."""
    moderate = PATIENTS["moderate"]
    cohort = sample_cohort(moderate, 2, np.random.default_rng(5))
    tall = dataclasses.replace(PATIENTS["mild"], name="tall", body_height=1.92, body_mass=94.0)
    per_rep = dataclasses.replace(moderate, name="per_rep", slacking_mode="per_repetition")
    floored = dataclasses.replace(PATIENTS["severe"], name="floored", noise_floor=0.05)
    quick = dataclasses.replace(moderate, name="quick_reflex", reflex_delay=0.03)  # delay lines of other lengths
    instant = dataclasses.replace(PATIENTS["severe"], name="instant_reflex", reflex_delay=0.0)
    previous = run_block("assist_as_needed", "active", "moderate", duration=1.3, seed=9)
    beyond = Exercise(targets=((0.3, 1.4), (0.3, 2.4)), reach_time=1.0, hold_time=0.5)  # exo elbow stops at 2.09
    wild = LowLevelState(qpos=np.array([0.3, 1.4, 0.3, 1.4]), qvel=np.array([500.0, -500.0, 0.0, 0.0]))
    full_support = LowLevelState(controller=ControllerState("assist_as_needed", 1.0))
    fast = LowLevelState(qpos=np.array([0.3, 1.4, 0.3, 1.4]), qvel=np.array([40.0, -40.0, 40.0, -40.0]))
    jobs = [
        BlockJob("assist_as_needed", "active", "moderate", 2.0, 0),
        BlockJob("transparent", "passive", "severe", 1.5, 1),
        BlockJob("passive_tracking", "guarded", "mild", 1.0, 2),
        BlockJob("resistive", "compensatory", "moderate", 0.7, 3),
        BlockJob("assist_as_needed", "compensatory", cohort[0], 1.2, 4),
        BlockJob("resistive", "active", cohort[1], 1.0, 5, controller_params=ResistiveParams(damping=(6.0, 1.0))),
        BlockJob("passive_tracking", "active", tall, 1.1, 6),
        BlockJob("assist_as_needed", "active", per_rep, 2.5, 7, state=full_support),
        BlockJob("transparent", "active", floored, 1.0, 8),
        BlockJob("resistive", "active", quick, 1.4, 17),
        BlockJob("assist_as_needed", "active", instant, 1.4, 18),
        BlockJob("assist_as_needed", "guarded", "moderate", 1.6, 10, state=previous.final_state),
        BlockJob("resistive", "passive", "moderate", 0.9, 11, state=previous.final_state),
        BlockJob("passive_tracking", "passive", "moderate", 3.0, 12, exercise=beyond),
        BlockJob("passive_tracking", "active", "moderate", 1.0, 13, state=wild),
        BlockJob("transparent", "active", "moderate", 1.0, 14, state=fast),
        BlockJob("assist_as_needed", "active", "mild", 1.0, 15, safety=SafetyLimits(max_interaction=(0.5, 0.5))),
        BlockJob(
            "assist_as_needed", "passive", "severe", 0.5, 16, controller_params=AssistAsNeededParams(deadband=0.01)
        ),
    ]  # fmt: skip
    return jobs


def test_mixed_batch_is_identical_to_each_block_alone() -> None:
    jobs = _mixed_jobs()
    batched = run_blocks(jobs)
    assert len(batched) == len(jobs)
    statuses = [r.status for r in batched]
    assert statuses.count("diverged") == 2 and statuses.count("safety_stop") >= 2, statuses
    for i, (job, res) in enumerate(zip(jobs, batched, strict=True)):
        _same(_alone(job), res, f"jobs[{i}]")


def test_interleaved_controllers_that_all_run_to_the_end() -> None:
    """Jobs are stepped sorted by controller; with nothing dropping out, rows map back to their jobs."""
    jobs = [
        BlockJob(c, s, p, 1.0, seed)
        for seed, (c, s, p) in enumerate(
            [
                ("passive_tracking", "passive", "mild"),
                ("assist_as_needed", "active", "moderate"),
                ("transparent", "active", "severe"),
                ("assist_as_needed", "guarded", "mild"),
                ("resistive", "active", "moderate"),
                ("passive_tracking", "active", "severe"),
            ]
        )
    ]
    batched = run_blocks(jobs)
    assert all(r.status == "ok" for r in batched)
    for i, (job, res) in enumerate(zip(jobs, batched, strict=True)):
        _same(_alone(job), res, f"jobs[{i}]")


def test_a_batch_of_one_and_repeated_jobs() -> None:
    job = BlockJob("assist_as_needed", "active", "severe", 1.0, 21)
    (one,) = run_blocks([job])
    twice = run_blocks([job, job])
    _same(_alone(job), one, "one")
    _same(one, twice[0], "twice[0]")
    _same(one, twice[1], "twice[1]")


def test_blocks_chain_through_their_final_states() -> None:
    first = run_blocks([BlockJob("assist_as_needed", "active", "moderate", 1.0, s) for s in range(3)])
    second = run_blocks(
        [
            BlockJob("passive_tracking", "passive", "moderate", 0.8, 10 + s, state=r.final_state)
            for s, r in enumerate(first)
        ]
    )
    for s, r in enumerate(second):
        _same(
            _alone(BlockJob("passive_tracking", "passive", "moderate", 0.8, 10 + s, state=first[s].final_state)),
            r,
            f"{s}",
        )


@njit
def _compiled_transcendentals(x: np.ndarray) -> np.ndarray:
    out = np.empty((3, x.shape[0]))
    for i in range(x.shape[0]):
        out[0, i], out[1, i], out[2, i] = math.sin(x[i]), math.cos(x[i]), math.tanh(x[i])
    return out


def test_compiled_transcendentals_round_as_pythons_math() -> None:
    """The compiled formulas take sin, cos and tanh from the C library, as Python's math does."""
    x = np.random.default_rng(0).uniform(-8.0, 8.0, 20_000)
    got = _compiled_transcendentals(x)
    for row, f in zip(got, (math.sin, math.cos, math.tanh), strict=True):
        assert np.array_equal(row, np.array([f(v) for v in x.tolist()]))


def test_empty_and_bad_jobs() -> None:
    assert run_blocks([]) == []
    with pytest.raises(BlockError, match=r"jobs\[1\]: expected BlockJob, got dict"):
        run_blocks([BlockJob(duration=0.1), {"controller": "transparent"}])  # type: ignore[list-item]
    with pytest.raises(BlockError, match=r"jobs\[0\]: duration"):
        run_blocks([BlockJob(duration=-1.0)])
    with pytest.raises(ValueError, match=r"jobs\[0\]: .*turbo"):
        run_blocks([BlockJob("turbo")])
    with pytest.raises(BlockError, match="jobs: expected a sequence of BlockJob"):
        run_blocks(BlockJob())  # type: ignore[arg-type]
