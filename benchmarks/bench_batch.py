"""Speed of the batched block runner against bare ``mj_step`` of the same blocks, at several batch sizes.

For each batch size B (default 1, 4, 16, 64) the jobs mix the four controllers and the three
presets (distinct seeds, patient strategy ``active``), each ``--duration`` s long. Per repeat, in
one process and interleaved so that a loaded machine slows all alike:

- **bare**: every block's physics alone, ``mj_step(m, d, nstep=N)`` on a fresh ``MjData`` of the
  block's own compiled model (the C loop: the fastest the physics can go);
- **run_blocks**: :func:`low_layer.run_blocks` of the B jobs (setup, stepping, trace and metrics);
- **run_block**: the same jobs one after another with :func:`low_layer.run_block`.

Printed: per simulated block, the median wall and process-CPU time, and the medians of the
per-repeat ratios to bare stepping (CPU time is the steadier figure on a shared machine). With
``--lengths`` it also prints the cost per block at batch 16 for several block lengths (fixed setup
vs per-second cost, for the README's cost model). With ``--trial P`` it times the courses of a small
virtual trial (P patients x 5 policies, one session of 4 blocks of ``--duration`` s) one by one
(``sims.trial.course.run_course``) and as one lockstep group (``run_course_group``: blocks batched
with ``run_blocks``), and checks that both give the same courses.

Usage::

    python benchmarks/bench_batch.py [--sizes 1 4 16 64] [--duration 10] [--repeats 3] [--lengths 2 5 10 20]
    python benchmarks/bench_batch.py --sizes --trial 8
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from collections.abc import Callable
from functools import partial
from typing import Any

import mujoco

from low_layer import PATIENTS, BlockJob, run_block, run_blocks
from low_layer.arm import ArmExo
from low_layer.exercise import DEFAULT_EXERCISE
from low_layer.physics import block_physics

CONTROLLERS = ("assist_as_needed", "passive_tracking", "resistive", "transparent")
PRESETS = ("mild", "moderate", "severe")


def _time(fn: Callable[[], object]) -> tuple[float, float]:
    """Wall and process CPU time of one call, s."""
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def jobs_of(size: int, duration: float) -> list[BlockJob]:
    """``size`` jobs cycling through controllers and presets, seeds 0..size-1."""
    return [BlockJob(CONTROLLERS[i % 4], "active", PRESETS[(i // 4) % 3], duration, seed=i) for i in range(size)]


def bare_fn(jobs: list[BlockJob]) -> Callable[[], None]:
    """Bare physics of the jobs: each block's compiled model stepped in C for the block's length."""
    arms = []
    for job in jobs:
        p = PATIENTS[job.patient] if isinstance(job.patient, str) else job.patient
        arms.append((ArmExo(block_physics(float(p.body_height), float(p.body_mass)).model), job.duration))

    def run() -> None:
        for arm, duration in arms:
            arm.reset()
            arm.set_pose(DEFAULT_EXERCISE.target_array[0])
            mujoco.mj_step(arm.model, arm.data, nstep=round(duration / arm.model.opt.timestep))

    return run


def _singles(jobs: list[BlockJob]) -> None:
    """The jobs one after another with ``run_block``."""
    for j in jobs:
        run_block(j.controller, j.strategy, j.patient, j.duration, j.seed)


def _row(label: str, size: int, runs: list[tuple[float, float]], bare: list[tuple[float, float]]) -> str:
    med = statistics.median
    w, c = med(t[0] for t in runs) / size, med(t[1] for t in runs) / size
    rw = med(t[0] / b[0] for t, b in zip(runs, bare, strict=True))
    rc = med(t[1] / b[1] for t, b in zip(runs, bare, strict=True))
    return f"  {label:12s} {size:5d} {w * 1e3:9.1f}ms {rw:7.2f} | {c * 1e3:9.1f}ms {rc:7.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description="Batched block runner vs bare mj_step")
    parser.add_argument("--sizes", type=int, nargs="*", default=[1, 4, 16, 64])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--lengths", type=float, nargs="*", default=[])
    parser.add_argument("--no-single", action="store_true", help="skip the run_block baseline")
    parser.add_argument("--trial", type=int, default=0, help="patients of a trial timed with batched courses")
    args = parser.parse_args()
    if args.trial:
        _trial(args.trial, args.duration)
    if not args.sizes:
        return

    run_blocks(jobs_of(8, 0.5))  # warm the caches (compiled models, gain designs)
    for job in jobs_of(8, 0.5):
        run_block(job.controller, job.strategy, job.patient, job.duration, job.seed)
    print(
        f"{args.duration:g} s blocks, jobs cycling {len(CONTROLLERS)} controllers x {len(PRESETS)} presets, "
        f"strategy 'active'; per simulated block, medians of {args.repeats} repeats; ratio = to bare mj_step"
    )
    print(f"  {'':12s} {'batch':>5s} {'wall':>11s} {'ratio':>7s} | {'CPU':>11s} {'ratio':>7s}")
    for size in args.sizes:
        jobs = jobs_of(size, args.duration)
        bare = bare_fn(jobs)
        t_bare: list[tuple[float, float]] = []
        t_batch: list[tuple[float, float]] = []
        t_single: list[tuple[float, float]] = []
        for _ in range(args.repeats):
            t_bare.append(_time(bare))
            t_batch.append(_time(partial(run_blocks, jobs)))
            if not args.no_single:
                t_single.append(_time(partial(_singles, jobs)))
        print(_row("bare mj_step", size, t_bare, t_bare))
        print(_row("run_blocks", size, t_batch, t_bare))
        if t_single:
            print(_row("run_block", size, t_single, t_bare))

    if args.lengths:
        size = 16
        print(f"\nblock length at batch {size}: CPU per block and per simulated second (medians of {args.repeats})")
        print(f"  {'length':>7s} {'bare':>10s} {'run_blocks':>11s} {'ratio':>6s} {'per s':>9s}")
        for length in args.lengths:
            jobs = jobs_of(size, length)
            bare = bare_fn(jobs)
            tb, tr = [], []
            for _ in range(args.repeats):
                tb.append(_time(bare)[1])
                tr.append(_time(partial(run_blocks, jobs))[1])
            b, r = statistics.median(tb) / size, statistics.median(tr) / size
            ratio = statistics.median(x / y for x, y in zip(tr, tb, strict=True))
            print(f"  {length:6g}s {b * 1e3:8.1f}ms {r * 1e3:9.1f}ms {ratio:6.2f} {r / length * 1e3:7.2f}ms")


def _trial(patients: int, duration: float) -> None:
    """CPU time of a trial's courses one by one and in one lockstep group (same results)."""
    from sims.designs import DESIGNS
    from sims.trial.config import TrialConfig
    from sims.trial.course import run_course, run_course_group
    from sims.trial.runner import make_tasks

    policies = ("heuristic", "random", "fixed:assist_as_needed,active", "fixed:passive_tracking,passive",
                "fixed:resistive,active")  # fmt: skip
    # the NIHSS-like design's spec: its strategies include "passive" (the clinical spec's are active and rest)
    cfg = TrialConfig(patients=patients, sessions=1, blocks=4, block_duration=duration, rest_between_blocks=5.0,
                      policies=policies, spec=str(DESIGNS["nihss"].spec_path))  # fmt: skip
    tasks = [t.payload for t in make_tasks(cfg)]
    c0 = time.process_time()
    one = [run_course(t) for t in tasks]
    c1 = time.process_time()
    group = run_course_group(tasks).courses
    c2 = time.process_time()

    def untimed(c: Any) -> Any:
        return dataclasses.replace(c, timing={}, seconds=0.0, cpu_seconds=0.0)

    same = all(untimed(a) == untimed(b) for a, b in zip(one, group, strict=True))
    print(
        f"trial: {len(tasks)} courses x 1 session x {cfg.blocks} blocks of {duration:g} s (probes and rests "
        f"included): CPU one by one {c1 - c0:.1f} s, one lockstep group {c2 - c1:.1f} s, ratio "
        f"{(c2 - c1) / (c1 - c0):.2f}; same courses: {same}"
    )


if __name__ == "__main__":
    main()
