"""Speed of a virtual trial end to end, against bare ``mj_step`` of the same block length.

Runs a small real trial (``sims.trial.run_trial``: probes, supported rests, blocks, dose, recovery,
report, recording) and prints

- the trial's wall and CPU time, and how its CPU time splits between blocks, probes, supported
  rests, the dose, the recovery model, the abstraction and the rest (report, recording, overhead);
- blocks per second per core (practice blocks over the CPU seconds of the whole trial, and over
  the CPU seconds inside ``run_block`` alone), beside bare ``mj_step(m, d, nstep)`` of the same
  block length on the same compiled model, in the same process, interleaved with the trial;
- the recovery model's cost per block (``recovery_step`` + ``apply_recovery``) as a percentage of a
  block, both inside the trial and from a micro-benchmark on a real block's dose;
- the projection of issue 12's goal trial (20 patients x 5 policies x 10 sessions x 12 blocks of
  10 s, one of the policies ``none``) on ``--cores`` cores from these per-item costs, against the
  15-minute goal.

With ``--workers K`` the trial runs on a process pool of ``K`` workers (wall time then shows the
parallel speed-up; CPU time is the workers' own, from the course results).

Usage::

    python benchmarks/bench_trial.py [--patients 2] [--sessions 2] [--blocks 12] [--duration 10]
                                     [--workers 1] [--repeats 5] [--cores 2]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import statistics
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, TypeVar

import mujoco

from low_layer import run_block
from low_layer.arm import ArmExo
from low_layer.exercise import DEFAULT_EXERCISE
from low_layer.patient import PATIENTS
from low_layer.patient.recovery.dose import practice_from_block
from low_layer.patient.recovery.dynamics import apply_recovery, initial_recovery_state, recovery_step
from low_layer.patient.recovery.params import RecoveryParams
from low_layer.physics import block_physics
from sims.trial import TrialConfig, run_trial

T = TypeVar("T")
POLICIES = ("heuristic", "fixed:assist_as_needed,active", "fixed:transparent,active", "random", "none")
GOAL = dict(patients=20, policies=5, sessions=10, blocks=12, duration=10.0, minutes=15.0)


def _cpu(fn: Callable[..., T], *args: Any, **kw: Any) -> tuple[T, float, float]:
    """Result, wall and process CPU time of one call."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    return out, time.perf_counter() - w0, time.process_time() - c0


def main() -> None:
    parser = argparse.ArgumentParser(description="Virtual trial speed vs bare mj_step")
    parser.add_argument("--patients", type=int, default=2)
    parser.add_argument("--sessions", type=int, default=2)
    parser.add_argument("--blocks", type=int, default=12)
    parser.add_argument("--duration", type=float, default=10.0, help="block duration, s")
    parser.add_argument("--workers", type=int, default=1, help="0: run the courses in this process")
    parser.add_argument("--repeats", type=int, default=5, help="repeats of the bare-stepping and recovery timings")
    parser.add_argument("--cores", type=int, default=2, help="cores of the projection")
    args = parser.parse_args()

    model = block_physics(1.75, 75.0).model
    arm = ArmExo(model)
    n_phys = round(args.duration / model.opt.timestep)

    def bare() -> None:
        arm.set_pose(DEFAULT_EXERCISE.target_array[0])
        mujoco.mj_step(model, arm.data, nstep=n_phys)

    # recovery model micro-benchmark on a real block's dose, beside the block itself
    warm = run_block("assist_as_needed", "active", "moderate", duration=args.duration, seed=0)
    dose = practice_from_block(warm, represents=2048.0 / args.blocks)
    base = PATIENTS["moderate"]
    rec, rp = initial_recovery_state(base), RecoveryParams()
    bare_cpu, block_cpu, rec_cpu, dose_cpu = [], [], [], []
    for r in range(args.repeats):
        bare_cpu.append(_cpu(bare)[2])
        block_cpu.append(_cpu(run_block, "assist_as_needed", "active", "moderate", args.duration, r + 1)[2])
        t0 = time.process_time()
        for _ in range(1000):
            apply_recovery(base, recovery_step(rec, dose, rp))
        rec_cpu.append((time.process_time() - t0) / 1000)
        t0 = time.process_time()
        for _ in range(100):
            practice_from_block(warm, represents=2048.0 / args.blocks)
        dose_cpu.append((time.process_time() - t0) / 100)

    config = TrialConfig(patients=args.patients, sessions=args.sessions, blocks=args.blocks,
                         block_duration=args.duration, policies=POLICIES)  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "trial"
        if args.workers > 0:
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(args.workers, mp_context=ctx) as ex:
                _, wall, _ = _cpu(run_trial, config, out, ex, progress=False)
        else:
            _, wall, _ = _cpu(run_trial, config, out, None, progress=False)
        report = json.loads((out / "trial.json").read_text())
        courses = [json.loads(p.read_text()) for p in (out / "results" / "course").glob("*/*.json")]
    bare_cpu.append(_cpu(bare)[2])  # once more after the trial: the machine may have changed meanwhile

    med = statistics.median
    run = report["run"]
    timing = run["timing"]
    cpu = sum(c["cpu_seconds"] for c in courses)
    busy = sum(c["seconds"] for c in courses)
    blocks = run["blocks_simulated"]
    probes = run["probes"]
    rests = sum(1 for c in courses for b in c["blocks"] if b["action"] == "rest")
    between = sum(max(len([b for b in c["blocks"] if b["session"] == s]) - 1, 0)
                  for c in courses for s in range(args.sessions))  # fmt: skip
    # course wall time inside each phase, rescaled to CPU by the courses' CPU / wall ratio
    scale = cpu / busy if busy > 0 else 1.0
    t_block = timing["blocks"] * scale / max(blocks, 1)
    t_probe = timing["probes"] * scale / max(probes, 1)
    t_rest = timing["rests"] * scale / max(between + rests + args.patients * len(POLICIES) * args.sessions, 1)
    t_bare = med(bare_cpu)
    print(
        f"trial: {args.patients} patients x {len(POLICIES)} policies x {args.sessions} sessions x {args.blocks} "
        f"blocks of {args.duration:g} s ({blocks} blocks, {probes} probes, {between + rests} supported rests), "
        f"workers {args.workers}"
    )
    print(f"  wall {wall:.1f} s; CPU in courses {cpu:.1f} s (course wall {busy:.1f} s)")
    print("  where the course time goes:")
    for key in ("blocks", "probes", "rests", "dose", "recovery", "abstraction"):
        print(f"    {key:12s} {timing[key]:8.2f} s  {100 * timing[key] / busy:5.1f} %")
    other = busy - sum(timing.values())
    print(f"    {'other':12s} {other:8.2f} s  {100 * other / busy:5.1f} %")
    print(f"  blocks per second per core, whole trial (CPU): {blocks / cpu:6.2f}")
    print(f"  blocks per second per core, run_block only:    {1 / t_block:6.2f}  ({t_block * 1e3:.0f} ms CPU each)")
    print(
        f"  bare mj_step, same {args.duration:g} s block:         {1 / t_bare:6.2f}  ({t_bare * 1e3:.1f} ms CPU each)"
    )
    print(f"  run_block / bare mj_step: {t_block / t_bare:.1f}x; trial per block / bare: {cpu / blocks / t_bare:.1f}x")
    print(f"  probe: {t_probe * 1e3:.0f} ms CPU each; supported rest: {t_rest * 1e3:.0f} ms CPU each")
    n_rec = max(blocks, 1)
    in_trial = timing["recovery"] * scale / n_rec
    print(
        f"  recovery model per block: {med(rec_cpu) * 1e6:.0f} us (micro-benchmark) = "
        f"{100 * med(rec_cpu) / med(block_cpu):.2f} % of a block ({med(block_cpu) * 1e3:.0f} ms); in the trial "
        f"{in_trial * 1e6:.0f} us = {100 * in_trial / t_block:.2f} %; dose from the trace {med(dose_cpu) * 1e6:.0f} us "
        f"= {100 * med(dose_cpu) / med(block_cpu):.2f} %"
    )
    g = GOAL
    g_blocks = g["patients"] * (g["policies"] - 1) * g["sessions"] * g["blocks"]
    g_probes = g["patients"] * g["policies"] * (2 * g["sessions"] + 1)
    g_rests = g["patients"] * (g["policies"] - 1) * g["sessions"] * (g["blocks"] - 1)
    per_block_other = (cpu - (timing["blocks"] + timing["probes"] + timing["rests"]) * scale) / max(blocks, 1)
    proj = g_blocks * (t_block + per_block_other) + g_probes * t_probe + g_rests * t_rest
    print(
        f"goal trial (20 x 5 x 10 x 12 blocks of 10 s, one policy 'none'): {g_blocks} blocks, {g_probes} probes, "
        f"{g_rests} rests -> {proj:.0f} CPU s, {proj / args.cores / 60:.1f} min on {args.cores} cores at these "
        f"per-item costs (goal {g['minutes']:g} min); blocks alone {g_blocks * t_block / args.cores / 60:.1f} min"
    )


if __name__ == "__main__":
    main()
