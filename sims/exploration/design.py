"""What an exploration runs: :class:`~.ExplorationDesign`, its balanced action sequences and its seed.

A design is sessions like a trial's (``blocks`` blocks of ``block_duration`` s, a supported rest of
``rest_between_blocks`` s between blocks, :func:`low_layer.probe.supported_rest`), each on a patient
drawn around a preset (:func:`low_layer.patient.params.sample_cohort`, its own seed stream, disjoint
from the trials'), whose impairment is rated by the session's unassisted probe. Actions are
*balanced*: every ``(strategy, controller)`` pair is tried equally often (:func:`session_actions`:
the blocks walk through random permutations of all pairs), and with probability ``repeat`` a block
repeats the previous pair, so that runs of active practice reach the tiring and fatigued states a
policy must decide in; ``warmup`` blocks of unassisted practice without rests before every other
session start it already tired.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from low_layer.model import ARMS, BUILT_IN_ARMS
from sims import options as rules

__all__ = [
    "EXPLORATION_SEED",
    "WARM_KEYS",
    "WARMUP_PAIR",
    "ExplorationDesign",
    "ExplorationError",
    "session_actions",
    "with_design",
]

#: Default seed of exploration (estimation) sessions; trials draw their cohorts from other streams.
EXPLORATION_SEED: Final = 5_000_011
#: The warm-up's blocks: unassisted active practice, ``(strategy, controller)``.
WARMUP_PAIR: Final = ("active", "resistive")
#: Features of the last warm-up block kept on every row of its session (:func:`~sims.exploration.rerate.rerate`
#: needs them).
WARM_KEYS: Final = ("fatigue", "participation", "share", "progress", "error", "assistance", "effort_level")


class ExplorationError(ValueError):
    """A bad exploration design or coverage input; the message names it."""


@dataclass(frozen=True)
class ExplorationDesign:
    """What :func:`~sims.exploration.session.explore` runs (see the module docstring).

    Parameters
    ----------
    presets : tuple of str
        Patient presets the sessions' patients scatter around.
    sessions : int
        Sessions per preset (one patient each).
    blocks : int
        Blocks per session.
    block_duration : float
        Simulated seconds per block.
    rest_between_blocks : float
        Supported rest between blocks, s (a trial's default is 60 s).
    strategies, controllers : tuple of str
        The patient's and the robot's actions (the CaMDP's ``A0`` and ``A1``). The strategy
        :data:`sims.episode.actions.REST` is a supported rest of ``block_duration`` s in place of
        the block (the exo holds the arm, the patient relaxes; the controller is moot); the others
        are ``low_layer`` strategies.
    repeat : float
        Probability that a block repeats the previous pair, in [0, 1).
    warmup : int
        Blocks of unassisted active practice (``resistive``, no rest between them, not rated and
        not recorded) before the first rated block of every ``warmup_every``-th session: they tire
        the patient, so that the rated blocks start in the tiring and fatigued states that a
        trial's between-block rests otherwise keep the sessions from reaching.
    warmup_every : int
        Every how many sessions (by index within a preset) start with the warm-up, >= 1.
    first_episode : int
        Episode index of the first session (to pool tables of several designs), >= 0.
    spread : float
        SD of the log-normal scatter of the patients around their preset.
    seed : int
    arm : str
        The arm-exo model (:data:`low_layer.model.ARMS`; default the planar ``"arm_exo"``).
    """

    presets: tuple[str, ...] = ("mild", "moderate", "severe")
    sessions: int = 8
    blocks: int = 12
    block_duration: float = 10.0
    rest_between_blocks: float = 60.0
    strategies: tuple[str, ...] = ("active", "rest")
    controllers: tuple[str, ...] = ("transparent", "assist_as_needed", "passive_tracking", "resistive")
    repeat: float = 0.5
    warmup: int = 0
    warmup_every: int = 2
    first_episode: int = 0
    spread: float = 0.15
    seed: int = EXPLORATION_SEED
    arm: str = "arm_exo"

    def __post_init__(self) -> None:
        for name in ("presets", "strategies", "controllers"):
            value = getattr(self, name)
            if isinstance(value, str) or not value:
                raise ExplorationError(f"ExplorationDesign.{name}: expected a non-empty sequence of names")
            object.__setattr__(self, name, tuple(str(v) for v in value))
        for name, lo in (
            ("sessions", 1),
            ("blocks", 1),
            ("seed", 0),
            ("warmup", 0),
            ("warmup_every", 1),
            ("first_episode", 0),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
                raise ExplorationError(f"ExplorationDesign.{name}: must be an int >= {lo}, got {v!r}")
        if not (np.isfinite(self.block_duration) and self.block_duration > 0):
            raise ExplorationError(f"ExplorationDesign.block_duration: must be > 0 s, got {self.block_duration!r}")
        if not (np.isfinite(self.rest_between_blocks) and self.rest_between_blocks >= 0):
            raise ExplorationError(
                f"ExplorationDesign.rest_between_blocks: must be >= 0 s, got {self.rest_between_blocks!r}"
            )
        rules.check_study_arm(self.arm, "ExplorationDesign.arm", ExplorationError, built_in=BUILT_IN_ARMS,
                              registered=ARMS)  # fmt: skip
        if not 0.0 <= self.repeat < 1.0:
            raise ExplorationError(f"ExplorationDesign.repeat: must be in [0, 1), got {self.repeat!r}")
        if not self.spread >= 0:
            raise ExplorationError(f"ExplorationDesign.spread: must be >= 0, got {self.spread!r}")
        if self.warmup and (WARMUP_PAIR[0] not in self.strategies or WARMUP_PAIR[1] not in self.controllers):
            raise ExplorationError(
                f"ExplorationDesign.warmup: the warm-up practises {WARMUP_PAIR[0]}/{WARMUP_PAIR[1]}, "
                "which must be among the strategies and controllers"
            )


def session_actions(n_blocks: int, n_a0: int, n_a1: int, repeat: float, rng: np.random.Generator) -> NDArray[np.intp]:
    """Balanced action sequence ``(n_blocks, 2)``: random permutations of all pairs, repeats with ``repeat``.

    Parameters
    ----------
    n_blocks : int
    n_a0, n_a1 : int
        Numbers of patient and robot actions.
    repeat : float
        Probability of repeating the previous pair.
    rng : numpy.random.Generator
    """
    pairs = np.array([(a, b) for a in range(n_a0) for b in range(n_a1)], dtype=np.intp)
    out = np.empty((n_blocks, 2), dtype=np.intp)
    deck: list[int] = []
    for b in range(n_blocks):
        if b > 0 and rng.random() < repeat:
            out[b] = out[b - 1]
            continue
        if not deck:
            deck = rng.permutation(len(pairs)).tolist()
        out[b] = pairs[deck.pop()]
    return out


def with_design(design: ExplorationDesign, **changes: Any) -> ExplorationDesign:
    """A copy of ``design`` with some fields changed (validated again)."""
    return dataclasses.replace(design, **changes)
