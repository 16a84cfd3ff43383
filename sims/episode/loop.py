"""A CaMDP-driven rehabilitation episode: policy -> (strategy, controller) -> block -> abstract state.

:func:`run_episode` is a short loop over :class:`sims.episode.stepper.EpisodeStepper` (which owns
the block step: seeds, divergence policy, abstraction, reward rule, rows and events; see its module
docstring) with the schedule choosing the actions, and the Rerun recorder and the progress bar as
observers of each step. Each block runs the low layer (:func:`low_layer.run_block <low_layer.block.run_block>`) with the
pair the schedule picks for the current abstract state, carries the patient's and controller's state
(fatigue, slacking, adaptation) into the next block, and appends one row to the transitions table
(:data:`high_layer.transitions.load.TRANSITION_COLUMNS <high_layer.transitions.schema.TRANSITION_COLUMNS>`), unless the
block diverged.

Randomness: :class:`sims.episode.seeds.EpisodeSeeds`, from ``SeedSequence([seed, episode])``. The
same config gives the same transitions bit for bit.

The public names of the pieces the loop uses are re-exported here: the config and result types
(:mod:`sims.episode.config`), the set-up before the first block (:mod:`sims.episode.setup`), the
per-block table (:mod:`sims.episode.rows`) and the schedules (:mod:`sims.schedules`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from high_layer.model import CaMDP
from high_layer.spec import camdp_to_dict
from low_layer.model import load_model
from sims.episode.config import BlockSummary, EpisodeConfig, EpisodeEvent, EpisodeResult
from sims.episode.outcome import StepOutcome
from sims.episode.rows import recording_extra, summary_table, transitions_frame
from sims.episode.setup import default_policy_path, default_spec_path, prepare
from sims.episode.stepper import EpisodeStepper
from sims.recording.recorder import EpisodeRecorder
from sims.schedules import EpsilonGreedySchedule, FixedSchedule, PolicySchedule, RandomSchedule, Schedule

__all__ = [
    "BlockSummary",
    "EpisodeConfig",
    "EpisodeEvent",
    "EpisodeResult",
    "EpsilonGreedySchedule",
    "FixedSchedule",
    "PolicySchedule",
    "RandomSchedule",
    "Schedule",
    "default_policy_path",
    "default_spec_path",
    "drive",
    "prepare",
    "run_episode",
    "steps",
    "summary_table",
]


def run_episode(
    config: EpisodeConfig,
    *,
    spec: CaMDP | str | Path | None = None,
    recording: str | Path | None = None,
    progress: bool = False,
    on_block: Callable[[StepOutcome], None] | None = None,
    replace_recording: bool = False,
) -> EpisodeResult:
    """Run one episode of blocks with the real low layer.

    Parameters
    ----------
    config : EpisodeConfig
    spec : CaMDP or path, optional
        The CaMDP whose labels name the actions (``A0`` = patient strategies, ``A1`` = controllers)
        and whose state shape matches the abstraction; default :func:`~sims.episode.setup.default_spec_path`.
    recording : path, optional
        Write the episode to this ``.rrd`` file while it runs (see :mod:`sims.recording.recorder`).
    progress : bool
        Show a tqdm progress bar on stderr.
    on_block : callable, optional
        Called with each block's :class:`~sims.episode.outcome.StepOutcome` as soon as it is
        recorded (the CLI prints its line then).
    replace_recording : bool
        Replace an existing recording at ``recording``; by default it is an error
        (:class:`sims.recording.guard.RecordingError`).

    Returns
    -------
    EpisodeResult
        ``len(result.transitions) == config.blocks`` unless blocks diverged (each diverged block
        consumes its index and gives no row).

    Raises
    ------
    EpisodeError
        If the spec's actions are not low-layer strategies/controllers, its state shape differs from
        the abstraction's, or the schedule does not fit it.
    """
    stepper = EpisodeStepper(config, spec)
    model = stepper.model
    assert model is not None  # a stepper on a spec
    observers: list[Callable[[StepOutcome], None]] = []
    recorder = bar = None
    try:
        if recording is not None:
            recorder = EpisodeRecorder(
                recording,
                recording_id=f"episode-{config.episode}-seed-{config.seed}",
                metadata=stepper.metadata(),
                spec=camdp_to_dict(model),
                policy=config.schedule.describe(),
                replace=replace_recording,
                arm=config.arm,
            )
            observers.append(functools.partial(_record, recorder, model))
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=int(config.blocks), desc=f"episode {config.episode}", unit="block", leave=False)
            observers.append(lambda _: bar.update(1))
        if on_block is not None:
            observers.append(on_block)
        rows: list[dict[str, Any]] = []
        blocks: list[BlockSummary] = []
        events: list[EpisodeEvent] = []
        for out in steps(stepper):  # keeps rows and summaries, not traces: memory of one block
            for observe in observers:
                observe(out)
            blocks.append(out.summary)
            events.extend(out.events)
            if out.row is not None:
                rows.append(out.row)
        end = stepper.end_event()
        if recorder is not None:
            recorder.log_events([(end.time, end.level, end.message)])
    finally:
        if bar is not None:
            bar.close()
        if recorder is not None:
            recorder.close()
    return EpisodeResult(
        transitions=transitions_frame(rows),
        blocks=blocks,
        events=[*events, end],
        ended=stepper.ended or "completed",
        recording=None if recording is None else Path(recording),
    )


def _record(recorder: Any, model: CaMDP, out: StepOutcome) -> None:
    """Observer: log a block's trace (a supported rest has none), events and (unless it diverged) its row."""
    s = out.summary
    if out.result is not None:
        trace = out.result.trace
        if not recorder.geometry_logged:
            recorder.log_geometry(_scene_model(recorder.arm), tuple(trace.body_names))
        recorder.log_trace(trace, s.t_start)
    recorder.log_events([(e.time, e.level, e.message) for e in out.events])
    if out.row is None:
        recorder.flush()
        return
    extra = recording_extra(model, s.state, s.next_state, s.strategy, s.controller, s.status, s.t_start, s.t_end)
    recorder.log_block(out.row, t_end=s.t_end, extra=extra)


@functools.lru_cache(maxsize=2)
def _scene_model(arm: str = "arm_exo") -> Any:
    """An arm's MuJoCo scene for the recording's geometry, compiled once per process (never mutated)."""
    return load_model(arm=arm)


def steps(
    stepper: EpisodeStepper,
    *,
    choose: Callable[[EpisodeStepper], tuple[int, int]] | None = None,
    patient: Callable[[EpisodeStepper], Any] | None = None,
) -> Iterator[StepOutcome]:
    """Step an episode to its end, yielding each slot's outcome (nothing is kept between slots).

    A consumer that keeps only what it needs (rows, summaries) runs in the memory of one block,
    however many blocks the episode has: an outcome holds its block's whole trace. ``choose`` and
    ``patient`` as in :func:`drive`.
    """
    while not stepper.done:
        a0, a1 = stepper.scheduled_actions() if choose is None else choose(stepper)
        yield stepper.step(a0, a1, patient=None if patient is None else patient(stepper))


def drive(
    stepper: EpisodeStepper,
    *,
    choose: Callable[[EpisodeStepper], tuple[int, int]] | None = None,
    patient: Callable[[EpisodeStepper], Any] | None = None,
    observers: Iterable[Callable[[StepOutcome], None]] = (),
) -> list[StepOutcome]:
    """Step an episode to its end; returns every slot's outcome (with its trace: for short episodes).

    Parameters
    ----------
    stepper : EpisodeStepper
        Reset (or fresh); stepped until :attr:`EpisodeStepper.done <sims.episode.stepper.EpisodeStepper.done>`.
    choose : callable, optional
        ``choose(stepper) -> (a0, a1)`` before each block (a per-block policy); default the config's
        schedule (:meth:`EpisodeStepper.scheduled_actions <sims.episode.stepper.EpisodeStepper.scheduled_actions>`).
    patient : callable, optional
        ``patient(stepper) -> PatientParams or None`` before each block (``None``: unchanged).
    observers : iterable of callable
        Each is called with every :class:`~sims.episode.outcome.StepOutcome`, in order (the recorder, a progress bar).
    """
    observers = tuple(observers)
    outcomes: list[StepOutcome] = []
    for out in steps(stepper, choose=choose, patient=patient):
        for observe in observers:
            observe(out)
        outcomes.append(out)
    return outcomes
