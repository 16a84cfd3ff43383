"""Speed of one exercise block: patient + controller + 1 kHz physics, against bare ``mj_step``.

For a 20 s block (20,000 physics steps of 1 ms, the default Euler integrator; controllers at 200 Hz,
patient at 100 Hz) this prints
the median wall time of ``low_layer.run_block`` per controller, its real-time factor, and its ratio
to bare stepping of the same compiled model for the same simulated time, ``mj_step(m, d,
nstep=20000)`` (the C loop, the fastest possible). Bare and block runs are interleaved and each
ratio is taken within one repeat, so a shared, loaded machine slows both alike; the printed ratio
is the median of the per-repeat ratios. Bare stepping from the exercise's start pose with no
torque is another motion than a block's (the arm falls), so each controller is also timed against
**its own trajectory replayed**, bare: the
block's recorded ``ctrl`` (patient and exo torques, as held) written before each control period's
``mj_step`` calls, in one compiled loop (no Python per step), which reproduces the block's final
state; that ratio is the block's overhead over the physics of the same motion. Wall time and
process CPU time are both measured: on a machine shared with other jobs the wall time includes
waiting for a core, the CPU time does not, so
the CPU-time ratio is the steadier figure. The overhead (patient, controller, supervisor, sensing,
trace, the block's setup and result) relative to the physics is the ratio minus 1; the compiled loop
alone (``run_periods``, timed inside each block) is printed after, with what the block spends outside it
(setup, trace and metrics: a few milliseconds per block, most of it whatever its length). Then the CPU cost
per call of the same parts through their Python API (``Patient.step``, ``divergence``, each
controller's ``torque`` with ``Supervisor.filter``: one compiled kernel call each plus the argument
conversions; the block loop itself runs them compiled, without these calls) beside the physics of
one control period. With ``--kernels``, the wall time per call of the compiled kernels the loop runs (the
patient's step, each controller's command, the supervisor), each in a compiled loop on fixed inputs: their
cost without Python and without the physics around them. With ``--compile``, last, the time of ``import
low_layer`` (which loads no numba), of ``low_layer.compile_pending()`` (numba imported, nothing compiled) and
of a first 0.1 s block in fresh processes: with an empty numba cache (everything compiled) and then with that
cache warm (compiled code loaded).

Usage::

    python benchmarks/bench_block.py [--repeats 7] [--duration 20] [--patient moderate] [--arm arm_exo]
        [--compile] [--kernels]

``--arm arm4`` times the four-joint 3D arm (its own model for bare stepping, its default exercise).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from typing import Any

import mujoco
import numpy as np

from low_layer import CONTROLLERS, run_block
from low_layer.arm import ArmExo, divergence
from low_layer.controllers import Controller, Observation, Supervisor, Transparent, make_controller
from low_layer.controllers.base import Pair
from low_layer.exercise import DEFAULT_EXERCISES
from low_layer.model import ARMS, DEFAULT_ARM
from low_layer.patient import Patient
from low_layer.physics import block_physics
from low_layer.rates import CONTROL_DT, PATIENT_DT


def _time(fn: Callable[[], object]) -> tuple[float, float]:
    """Wall and process CPU time of one call, s."""
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def main() -> None:
    parser = argparse.ArgumentParser(description="Block simulation speed vs bare mj_step")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--patient", default="moderate")
    parser.add_argument("--arm", default=DEFAULT_ARM, choices=list(ARMS))
    parser.add_argument("--compile", action="store_true", help="also time the first call with an empty / warm cache")
    parser.add_argument(
        "--kernels", action="store_true", help="also time the loop's compiled kernels alone (compiles them: ~1 min)"
    )
    args = parser.parse_args()

    physics = block_physics(1.75, 75.0, arm=args.arm)
    model = physics.model
    arm = ArmExo(model, physics.spec)
    exercise = DEFAULT_EXERCISES[args.arm]
    n_phys = round(args.duration / model.opt.timestep)

    def bare() -> None:
        arm.set_pose(exercise.target_array[0])
        mujoco.mj_step(model, arm.data, nstep=n_phys)

    names = list(CONTROLLERS)
    block = partial(run_block, arm=args.arm)
    for name in names:  # warm the caches (compiled model, gain designs)
        block(name, "active", args.patient, duration=1.0)
    replays = {name: Replay(physics, block(name, "active", args.patient, duration=args.duration)) for name in names}
    loop_cpu = _time_the_loop()
    bare_t: list[tuple[float, float]] = []
    block_t: dict[str, list[tuple[float, float]]] = {n: [] for n in names}
    loop_t: dict[str, list[float]] = {n: [] for n in names}
    replay_t: dict[str, list[tuple[float, float]]] = {n: [] for n in names}
    for _ in range(args.repeats):
        bare_t.append(_time(bare))
        for name in names:
            block_t[name].append(_time(partial(block, name, "active", args.patient, duration=args.duration)))
            loop_t[name].append(loop_cpu[-1])
            replay_t[name].append(_time(replays[name]))

    print(
        f"arm {args.arm!r} ({physics.spec.n_joints} joints), {args.duration:g} s block, "
        f"physics {1 / model.opt.timestep:.0f} Hz "
        f"({mujoco.mjtIntegrator(model.opt.integrator).name}), controller {1 / CONTROL_DT:.0f} Hz, "
        f"patient {1 / PATIENT_DT:.0f} Hz, patient {args.patient!r}, strategy 'active'; medians of {args.repeats}"
    )
    med = statistics.median
    bw, bc = med(t[0] for t in bare_t), med(t[1] for t in bare_t)
    print(f"  {'':28s} {'wall':>8s} {'real-time':>10s} {'ratio':>6s} | {'CPU':>8s} {'real-time':>10s} {'ratio':>6s}")
    print(
        f"  {'bare mj_step (C loop)':28s} {bw * 1e3:6.1f}ms {args.duration / bw:9.0f}x {1:6.2f} | "
        f"{bc * 1e3:6.1f}ms {args.duration / bc:9.0f}x {1:6.2f}"
    )
    for name in names:
        runs = block_t[name]
        w, c = med(t[0] for t in runs), med(t[1] for t in runs)
        rw = med(t[0] / b[0] for t, b in zip(runs, bare_t, strict=True))
        rc = med(t[1] / b[1] for t, b in zip(runs, bare_t, strict=True))
        print(
            f"  run_block {name:18s} {w * 1e3:6.1f}ms {args.duration / w:9.0f}x {rw:6.2f} | "
            f"{c * 1e3:6.1f}ms {args.duration / c:9.0f}x {rc:6.2f}"
        )
    print("  against the same trajectory replayed, bare (its recorded ctrl, compiled mj_step loop; CPU):")
    for name in names:
        rep = replays[name]
        rr = med(t[1] / b[1] for t, b in zip(block_t[name], replay_t[name], strict=True))
        rl = med(t / b[1] for t, b in zip(loop_t[name], replay_t[name], strict=True))
        print(
            f"    {name:28s} replay {med(t[1] for t in replay_t[name]) * 1e3:6.1f}ms  block / replay {rr:5.2f}  "
            f"loop / replay {rl:5.2f}  (replayed final state off by {rep.error:.1e})"
        )
    print("  of which the compiled loop alone (CPU; the rest is the block's setup and its trace and metrics):")
    for name in names:
        lc = med(loop_t[name])
        rl = med(t / b[1] for t, b in zip(loop_t[name], bare_t, strict=True))
        rest = med(t[1] - x for t, x in zip(block_t[name], loop_t[name], strict=True))
        print(f"    {name:28s} loop {lc * 1e3:6.1f}ms ratio {rl:5.2f}; outside the loop {rest * 1e3:5.2f}ms per block")
    per_call(args.patient, n_phys, bc, args.arm)
    if args.kernels:
        kernels(args.patient, args.arm)
    if args.compile:
        compile_cost()


class Replay:
    """A block's trajectory stepped bare: its recorded ``ctrl`` before each control period's ``mj_step`` calls.

    The schedule (shape (periods, nu)) is the patient's held total torque on the human actuators and the
    exo's command on the exo's, as the block loop wrote them; the stepping is one compiled call, MuJoCo's
    C ``mj_step`` through the symbol the block loop uses (:mod:`low_layer.native`). ``error`` is the largest
    difference of the replay's final ``qpos`` from the block's (0 when the replay is the block's motion).
    """

    def __init__(self, physics: Any, result: Any) -> None:
        from numba import njit

        from low_layer.native import loop_natives
        from low_layer.rates import physics_steps

        step = loop_natives()["_mj_step"]

        @njit(cache=False)
        def replay(m_ptr: int, d_ptr: int, ctrl: Any, schedule: Any, steps: Any) -> None:
            for k in range(schedule.shape[0]):
                for a in range(ctrl.shape[0]):
                    ctrl[a] = schedule[k, a]
                for _ in range(steps[k]):
                    step(m_ptr, d_ptr)

        self.arm = ArmExo(physics.model, physics.spec)
        ix, trace = self.arm.index, result.trace
        periods = len(trace.time)
        self.schedule = np.zeros((periods, physics.model.nu))
        self.schedule[:, list(ix.human_actuators)] = trace.tau_human
        self.schedule[:, list(ix.exo_actuators)] = trace.tau_exo
        self.steps = physics_steps(periods, physics.model.opt.timestep)
        self.start = DEFAULT_EXERCISES[physics.spec.name].target_array[0]
        self._replay = replay
        self()
        self.error = float(np.max(np.abs(self.arm.data.qpos - result.final_state.qpos)))

    def __call__(self) -> None:
        """Step the trajectory once from the block's start pose."""
        self.arm.reset()
        self.arm.set_pose(self.start)
        d = self.arm.data
        self._replay(self.arm.model._address, d._address, d.ctrl, self.schedule, self.steps)


def _time_the_loop() -> list[float]:
    """Record the CPU time of each call of the compiled block loop (``low_layer.stepping.run_periods``).

    Measurement only: the loop is called through a timing wrapper (one Python call per block), so that
    the loop's own cost can be told from the block's setup and results around it.
    """
    from low_layer import stepping

    loop, times = stepping.run_periods, []

    def timed(*args: Any) -> None:
        c0 = time.process_time()
        loop(*args)
        times.append(time.process_time() - c0)

    stepping.run_periods = timed  # type: ignore[assignment]
    return times


def _filtered(sup: Supervisor, ctrl: Controller, obs: Observation, fallback: Callable[[Observation], Pair]) -> Pair:
    """One command of ``ctrl`` through the supervisor, as the Python API runs it."""
    return sup.filter(ctrl.torque(obs), obs, fallback)


def per_call(patient: str, n_phys: int, bare_cpu: float, arm_name: str = DEFAULT_ARM, calls: int = 20_000) -> None:
    """Median CPU cost of the loop's Python parts per call, against the physics of one control period."""
    physics = block_physics(1.75, 75.0, arm=arm_name)
    nsub = round(CONTROL_DT / physics.model.opt.timestep)
    per_period = bare_cpu / n_phys * nsub
    pat = Patient(patient, "active", dt=PATIENT_DT, rng=np.random.default_rng(0), arm=physics.patient_arm)
    q = tuple(float(x) for x in DEFAULT_EXERCISES[arm_name].target_array[0])
    v = tuple(0.1 * (-1) ** j for j in range(len(q)))
    pair = (q, v, tuple(x + 0.05 for x in q), v, tuple(0.5 for _ in q))
    obs = tuple.__new__(Observation, (0.0, q, v, tuple(0.5 for _ in q), pair[2], v, pair[4]))
    qp, qv = [*q, *q], [*v, *v]

    def cost(fn: Callable[[], object]) -> float:
        runs = []
        for _ in range(5):
            c0 = time.process_time()
            for _ in range(calls):
                fn()
            runs.append((time.process_time() - c0) / calls)
        return statistics.median(runs)

    print(
        f"  per Python API call (CPU, median of 5 x {calls}; not used by the compiled loop); "
        f"physics of one 5 ms control period: {per_period * 1e6:.1f} us"
    )
    print(f"    Patient.step (100 Hz, every 2nd control step)   {cost(lambda: pat.step(*pair)) * 1e6:5.2f} us")
    print(f"    divergence test (every control step)           {cost(lambda: divergence(qp, qv)) * 1e6:5.2f} us")
    for name in CONTROLLERS:
        ctrl = make_controller(name, physics.plant)
        plant = physics.plant
        groups, names = plant.joint_groups, plant.joint_names
        sup = Supervisor(plant.torque_limit, plant.joint_range, CONTROL_DT, joint_groups=groups, joint_names=names)
        fallback = Transparent(None, physics.plant).torque
        t = cost(partial(_filtered, sup, ctrl, obs, fallback))
        print(f"    {name + ' torque + supervisor':46s} {t * 1e6:5.2f} us")


def kernels(patient: str, arm_name: str, calls: int = 20_000) -> None:
    """Median wall time per call of the compiled kernels the loop runs, each in a compiled loop of ``calls``.

    The patient's step, each controller's command and the supervisor's check and slew, on the arrays of
    a block set up as the loop gets them, at fixed inputs (the exercise's start, a 0.05 rad error):
    what each costs without Python and without the physics around it.
    """
    import numba

    from low_layer.controllers.base import OBSERVATION_ROWS
    from low_layer.controllers.kinds import controller_torque
    from low_layer.controllers.safety import slew, within_limits
    from low_layer.patient import PATIENTS
    from low_layer.patient.kernel import INPUTS, OUTPUTS, patient_step
    from low_layer.patient.strategies import STRATEGIES
    from low_layer.stepping import setup_block

    @numba.njit
    def patient_loop(n, c, cj, x, xj, line, draws, sensed, out):  # type: ignore[no-untyped-def]
        for k in range(n):
            patient_step(c, cj, x, xj, line, draws[k % draws.shape[0]], sensed, out)

    @numba.njit
    def controller_loop(n, kind, c, cj, s, sj, obs, work):  # type: ignore[no-untyped-def]
        for _ in range(n):
            controller_torque(kind, c, cj, s, sj, obs, work)

    @numba.njit
    def supervisor_loop(n, c, cj, sj, obs, tau):  # type: ignore[no-untyped-def]
        for _ in range(n):
            within_limits(c, cj, obs, tau)
            slew(c, cj, sj, tau)

    physics = block_physics(1.75, 75.0, arm=arm_name)
    exercise, nj = DEFAULT_EXERCISES[arm_name], physics.spec.n_joints

    def best(fn: Callable[[], object]) -> float:
        fn()  # compile
        runs = []
        for _ in range(5):
            t0 = time.perf_counter()
            fn()
            runs.append((time.perf_counter() - t0) / calls)
        return statistics.median(runs)

    print(f"  compiled kernels alone (wall, median of 5 x {calls} calls in a compiled loop, fixed inputs)")
    for i, name in enumerate(CONTROLLERS):
        s = setup_block(name, STRATEGIES["active"], PATIENTS[patient], 20.0, 0, None, exercise, None, None, physics)
        q0 = s.arm.q()
        sensed = np.zeros((len(INPUTS), nj))
        sensed[0], sensed[2], sensed[3], sensed[4] = q0, q0 + 0.05, 0.1, 0.2
        obs = np.zeros((len(OBSERVATION_ROWS), nj))
        obs[0], obs[3] = q0, q0 + 0.05
        work, out = np.zeros((2, nj)), np.zeros((len(OUTPUTS), nj))
        if i == 0:
            arrays, draws = s.patient.arrays(), s.patient.draws(2000)
            t = best(partial(patient_loop, calls, *arrays, draws, sensed, out))
            print(f"    {'patient step (100 Hz)':46s} {t * 1e6:5.2f} us")
            sup = s.supervisor.arrays()
            t = best(partial(supervisor_loop, calls, sup[0], sup[1], sup[3], obs, work[0]))
            print(f"    {'supervisor check and slew (200 Hz)':46s} {t * 1e6:5.2f} us")
        ctrl = s.controller_obj.arrays()
        t = best(partial(controller_loop, calls, s.controller_obj.kind, *ctrl, obs, work))
        print(f"    {name + ' command (200 Hz)':46s} {t * 1e6:5.2f} us")


_FIRST_CALL = """
import sys, time
t0 = time.perf_counter()
import low_layer
t1 = time.perf_counter()
numba_loaded = "numba" in sys.modules
pending = low_layer.compile_pending()
t2 = time.perf_counter()
low_layer.run_block("assist_as_needed", "active", "moderate", duration=0.1)
t3 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f} {t3 - t2:.3f} {pending} {numba_loaded}")
"""


def compile_cost(repeats: int = 3) -> None:
    """Wall time of ``import low_layer`` and of a first 0.1 s block in fresh processes, cold and warm cache."""

    def run(env: dict[str, str]) -> tuple[float, float, float, str]:
        out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True, capture_output=True, text=True)
        imp, ask, first, pending, loaded = out.stdout.split()
        return float(imp), float(ask), float(first), f"compile_pending() {pending}, numba after import {loaded}"

    cold, warm = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            env = os.environ | {"NUMBA_CACHE_DIR": cache}
            cold.append(run(env))  # empty cache: every compiled function is compiled
            warm.append(run(env))  # the same cache, now filled: compiled code is loaded
    med = statistics.median
    print(f"  first call in a fresh process (wall, median of {repeats}; NUMBA_CACHE_DIR a new directory each time)")
    for label, runs in (("empty cache (compiles)", cold), ("warm cache (loads)", warm)):
        print(
            f"    {label:24s} import low_layer {med(r[0] for r in runs):6.2f} s, "
            f"compile_pending() {med(r[1] for r in runs):5.2f} s, first 0.1 s block {med(r[2] for r in runs):6.2f} s "
            f"({'; '.join(sorted({r[3] for r in runs}))})"
        )


if __name__ == "__main__":
    main()
