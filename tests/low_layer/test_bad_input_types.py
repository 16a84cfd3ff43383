"""Inputs of the wrong type end in the project's own error naming the parameter, never a bare
TypeError/ValueError/AttributeError from inside numpy or Python; numpy and Python numbers still pass.
"""  # noqa: D205

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from low_layer.block import rest, run_block
from low_layer.controllers import ControllerState
from low_layer.controllers.base import ControllerError, spread
from low_layer.controllers.resistive import ResistiveParams
from low_layer.controllers.safety import SafetyLimits
from low_layer.exercise import ARM4_EXERCISE, DEFAULT_EXERCISE, Exercise, ExerciseError
from low_layer.patient.state import PatientError, PatientState
from low_layer.results import BlockError, LowLevelState

TARGETS = ((0.3, 1.4), (1.1, 0.3))


@pytest.mark.parametrize("field", ["reach_time", "hold_time"])
@pytest.mark.parametrize("value", ["1", None, True, [1.0]])
def test_exercise_times_of_the_wrong_type(field: str, value: object) -> None:
    with pytest.raises(ExerciseError, match=f"^{field}: must be a finite number"):
        Exercise(TARGETS, **{field: value})  # type: ignore[arg-type]
    with pytest.raises(ExerciseError, match=f"^{field}: must be a finite number"):
        dataclasses.replace(ARM4_EXERCISE, **{field: value})


def test_exercise_times_accept_numpy_and_int() -> None:
    ex = Exercise(TARGETS, reach_time=np.float64(1.5), hold_time=np.int64(0))
    assert ex.segment_time == 1.5
    assert Exercise(TARGETS, reach_time=2, hold_time=1).segment_time == 3
    assert dataclasses.replace(DEFAULT_EXERCISE, reach_time=np.float32(1.5)).reach_time == 1.5


@pytest.mark.parametrize("value", [3.0, (), "12", None, {1.0, 2.0}, np.array(3.0)])
def test_resistive_damping_not_a_sequence_of_numbers(value: object) -> None:
    with pytest.raises(ControllerError, match=r"^damping: expected a \(shoulder, elbow\) pair"):
        ResistiveParams(damping=value)  # type: ignore[arg-type]


def test_resistive_damping_bad_element_is_named() -> None:
    with pytest.raises(ControllerError, match=r"^damping\[1\]: must be a number"):
        ResistiveParams(damping=(1.0, "2"))  # type: ignore[arg-type]
    with pytest.raises(ControllerError, match=r"^damping\[0\]: must be a number"):
        ResistiveParams(damping=(True, 2.0))


def test_resistive_damping_accepts_lists_arrays_and_numpy_numbers() -> None:
    ResistiveParams(damping=[1, 2])  # type: ignore[arg-type]
    ResistiveParams(damping=np.array([1.0, 2.0, 3.0, 4.0]))  # type: ignore[arg-type]
    ResistiveParams(damping=(np.float64(1.0), np.int64(2)))


@pytest.mark.parametrize("value", [40.0, (), "40", None])
def test_safety_max_interaction_not_a_sequence_of_numbers(value: object) -> None:
    with pytest.raises(ControllerError, match=r"^max_interaction: expected a \(shoulder, elbow\) pair"):
        SafetyLimits(max_interaction=value)  # type: ignore[arg-type]


def test_spread_names_the_parameter_and_the_joints() -> None:
    with pytest.raises(
        ControllerError, match=r"^ResistiveParams\.damping: expected 4 values \(one per joint: a, b, c, d\)"
    ):
        spread((1.0, 2.0, 3.0), (0, 0, 0, 1), "ResistiveParams.damping", ("a", "b", "c", "d"))
    with pytest.raises(ControllerError, match=r"^x: expected 2 values"):
        spread(3.0, (0, 1), "x")  # type: ignore[arg-type]


def test_run_block_wrong_damping_length_names_the_field() -> None:
    with pytest.raises(
        ControllerError, match=r"^ResistiveParams\.damping: expected 4 values \(one per joint: shoulder_flex"
    ):
        run_block("resistive", arm="arm4", duration=0.1, controller_params=ResistiveParams(damping=(1, 2, 3)))


def test_run_block_wrong_max_interaction_length_names_the_field() -> None:
    with pytest.raises(ControllerError, match=r"^SafetyLimits\.max_interaction: expected 4 values"):
        run_block("resistive", arm="arm4", duration=0.1, safety=SafetyLimits(max_interaction=(40.0, 30.0, 20.0)))


@pytest.mark.parametrize("value", [0.5, "ab", {0.5}])
def test_controller_state_levels_not_a_sequence(value: object) -> None:
    with pytest.raises(ControllerError, match="^levels: expected one value in"):
        ControllerState(levels=value)  # type: ignore[arg-type]


@pytest.mark.parametrize("field", ["qpos", "qvel", "tau_exo"])
@pytest.mark.parametrize("value", [["a"] * 8, [[1.0, 2.0], [3.0]], object()])
def test_low_level_state_vectors_not_numeric(field: str, value: object) -> None:
    with pytest.raises(BlockError, match=f"^state.{field}: expected a vector"):
        LowLevelState(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize("value", ["1", None, True, [1.0]])
def test_patient_state_effort_not_a_number(value: object) -> None:
    with pytest.raises(PatientError, match="^effort: must be a number in"):
        PatientState(effort=value)  # type: ignore[arg-type]


@pytest.mark.parametrize("value", ["1", None, True, [1.0]])
def test_patient_state_time_not_a_number(value: object) -> None:
    with pytest.raises(PatientError, match="^time: must be a finite number"):
        PatientState(time=value)  # type: ignore[arg-type]


def test_patient_state_accepts_numpy_and_int() -> None:
    s = PatientState(effort=np.float64(0.5), time=np.int64(3))
    assert s.effort == 0.5 and s.time == 3
    assert PatientState(effort=1, time=0).effort == 1.0


@pytest.mark.parametrize("state", [None, "state", PatientState()])
def test_rest_state_not_a_low_level_state(state: object) -> None:
    with pytest.raises(BlockError, match="^state: expected LowLevelState"):
        rest(state, 10, arm="arm4")  # type: ignore[arg-type]
