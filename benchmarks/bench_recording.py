"""Episode wall time with and without the Rerun recording (medians and ratio, same process).

Goal: recording adds at most 20 % to an episode's wall time.

Run: ``python benchmarks/bench_recording.py [--blocks 10] [--block-duration 10] [--repeats 5]``;
``--recorder-only`` times only the recorder's calls on stored blocks (``--repeats`` recorders of 3
blocks each), a quick figure to compare two versions of the recording code on one machine.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
import warnings
from pathlib import Path

from low_layer import run_block
from low_layer.model import load_model
from sims.episode.loop import EpisodeConfig, FixedSchedule, run_episode
from sims.recording.reader import IncompleteInputWarning, load_transitions
from sims.recording.recorder import EpisodeRecorder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=10)
    parser.add_argument("--block-duration", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--recorder-only", action="store_true", help="time only the recorder's calls")
    args = parser.parse_args()
    if args.recorder_only:
        with tempfile.TemporaryDirectory() as tmp:
            per_block = statistics.median(_recorder_calls(Path(tmp), args.block_duration, args.repeats))
        print(f"recorder calls alone: median {1e3 * per_block:.1f} ms per block ({args.repeats} recorders of 3 blocks)")
        return
    config = EpisodeConfig(
        blocks=args.blocks,
        block_duration=args.block_duration,
        seed=0,
        schedule=FixedSchedule("assist_as_needed", "active"),
    )
    plain: list[float] = []
    recorded: list[float] = []
    sizes: list[int] = []
    with tempfile.TemporaryDirectory() as tmp:
        # warm-up of both paths: imports, model compilation, the recorder's geometry
        run_episode(EpisodeConfig(blocks=1, block_duration=1.0), recording=Path(tmp) / "warmup.rrd")
        for i in range(args.repeats):  # interleaved, so drifts in machine load hit both alike
            t = time.perf_counter()
            run_episode(config)
            plain.append(time.perf_counter() - t)
            path = Path(tmp) / f"bench{i}.rrd"
            t = time.perf_counter()
            run_episode(config, recording=path)
            recorded.append(time.perf_counter() - t)
            sizes.append(path.stat().st_size)
        # the recorder's own work, isolated: write the same blocks again without simulating them
        write = _recorder_calls(Path(tmp), args.block_duration, args.repeats)
        # reading back: a whole file, and the same file cut in the middle (framing scan + prefix copy)
        whole = Path(tmp) / "bench0.rrd"
        cut = Path(tmp) / "cut.rrd"
        cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
        read_whole: list[float] = []
        read_cut: list[float] = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            load_transitions(whole)
            read_whole.append(time.perf_counter() - t)
            t = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", IncompleteInputWarning)
                load_transitions(cut)
            read_cut.append(time.perf_counter() - t)
    mp, mr = statistics.median(plain), statistics.median(recorded)
    sim_s = args.blocks * args.block_duration
    print(f"episode: {args.blocks} blocks x {args.block_duration:g} s = {sim_s:g} s simulated, {args.repeats} repeats")
    print(f"without recording: median {mp:.3f} s  ({sim_s / mp:.0f}x real time)")
    print(f"with recording:    median {mr:.3f} s  (file {statistics.median(sizes) / 1e6:.1f} MB)")
    print(f"ratio recorded / plain: {mr / mp:.3f}  (overhead {100 * (mr / mp - 1):+.1f} %, goal <= +20 %)")
    per_block = statistics.median(write)
    print(
        f"recorder calls alone: median {1e3 * per_block:.1f} ms per block "
        f"({100 * per_block * args.blocks / mp:.1f} % of the plain episode)"
    )

    rw, rc = statistics.median(read_whole), statistics.median(read_cut)
    print(f"load_transitions: whole file median {1e3 * rw:.0f} ms, cut in half {1e3 * rc:.0f} ms (ratio {rc / rw:.2f})")


def _recorder_calls(tmp: Path, block_duration: float, repeats: int) -> list[float]:
    """Seconds per block of ``repeats`` recorders (creation, geometry, 3 stored blocks, close)."""
    scene = load_model()
    results = [run_block("assist_as_needed", "active", duration=block_duration, seed=b) for b in range(3)]
    row = dict.fromkeys(("episode", "s0", "ss", "s1", "a0", "a1", "s0_next", "ss_next", "s1_next"), 0)
    write: list[float] = []
    for i in range(repeats):
        t = time.perf_counter()
        with EpisodeRecorder(tmp / f"w{i}.rrd", recording_id="w", metadata={}) as rec:
            rec.log_geometry(scene, results[0].trace.body_names)
            for b, res in enumerate(results):
                rec.log_trace(res.trace, b * block_duration)
                rec.log_block({**row, "block": b, "r0": 0.5, "rs": 0.5, "r1": 0.5}, t_end=(b + 1) * block_duration)
        write.append((time.perf_counter() - t) / len(results))
    return write


if __name__ == "__main__":
    main()
