"""Cost of the recovery model per block, beside the block it rates, measured in the same process.

For each block length, runs the block (``run_block``, assist-as-needed, active patient) and the
recovery model's per-block work on its result: ``practice_from_block`` + ``recovery_step`` +
``between_sessions`` (a between-block rest) + ``apply_recovery`` for the next block. Prints medians
over repeats and the model's cost as a percentage of the block (the goal: under 1 %). Also prints
the cost of one standard probe (``run_probe``) and of a supported rest for scale.

Usage: ``python benchmarks/bench_recovery.py [--repeats R] [--patient NAME] [--durations S ...]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

from low_layer import run_block
from low_layer.patient import PATIENTS
from low_layer.patient.recovery.dose import practice_from_block
from low_layer.patient.recovery.dynamics import (
    apply_recovery,
    between_sessions,
    initial_recovery_state,
    recovery_step,
)
from low_layer.patient.recovery.params import RecoveryParams
from low_layer.probe import run_probe, supported_rest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--patient", default="moderate", choices=sorted(PATIENTS))
    parser.add_argument("--durations", type=float, nargs="+", default=[10.0, 20.0])
    args = parser.parse_args()

    patient = PATIENTS[args.patient]
    params = RecoveryParams()
    state = initial_recovery_state(patient)
    inner = 200  # model calls per timing (each is tens of microseconds)
    for duration in args.durations:
        block_s, model_s = [], []
        for rep in range(args.repeats):
            t0 = time.perf_counter()
            result = run_block("assist_as_needed", "active", patient, duration, rep)
            block_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            for _ in range(inner):
                dose = practice_from_block(result, represents=300.0)
                new = between_sessions(recovery_step(state, dose, params), 2.0 / 60.0, params)
                apply_recovery(patient, new)
            model_s.append((time.perf_counter() - t0) / inner)
        b, m = statistics.median(block_s), statistics.median(model_s)
        print(
            f"{duration:5.1f} s block: median {b * 1e3:7.1f} ms; recovery model per block: median "
            f"{m * 1e6:6.1f} us = {100.0 * m / b:.2f} % of the block"
        )

    probe_s, rest_s = [], []
    for rep in range(args.repeats):
        t0 = time.perf_counter()
        run_probe(patient, seed=rep)
        probe_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        supported_rest(result.final_state, 120.0, patient, seed=rep)
        rest_s.append(time.perf_counter() - t0)
    print(
        f"probe (10 s reaches + 3 s positioning + 10.5 s hold): median {statistics.median(probe_s) * 1e3:.0f} ms; "
        f"supported rest of 120 s (1.5 s simulated): median {statistics.median(rest_s) * 1e3:.0f} ms"
    )


if __name__ == "__main__":
    main()
