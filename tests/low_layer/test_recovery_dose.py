"""The practice dose read from real blocks: what each field measures, scaling, and bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from low_layer import run_block
from low_layer.exercise import DEFAULT_EXERCISE
from low_layer.patient.recovery.dose import block_signals, practice_from_block
from low_layer.patient.recovery.params import RecoveryError


@pytest.fixture(scope="module")
def blocks() -> dict[str, object]:
    return {
        "free": run_block("transparent", "active", "mild", duration=6.0, seed=0),
        "limp": run_block("passive_tracking", "passive", "mild", duration=6.0, seed=0),
        "helped": run_block("passive_tracking", "active", "mild", duration=6.0, seed=0),
    }


def test_fields_measure_what_they_say(blocks: dict) -> None:
    free, limp, helped = (practice_from_block(blocks[k]) for k in ("free", "limp", "helped"))
    # 6 s of the default exercise: reaches start at 0, 2 and 4 s
    expected_reps = int(np.ceil(6.0 / DEFAULT_EXERCISE.segment_time))
    assert free.repetitions.tolist() == [expected_reps] * 2
    assert np.all(free.share > 0.95) and np.all(free.progress > 0.8)  # the patient moved the arm alone
    np.testing.assert_array_equal(limp.share, 0.0)  # no voluntary work at all
    assert np.all(limp.progress > 0.8)  # although the robot moved the arm along the reference
    assert limp.active_time == 0.0 and np.all(limp.active_repetitions == 0.0)
    assert np.all(helped.share < free.share) and np.all(helped.cuff_work > free.cuff_work)
    assert helped.tracking_error[0] < 0.5 * free.tracking_error[0]  # the robot removes the shoulder error
    assert helped.assistance == pytest.approx(1.0) and free.assistance == 0.0
    tr = blocks["free"].trace
    np.testing.assert_allclose(free.tracking_error, np.sqrt(np.mean((tr.q - tr.q_ref) ** 2, axis=0)))
    np.testing.assert_allclose(free.mean_fatigue, tr.fatigue[:, :, 2].mean(axis=0))
    dt = tr.time[1] - tr.time[0]
    np.testing.assert_allclose(free.patient_work, np.maximum(tr.tau_voluntary * tr.dq, 0).sum(axis=0) * dt)


def test_represents_scales_amounts_not_rates(blocks: dict) -> None:
    one, many = practice_from_block(blocks["free"]), practice_from_block(blocks["free"], represents=600.0)
    factor = 600.0 / 6.0
    np.testing.assert_allclose(many.repetitions, factor * one.repetitions)
    np.testing.assert_allclose(many.patient_work, factor * one.patient_work)
    assert many.active_time == pytest.approx(factor * one.active_time)
    assert many.duration == pytest.approx(600.0)
    for name in ("share", "progress", "tracking_error", "mean_fatigue"):
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name))


def test_dose_is_deterministic_and_reads_one_adaptation_point(blocks: dict) -> None:
    r = blocks["helped"]
    assert practice_from_block(r) == practice_from_block(r)
    sig = block_signals(r)
    assert sig.q.shape == sig.tau_interaction.shape == sig.fatigued.shape
    assert sig.duration == pytest.approx(6.0)


def test_bad_input_is_named(blocks: dict) -> None:
    with pytest.raises(RecoveryError, match="represents: expected a finite number of seconds > 0"):
        practice_from_block(blocks["free"], represents=0.0)
    with pytest.raises(RecoveryError, match="represents"):
        practice_from_block(blocks["free"], represents=float("nan"))
    with pytest.raises(RecoveryError, match="result: not a block result"):
        practice_from_block("block")  # type: ignore[arg-type]
    broken = dataclasses.replace(blocks["free"], trace=None)
    with pytest.raises(RecoveryError, match="result: not a block result"):
        practice_from_block(broken)
