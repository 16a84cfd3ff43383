"""What a block's setup reuses from the blocks before it: spare MjData, controller designs, patient constants.

Each reuse must be invisible in the results: a block gives the same numbers, bit for bit, whether
its data, design and constants are new or kept from an earlier block.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from low_layer import BlockJob, run_block, run_blocks
from low_layer.controllers import AssistAsNeededParams, make_controller
from low_layer.memo import BoundedMemo
from low_layer.patient import PATIENTS, STRATEGIES, Patient
from low_layer.patient.generator import patient_constants
from low_layer.physics import SPARE_DATA, block_physics
from low_layer.rates import PATIENT_DT


def _same(a: object, b: object) -> None:
    """Two block results equal in every trace array (bytes: signed zeros too), metric and final pose."""
    for name in ("q", "dq", "tau_exo", "tau_human", "tau_interaction", "fatigue", "body_pos", "body_quat"):
        x, y = getattr(a.trace, name), getattr(b.trace, name)  # type: ignore[attr-defined]
        assert x.tobytes() == y.tobytes(), name
    assert a.metrics == b.metrics  # type: ignore[attr-defined]
    assert a.final_state.qpos.tobytes() == b.final_state.qpos.tobytes()  # type: ignore[attr-defined]


@pytest.mark.parametrize("arm", ["arm_exo", "arm4"])
def test_a_block_on_reused_data_equals_the_block_on_new_data(arm: str) -> None:
    params = PATIENTS["moderate"]
    physics = block_physics(float(params.body_height), float(params.body_mass), arm=arm)
    physics._spare.clear()  # noqa: SLF001 (the pool under test)
    first = run_block("assist_as_needed", "active", "moderate", 2.0, seed=4, arm=arm)  # on a new MjData
    assert len(physics._spare) == 1  # noqa: SLF001 (its data kept for the next block)
    # a block that leaves its data elsewhere (another controller, pose, warm start), then the first again
    run_block("passive_tracking", "passive", "moderate", 1.5, seed=1, state=first.final_state, arm=arm)
    again = run_block("assist_as_needed", "active", "moderate", 2.0, seed=4, arm=arm)
    _same(first, again)


def test_a_spare_data_is_reset_to_a_new_ones_state() -> None:
    physics = block_physics(1.75, 75.0, arm="arm4")
    arm = physics.arm()
    arm.data.qvel[:] = 1.0
    mujoco.mj_step(physics.model, arm.data, nstep=20)
    physics.recycle(arm)
    reused, new = physics.arm(), physics._template.twin()  # noqa: SLF001 (a new data, the same way)
    assert reused.data is arm.data
    for name in ("qpos", "qvel", "qacc_warmstart", "act", "ctrl", "qfrc_passive", "xpos", "xquat"):
        assert getattr(reused.data, name).tobytes() == getattr(new.data, name).tobytes(), name
    assert reused.data.time == 0.0 and not reused.data.warning.number.any()


def test_the_pool_keeps_a_bounded_number_of_data_and_only_its_own_models() -> None:
    physics = block_physics(1.75, 75.0)
    other = block_physics(1.6, 60.0)
    physics._spare.clear()  # noqa: SLF001
    physics.recycle(other.arm())  # another model's data is not kept
    assert not physics._spare  # noqa: SLF001
    arms = [physics.arm() for _ in range(SPARE_DATA + 5)]
    for a in arms:
        physics.recycle(a)
    assert len(physics._spare) == SPARE_DATA  # noqa: SLF001


def test_a_batch_returns_its_data_and_its_results_stay_those_of_single_blocks() -> None:
    jobs = [BlockJob("transparent", duration=1.0, seed=s) for s in range(3)]
    batched = run_blocks(jobs)
    for job, r in zip(jobs, batched, strict=True):
        _same(r, run_block(job.controller, duration=job.duration, seed=job.seed))


def test_controllers_of_one_design_share_its_read_only_constants() -> None:
    plant = block_physics(1.75, 75.0, arm="arm4").plant
    a, b = make_controller("assist_as_needed", plant), make_controller("assist_as_needed", plant)
    assert a.constants is b.constants and not a.constants.flags.writeable
    assert a.stiffness == b.stiffness  # every attribute the design set is there on both
    a._s[0] = 0.7  # noqa: SLF001 (the state stays each controller's own)
    assert b._s[0] != 0.7  # noqa: SLF001
    other = make_controller("assist_as_needed", plant, AssistAsNeededParams(omega_n=9.0))
    assert other.constants is not a.constants and other.stiffness != a.stiffness


def test_patients_of_one_kind_share_read_only_constants_and_keep_their_own_state() -> None:
    arm = block_physics(1.75, 75.0, arm="arm4").patient_arm
    p, s = PATIENTS["severe"], STRATEGIES["active"]
    c1, cj1 = patient_constants(p, s, PATIENT_DT, arm)
    c2, _ = patient_constants(p, s, PATIENT_DT, arm)
    assert c1 is c2 and not cj1.flags.writeable
    x = Patient(p, s, dt=PATIENT_DT, rng=np.random.default_rng(0), arm=arm)
    y = Patient(p, s, dt=PATIENT_DT, rng=np.random.default_rng(0), arm=arm)
    assert x.arrays()[2] is not y.arrays()[2]  # the state arrays are each patient's
    assert patient_constants(PATIENTS["mild"], s, PATIENT_DT, arm)[0] is not c1


def test_a_bounded_memo_forgets_the_oldest_first() -> None:
    memo: BoundedMemo[int] = BoundedMemo(size=3)
    for i in range(5):
        memo.put(i, i * i)
    assert len(memo) == 3 and memo.get(0) is None and memo.get(1) is None and memo.get(4) == 16
    with pytest.raises(TypeError):
        memo.get(["not", "hashable"])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="size"):
        BoundedMemo(size=0)


def test_get_or_make_makes_once_and_never_keeps_an_unhashable_key() -> None:
    memo: BoundedMemo[list[int]] = BoundedMemo(size=4)
    calls: list[int] = []

    def make() -> list[int]:
        calls.append(1)
        return [len(calls)]

    first = memo.get_or_make("k", make)
    assert memo.get_or_make("k", make) is first and len(calls) == 1
    memo.get_or_make(["unhashable"], make)  # type: ignore[arg-type]
    memo.get_or_make(["unhashable"], make)  # type: ignore[arg-type]
    assert len(calls) == 3 and len(memo) == 1
