"""A probe block that diverges stops the probe with a one-line error naming it; safety stops are scored."""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

import low_layer.probe as probe_module
from low_layer.errors import LowLayerError
from low_layer.patient import PATIENTS, PatientParams
from low_layer.probe import ProbeError, run_probe
from low_layer.probe3d import Probe3DError, run_probe3d
from low_layer.results import BlockEvent

SPASTIC = dataclasses.replace(PATIENTS["severe"], modified_ashworth=4, spasticity_scale=100.0)
SPASTIC_10 = dataclasses.replace(PATIENTS["severe"], modified_ashworth=4, spasticity_scale=10.0)
NOISY = PatientParams(noise_floor=1e300, noise_time_constant=1e300)


@pytest.fixture
def quiet_log(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run in ``tmp_path``: MuJoCo appends its warnings to ``MUJOCO_LOG.TXT`` in the working directory."""
    monkeypatch.chdir(tmp_path)


def _one_line(exc: pytest.ExceptionInfo) -> str:
    msg = str(exc.value)
    assert "\n" not in msg
    assert isinstance(exc.value, LowLayerError) and isinstance(exc.value, ValueError)
    return msg


def _one_line_of(cls: type, fn, *args, **kwargs) -> str:
    with pytest.raises(cls) as exc:
        fn(*args, **kwargs)
    return _one_line(exc)


def test_3d_probe_names_the_placement_that_diverges_at_its_first_step() -> None:
    # was: IndexError in run_probe3d (a one-sample trace has no sampling interval)
    with pytest.raises(Probe3DError) as exc:
        run_probe3d(SPASTIC)
    msg = _one_line(exc)
    assert re.fullmatch(
        r"probe block 'flexor_synergy_place' of patient 'severe' \(seed 0\) diverged at t = 0\.005 s "
        r"\(joint speed [0-9.]+ rad/s exceeds 50\.0 rad/s\): cannot score the FM-UE items",
        msg,
    ), msg


def test_3d_probe_stops_at_the_first_diverged_block(monkeypatch: pytest.MonkeyPatch) -> None:
    # was: FMItemError "starts: expected increasing indices in [0, 2)" after running every block
    import low_layer.probe3d as probe3d_module

    ran = []
    real = probe3d_module.run_block

    def spy(*args, **kwargs):
        ran.append(args[6].name)
        return real(*args, **kwargs)

    monkeypatch.setattr(probe3d_module, "run_block", spy)
    msg = _one_line_of(Probe3DError, run_probe3d, SPASTIC_10, seed=7)
    assert msg.startswith("probe block 'flexor_synergy_place' of patient 'severe' (seed 7) diverged at t = 0.01 s (")
    assert msg.endswith("rad/s exceeds 50.0 rad/s): cannot score the FM-UE items")
    assert ran == ["flexor_synergy_place"]  # the probe stops there: no block runs on a diverged one


def test_3d_probe_names_a_movement_that_diverges_on_a_mujoco_warning(quiet_log: None) -> None:
    msg = _one_line_of(Probe3DError, run_probe3d, NOISY, seed=2)
    assert msg == (
        "probe block 'flexor_synergy' of patient 'custom' (seed 3) diverged at t = 0.1 s "
        "(MuJoCo warning: mjWARN_BADCTRL): cannot score the FM-UE items"
    )
    # the planar entry point on arm4 runs the same probe
    assert _one_line_of(Probe3DError, run_probe, NOISY, seed=2, arm="arm4") == msg


def test_planar_probe_names_the_block_that_diverges(quiet_log: None) -> None:
    # was: ProbeScoreError "hold_q: 20 samples, need at least one second (200)"
    msg = _one_line_of(ProbeError, run_probe, NOISY, seed=3)
    assert msg == (
        "probe block 'probe_reaches' of patient 'custom' (seed 3) diverged at t = 0.1 s "
        "(MuJoCo warning: mjWARN_BADCTRL): cannot score the probe"
    )


def test_planar_probe_refuses_a_late_divergence_with_enough_samples(monkeypatch: pytest.MonkeyPatch) -> None:
    # a hold that diverges after its last second is still a simulation failure: not scored
    real = probe_module.run_block

    def diverge_hold(*args, **kwargs):
        result = real(*args, **kwargs)
        if args[6].name != "probe_hold":
            return result
        event = BlockEvent(10.4, "diverged", "simulation diverged (non-finite qpos); block stopped")
        return dataclasses.replace(result, status="diverged", events=(event,))

    monkeypatch.setattr(probe_module, "run_block", diverge_hold)
    msg = _one_line_of(ProbeError, run_probe, "mild", seed=0)
    assert msg == (
        "probe block 'probe_hold' of patient 'mild' (seed 2) diverged at t = 10.4 s (non-finite qpos): "
        "cannot score the probe"
    )


@pytest.mark.parametrize("patient", [SPASTIC, SPASTIC_10], ids=["spasticity_100", "spasticity_10"])
def test_planar_probe_scores_safety_stopped_blocks(patient: PatientParams) -> None:
    # a safety stop ramps the exo to transparent and the block runs to its end: the probe scores it
    score = run_probe(patient, seed=0)
    assert "safety_stop" in score.statuses and "diverged" not in score.statuses
    assert math.isfinite(score.fm_proxy) and 0.0 <= score.fm_proxy <= 66.0
    assert 0 <= score.nihss_motor_arm <= 4
