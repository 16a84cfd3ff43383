"""``camdp episode``: a headless CaMDP-driven rehabilitation episode, recorded to ``.rrd``.

With no arguments: 10 blocks of the moderate patient in the default abstraction
(:data:`sims.designs.DEFAULT_DESIGN <sims.designs.table.DEFAULT_DESIGN>`) under its shipped spec and policy, in the
session design the spec was estimated with, recorded to ``runs/episode.rrd``. ``--abstraction nihss``
plays the NIHSS-like spec (``sims/data/rehab_camdp.json``, ``default_policy.json``, 20 s
blocks, no rests); ``--abstraction clinical`` the clinical one (``clinical_camdp.json``,
``clinical_policy.json``; the session's unassisted probe rates the impairment, 10 s blocks, a
60 s supported rest between blocks, the patient may rest in place of a block). Each block's line
is printed as soon as the block finishes, with its warnings beneath it; at the end, how to open the
recording. Every option is checked before anything runs or is written.

Example::

    camdp episode --blocks 20 --patient severe --schedule fixed:assist_as_needed,active
    camdp episode --abstraction nihss --policy policy.json --out runs/ep.rrd
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, Final

import low_layer as low
from high_layer.model import CaMDP
from high_layer.solvers.enumeration import best_decentralized
from high_layer.spec import load_camdp
from low_layer.model import ARMS
from sims.cli.main import main as camdp
from sims.cli.options import (
    MAX_BLOCK_DURATION,
    MIN_BLOCK_DURATION,
    UsageError,
    block_duration,
    check_input_file,
    check_output_file,
    non_negative_int,
    positive_int,
    rest,
    say_if_compiling,
    seed,
)
from sims.designs import DEFAULT_DESIGN, DESIGNS, design_named
from sims.episode.actions import REST, is_rest
from sims.episode.loop import EpisodeConfig, run_episode
from sims.options import FIXED_SYNTAX, parse_fixed
from sims.recording.guard import check_recording_target
from sims.schedules import FixedSchedule, PolicySchedule, RandomSchedule

__all__ = ["add_arguments", "block_header", "block_line", "default_schedule", "main", "parse_schedule", "run"]

#: ``EpisodeConfig().block_duration``: ``None``, the abstraction's design
#: (:data:`sims.designs.DESIGNS <sims.designs.table.DESIGNS>`).
DEFAULT_BLOCK_DURATION: Final = EpisodeConfig.block_duration
#: The names of :data:`sims.designs.DESIGNS <sims.designs.table.DESIGNS>` and its default.
ABSTRACTIONS: Final = tuple(DESIGNS)
DEFAULT_ABSTRACTION: Final = DEFAULT_DESIGN


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``camdp episode``."""
    parser.add_argument("--blocks", type=positive_int, default=10, metavar="N", help="number of blocks")
    parser.add_argument("--seed", type=seed, default=EpisodeConfig.seed, help="seed of every random choice")
    parser.add_argument("--patient", default="moderate", choices=("mild", "moderate", "severe"), help="patient preset")
    parser.add_argument(
        "--arm",
        default=EpisodeConfig.arm,
        choices=tuple(ARMS),
        help="arm-exo model: arm_exo (planar, 2 joints) or arm4 (3D: shoulder flexion, abduction, rotation, elbow)",
    )
    parser.add_argument(
        "--abstraction",
        default=DEFAULT_ABSTRACTION,
        choices=ABSTRACTIONS,
        help="how blocks are rated, with its shipped spec, policy and session design: clinical (probe-rated "
        "impairment, participation, fatigue, assistance; A0 = active / rest) or nihss (the NIHSS-like "
        f"ratings; A0 = active / passive) (default: {DEFAULT_ABSTRACTION})",
    )
    parser.add_argument(
        "--block-duration",
        type=block_duration,
        default=DEFAULT_BLOCK_DURATION,
        metavar="SECONDS",
        help=f"simulated seconds per block, {MIN_BLOCK_DURATION:g} to {MAX_BLOCK_DURATION:g} "
        "(default: the abstraction's design: 10 clinical, 20 nihss)",
    )
    parser.add_argument(
        "--rest",
        type=rest,
        default=None,
        metavar="SECONDS",
        help="supported rest between blocks (default: the abstraction's design: 60 clinical, 0 nihss)",
    )
    parser.add_argument(
        "--episode",
        type=non_negative_int,
        default=0,
        help="episode index, written in the table and mixed into the seed",
    )
    parser.add_argument(
        "--spec",
        default=None,
        metavar="SPEC.json",
        help="CaMDP spec (default: the abstraction's, sims/data/clinical_camdp.json or rehab_camdp.json)",
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--policy",
        default=None,
        metavar="POLICY.json",
        help="policy file (pi0, pi1, labels), e.g. from camdp solve --policy-out "
        "(default: the abstraction's shipped policy; with --spec, the spec's best decentralized policy)",
    )
    group.add_argument(
        "--schedule",
        default=None,
        metavar="random|fixed:CONTROLLER,STRATEGY",
        help="instead of a policy: uniformly random pairs, or one fixed pair of the spec's action labels "
        "(e.g. fixed:assist_as_needed,active; default: none, follow the policy)",
    )
    parser.add_argument("--out", default="runs/episode.rrd", metavar="FILE.rrd", help="recording")
    parser.add_argument("--no-record", action="store_true", help="do not write a recording")
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace an existing recording at --out (the default one is replaced anyway)",
    )
    parser.add_argument(
        "--no-progress", action="store_true", help="kept for scripts: the per-block lines are the progress"
    )


def parse_schedule(text: str, model: CaMDP) -> RandomSchedule | FixedSchedule:
    """``random`` or ``fixed:CONTROLLER,STRATEGY`` (:func:`sims.options.parse_fixed`).

    Raises
    ------
    UsageError
        Naming ``--schedule`` and the known labels; the pair in the other order is refused with the
        right order as a hint.
    """
    if text == "random":
        return RandomSchedule()
    if not text.startswith("fixed:"):
        raise UsageError(f"--schedule {text!r}: expected 'random' or '{FIXED_SYNTAX}'")
    controller, strategy = parse_fixed(text, controllers=model.labels.A1, strategies=model.labels.A0,
                                       name="--schedule", error=UsageError, known_controllers=low.CONTROLLERS,
                                       known_strategies=low.STRATEGIES)  # fmt: skip
    return FixedSchedule(controller=controller, strategy=strategy)


def default_schedule(model: CaMDP) -> tuple[PolicySchedule, str]:
    """The best decentralized policy of ``model`` (:func:`high_layer.solvers.enumeration.best_decentralized`)."""
    best = best_decentralized(model)
    return PolicySchedule(best.pi0, best.pi1), f"best decentralized policy ({best.method})"


def check_spec_fits(model: CaMDP, spec_path: str | Path, shape: tuple[int, int, int], abstraction: str) -> None:
    """The spec's states must be the abstraction's and its actions low-layer strategies (or the rest)/controllers."""
    if model.state_shape != shape:
        got = " x ".join(map(str, model.state_shape))
        want = " x ".join(map(str, shape))
        fits = [name for name, d in DESIGNS.items() if d.make().state_shape == model.state_shape]
        hint = f"--abstraction {fits[0]}" if fits else f"a spec of that shape (e.g. {DESIGNS[abstraction].spec_path})"
        raise UsageError(
            f"--spec {spec_path}: its states are {got} (S0 x Ss x S1), but the {abstraction} abstraction rates "
            f"blocks into {want}; give {hint}"
        )
    bad0 = [a for a in model.labels.A0 if a not in low.STRATEGIES and not is_rest(a)]
    bad1 = [a for a in model.labels.A1 if a not in low.CONTROLLERS]
    if bad0:
        raise UsageError(
            f"--spec {spec_path}: A0 labels {', '.join(bad0)} are not patient strategies "
            f"({', '.join(low.STRATEGIES)}) or the supported rest ({REST})"
        )
    if bad1:
        raise UsageError(
            f"--spec {spec_path}: A1 labels {', '.join(bad1)} are not controllers ({', '.join(low.CONTROLLERS)})"
        )


def plural(n: int, word: str) -> str:
    """``1 block``, ``2 blocks``."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def block_header() -> str:
    """The header of the per-block lines (two lines: names and a rule)."""
    head = (
        f"{'block':>5}  {'strategy':<10} {'controller':<17} {'status':<11} {'state':<9} -> {'next':<9} "
        f"{'r0':>6} {'rs':>6} {'r1':>6}  {'rmse':>6} {'fatigue':>7}"
    )
    return head + "\n" + "-" * len(head)


def block_line(summary: Any) -> str:
    """One block's line (a :class:`sims.episode.config.BlockSummary`)."""
    s = summary
    return (
        f"{s.block:>5}  {s.strategy:<10} {s.controller:<17} {s.status:<11} {str(s.state):<9} -> "
        f"{str(s.next_state):<9} {s.rewards[0]:>6.3f} {s.rewards[1]:>6.3f} {s.rewards[2]:>6.3f}  "
        f"{s.metrics.get('tracking_rmse', float('nan')):>6.3f} {s.features.get('fatigue', float('nan')):>7.3f}"
    )


def _print_block(outcome: Any) -> None:
    print(block_line(outcome.summary))
    for ev in outcome.events:
        if ev.level != "INFO":
            print(f"       {ev.level:<5} t={ev.time:7.2f} s  {ev.message}")
    sys.stdout.flush()


def _replacing(out: Path, *, force: bool) -> bool:
    """Whether ``out`` holds a recording to replace: only with ``--force``, or the default ``runs/episode.rrd``."""
    return check_recording_target(out, replace=force or out == Path("runs/episode.rrd"), option="--out")


def run(args: argparse.Namespace) -> int:
    """Check every option, then run the episode printing each block as it ends; returns the exit status."""
    out = None if args.no_record else check_output_file("--out", args.out)
    replacing = out is not None and _replacing(out, force=args.force)
    design = design_named(args.abstraction)
    spec_path = args.spec if args.spec is not None else design.spec_path
    if args.spec is not None:
        check_input_file("--spec", spec_path)
    if args.policy is not None:
        check_input_file("--policy", args.policy)
    model = load_camdp(spec_path)
    check_spec_fits(model, spec_path, design.make().state_shape, design.name)
    if args.policy is not None:
        schedule: Any = PolicySchedule.from_file(args.policy, model)
        source = f"policy {args.policy}"
    elif args.schedule is not None:
        schedule = parse_schedule(args.schedule, model)
        source = f"schedule {args.schedule}"
    elif args.spec is None:
        schedule, source = PolicySchedule.from_file(design.policy_path, model), f"policy {design.policy_file}"
    else:
        schedule, source = default_schedule(model)
    config = EpisodeConfig(
        blocks=args.blocks,
        seed=args.seed,
        patient=args.patient,
        episode=args.episode,
        schedule=schedule,
        abstraction=design.name,
        block_duration=args.block_duration,
        rest_between_blocks=args.rest,
        arm=args.arm,
    )
    schedule.check(model)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
    if replacing:
        print(f"replacing the recording {out}")
    duration = design.block_duration if args.block_duration is None else args.block_duration
    rest = design.rest_between_blocks if args.rest is None else args.rest
    print(
        f"episode {config.episode}: {plural(config.blocks, 'block')} x {duration:g} s, "
        f"patient {config.patient}, seed {config.seed}, {design.name} abstraction, {source}"
        + (f", {rest:g} s supported rest between blocks" if rest > 0 else "")
    )
    sys.stdout.flush()
    say_if_compiling("episode")
    print(block_header())
    sys.stdout.flush()
    start = time.perf_counter()
    result = run_episode(config, spec=model, recording=out, replace_recording=replacing, on_block=_print_block)
    wall = time.perf_counter() - start
    n = len(result.transitions)
    print(f"{plural(n, 'transition')}, episode {result.ended}, {wall:.1f} s wall time")
    if out is not None:
        print(f"recording: {out}  (sidecar {out.name}.blocks.jsonl)")
        print(f"open it with:  rerun {out}")
    return 0


def main() -> None:
    """Run as a script: ``python -m sims.cli.episode [options]``."""
    sys.exit(camdp(["episode", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
