"""The Sukal et al. (2007) work-area test on arm4: the direction of the abduction-load effect and the synergy's part."""

from __future__ import annotations

import numpy as np
import pytest

from low_layer.patient import PATIENTS
from low_layer.work_area_test import SWEEP_ANGLES, WorkAreaTestError, hand_path, run_work_area_test, sweep_exercise


@pytest.fixture(scope="module")
def tests():
    severe = PATIENTS["severe"]
    return {
        "mild": run_work_area_test("mild", loads=(0.0, 1.0)),
        "severe": run_work_area_test(severe, loads=(0.0, 0.5, 1.0)),
        "severe_no_synergy": run_work_area_test(severe.replace(synergy_coupling=0.0), loads=(0.0, 0.5, 1.0)),
    }


def test_the_load_shrinks_a_severe_arm_more_than_a_mild_one(tests):
    mild, severe = tests["mild"].ratios[1], tests["severe"].ratios[-1]
    assert all(b.status == "ok" for t in tests.values() for b in t.blocks)
    assert severe < mild < 1.0
    assert mild > 0.95  # a mild arm lifts its own weight and keeps its area (Sukal et al. 2007's controls)
    assert severe < 0.7  # about a third (0.32 at the default seed): README of low_layer/patient, "Flexion synergy"


def test_the_synergy_takes_work_area_beyond_weakness(tests):
    with_synergy, without = tests["severe"], tests["severe_no_synergy"]
    # at half the arm's weight, which a severe arm still holds, the synergy costs the area (0.89 against
    # 0.99 at the default seed); at the whole weight the arm sags with or without it (weakness)
    assert with_synergy.ratios[1] < without.ratios[1] - 0.03
    assert with_synergy.ratios[2] < without.ratios[2]
    # the coupling costs more area when the patient lifts the arm than when the exo carries it
    assert with_synergy.areas[1] / without.areas[1] < with_synergy.areas[0] / without.areas[0]


def test_the_sweep_visits_its_targets_and_the_hand_path_is_the_model_s(tests):
    ex = sweep_exercise()
    assert ex.n_joints == 4 and len(ex.targets) == 2 * len(SWEEP_ANGLES)
    block = tests["mild"].blocks[0]
    path = hand_path(block)
    assert path.shape[1] == 3 and np.isfinite(path).all() and len(path) > 100


def test_bad_arguments_name_themselves():
    with pytest.raises(WorkAreaTestError, match="loads"):
        run_work_area_test("mild", loads=(0.0, 1.5))
    with pytest.raises(WorkAreaTestError, match="patient: unknown preset 'nobody'"):
        run_work_area_test("nobody")
