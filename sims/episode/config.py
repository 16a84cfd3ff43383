"""The types of an episode: its configuration and what it returns.

:class:`EpisodeConfig` is sent to process-pool and Dask workers, so it (and the schedules and the
abstraction it holds) must stay picklable and defined at module level here. The loop that uses them
is :func:`sims.episode.loop.run_episode`; all four types are re-exported from :mod:`sims.episode.loop`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pandas as pd

from low_layer.model import ARMS, BUILT_IN_ARMS
from sims.designs import design_named
from sims.errors import SimsError
from sims.options import BLOCK_DURATION_ANY, REST, Count, check_study_arm
from sims.schedules import RandomSchedule

__all__ = ["BlockSummary", "EpisodeConfig", "EpisodeError", "EpisodeEvent", "EpisodeResult"]


class EpisodeError(SimsError):
    """A malformed episode configuration, a spec that does not fit the low layer, or a bad step."""


@dataclass(frozen=True)
class EpisodeConfig:
    """One episode (picklable, for process pools and Dask).

    Parameters
    ----------
    blocks : int
        Number of blocks to run.
    seed : int
        Base seed (with ``episode``) of every random choice.
    patient : str or PatientParams
        A ``low_layer.PATIENTS`` preset name or parameters.
    block_duration : float, optional
        Simulated seconds per block, > 0 and <= 3600 (:data:`sims.options.BLOCK_DURATION_ANY`;
        ``camdp episode`` takes 4 to 3600); ``None``: the design's (10 s clinical, 20 s nihss).
    episode : int
        Episode index, written in the ``episode`` column and mixed into the seed.
    schedule : Schedule
        ``PolicySchedule``, ``RandomSchedule``, ``FixedSchedule`` or ``EpsilonGreedySchedule``.
    abstraction : str or abstraction, optional
        What rates the blocks: a name of :data:`sims.designs.DESIGNS <sims.designs.table.DESIGNS>` (``"clinical"``,
        ``"nihss"``), an instance
        (:class:`sims.clinical.ClinicalAbstraction <sims.designs.clinical.ClinicalAbstraction>`,
        :class:`sims.abstraction.Abstraction`, with its own thresholds), or ``None``: the design
        whose abstraction has the spec's state shape (the default spec's: ``"clinical"``).
    max_failures : int
        Diverged blocks tolerated before the episode ends.
    rest_between_blocks : float, optional
        Supported rest between two block slots, s (:func:`low_layer.probe.supported_rest`; 0: none);
        ``None``: the design's (60 s clinical, none for nihss).
    arm : str
        The arm-exo model (:data:`low_layer.model.ARMS`): ``"arm_exo"`` (planar, the default) or
        ``"arm4"`` (the four-joint 3D arm).
    """

    blocks: int = 10
    seed: int = 0
    patient: Any = "moderate"
    block_duration: float | None = None
    episode: int = 0
    schedule: Any = field(default_factory=RandomSchedule)
    abstraction: Any = None
    max_failures: int = 3
    rest_between_blocks: float | None = None
    arm: str = "arm_exo"

    def __post_init__(self) -> None:
        Count(0).check(self.blocks, "EpisodeConfig.blocks", EpisodeError)
        Count(0).check(self.seed, "EpisodeConfig.seed", EpisodeError)
        Count(0).check(self.episode, "EpisodeConfig.episode", EpisodeError)
        Count(0).check(self.max_failures, "EpisodeConfig.max_failures", EpisodeError)
        if self.block_duration is not None:
            BLOCK_DURATION_ANY.check(self.block_duration, "EpisodeConfig.block_duration", EpisodeError)
        if self.rest_between_blocks is not None:
            REST.check(self.rest_between_blocks, "EpisodeConfig.rest_between_blocks", EpisodeError)
        if isinstance(self.abstraction, str):
            try:
                design_named(self.abstraction)
            except ValueError as exc:
                raise EpisodeError(f"EpisodeConfig.abstraction: {exc}") from None
        elif self.abstraction is not None and not callable(getattr(self.abstraction, "rate", None)):
            raise EpisodeError(
                f"EpisodeConfig.abstraction: expected a name or an abstraction, got {type(self.abstraction).__name__}"
            )
        check_study_arm(self.arm, "EpisodeConfig.arm", EpisodeError, built_in=BUILT_IN_ARMS, registered=ARMS)
        for name in ("choose", "check", "describe"):
            if not callable(getattr(self.schedule, name, None)):
                raise EpisodeError(f"EpisodeConfig.schedule: {type(self.schedule).__name__} has no {name}() method")


@dataclass(frozen=True)
class EpisodeEvent:
    """Something that happened in an episode.

    Attributes
    ----------
    time : float
        Episode time, s.
    block : int
    kind : str
        ``"policy_switch"``, ``"safety_stop"``, ``"diverged"``, ``"episode_end"`` or a low-layer event kind.
    level : str
        ``"INFO"``, ``"WARN"`` or ``"ERROR"``.
    message : str
    """

    time: float
    block: int
    kind: str
    level: str
    message: str


@dataclass(frozen=True)
class BlockSummary:
    """One block of an episode (also diverged ones, which have no transition row).

    Attributes
    ----------
    block : int
    strategy, controller : str
    status : str
        ``"ok"``, ``"safety_stop"`` or ``"diverged"`` (of a supported rest in the slot: of its hold).
    state, next_state : (int, int, int)
    actions : (int, int)
    rewards : (float, float, float)
    features : dict of str to float
        The rating's continuous quantities (the abstraction's ``features``; of a supported rest, its
        ``rest_features``).
    metrics : dict of str to float
        The low layer's block metrics.
    t_start, t_end : float
        Episode time, s.
    """

    block: int
    strategy: str
    controller: str
    status: str
    state: tuple[int, int, int]
    next_state: tuple[int, int, int]
    actions: tuple[int, int]
    rewards: tuple[float, float, float]
    features: dict[str, float]
    metrics: dict[str, float]
    t_start: float
    t_end: float


@dataclass(frozen=True, eq=False)
class EpisodeResult:
    """The outcome of :func:`~sims.episode.loop.run_episode`.

    Attributes
    ----------
    transitions : pandas.DataFrame
        One row per non-diverged block, columns
        :data:`high_layer.transitions.load.TRANSITION_COLUMNS <high_layer.transitions.schema.TRANSITION_COLUMNS>`.
    blocks : list of BlockSummary
    events : list of EpisodeEvent
    ended : {"completed", "too_many_failures"}
    recording : Path or None
    """

    transitions: pd.DataFrame
    blocks: list[BlockSummary]
    events: list[EpisodeEvent]
    ended: Literal["completed", "too_many_failures"]
    recording: Path | None = None
