"""What one block slot of an episode gives: :class:`~.StepOutcome`, and :func:`~.rate_slot`, which makes it.

:func:`rate_slot` applies the stepper's divergence policy and the reward rule to a backend's
:class:`~sims.episode.backends.BlockRun`: a diverged slot gives no row and reward 0; a supported
rest the abstraction cannot rate gives no row either; any other slot gives its transition row, its
global reward and its events (the safety stop, the block line).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from high_layer.model import Labels, RewardRule
from sims.episode.backends import BlockRun
from sims.episode.config import BlockSummary, EpisodeEvent
from sims.episode.rows import state_text, transition_row

__all__ = ["Ended", "StepOutcome", "end_event", "rate_slot"]

Ended = Literal["completed", "too_many_failures"]


@dataclass(frozen=True)
class StepOutcome:
    """One block slot of an episode, as :meth:`sims.episode.stepper.EpisodeStepper.step` returns it.

    Attributes
    ----------
    summary : BlockSummary
        The block: pair, status, abstract state before/after, reward components, features,
        metrics, episode times (what :class:`EpisodeResult.blocks <sims.episode.config.EpisodeResult>` lists).
    row : dict or None
        The transition row (:func:`sims.episode.rows.transition_row`); ``None`` for a diverged
        block and for a supported rest the abstraction cannot rate.
    reward : float
        The global reward: ``(r0, rs, r1)`` combined by the spec's rule
        (:class:`high_layer.model.RewardRule`); 0 for a diverged block or an unrated rest.
    failures : int
        Diverged blocks so far in the episode, this one included.
    events : tuple of EpisodeEvent
        What happened in this slot (policy switch, low-layer events, safety stop, divergence, the
        block line, the supported rest before the next slot), in time order.
    done : bool
        The episode is over (``config.blocks`` slots run, or too many failures).
    ended : {"completed", "too_many_failures"} or None
        Why it is over; ``None`` while it goes on.
    result : object
        The low layer's ``BlockResult`` (physics backend, a block), else ``None`` (model backend, a
        supported rest).
    """

    summary: BlockSummary
    row: dict[str, Any] | None
    reward: float
    failures: int
    events: tuple[EpisodeEvent, ...]
    done: bool
    ended: Ended | None
    result: Any = None

    @property
    def block(self) -> int:
        """The block slot's index."""
        return self.summary.block

    @property
    def status(self) -> str:
        """``"ok"``, ``"safety_stop"`` or ``"diverged"``."""
        return self.summary.status

    @property
    def diverged(self) -> bool:
        """The simulation diverged (no transition row)."""
        return self.summary.status == "diverged"

    @property
    def state(self) -> tuple[int, int, int]:
        """The abstract state before the block."""
        return self.summary.state

    @property
    def next_state(self) -> tuple[int, int, int]:
        """The abstract state after it (the state before it, if it diverged)."""
        return self.summary.next_state

    @property
    def rewards(self) -> tuple[float, float, float]:
        """``(r0, rs, r1)`` (zeros if it diverged)."""
        return self.summary.rewards

    @property
    def truncated(self) -> bool:
        """For environments: the episode was cut (it never terminates), the same as :class:`done <.StepOutcome>`."""
        return self.done


def rate_slot(
    labels: Labels,
    rule: RewardRule,
    episode: int,
    block: int,
    actions: tuple[int, int],
    state: tuple[int, int, int],
    run: BlockRun,
    *,
    failures: int,
    t_start: float,
) -> tuple[dict[str, Any] | None, BlockSummary, float, tuple[EpisodeEvent, ...]]:
    """The row (or ``None``), summary, global reward and events of block slot ``block``.

    Parameters
    ----------
    labels : Labels
    rule : RewardRule
        Combines ``(r0, rs, r1)``.
    episode, block : int
    actions : (int, int)
    state : (int, int, int)
        The abstract state before the slot.
    run : BlockRun
    failures : int
        Diverged slots so far, this one included.
    t_start : float
        Episode time at the slot's start, s.
    """
    b, t_end = block, run.t_end
    strategy, controller = labels.A0[actions[0]], labels.A1[actions[1]]
    events: list[EpisodeEvent] = []
    row: dict[str, Any] | None = None
    nxt, rewards, feats, reward = state, (0.0, 0.0, 0.0), {}, 0.0
    if run.status == "diverged":
        message = (
            f"block {b}: simulation diverged ({failures} so far); no transition recorded, "
            "the next block starts from the state before it"
        )
        events.append(EpisodeEvent(t_end, b, "diverged", "ERROR", message))
    elif not run.rated:
        events.append(EpisodeEvent(t_end, b, "block", "INFO", f"block {b}: supported rest (not rated)"))
    else:
        nxt, rewards, feats = run.next_state, run.rewards, run.features
        row = transition_row(episode, b, state, actions, nxt, rewards)
        reward = float(rule.combine(*rewards))
        if run.status == "safety_stop":
            events.append(
                EpisodeEvent(t_end, b, "safety_stop", "WARN", f"block {b}: safety stop, exo ramped to transparent")
            )
        message = (
            f"block {b} {run.status}: {strategy}/{controller}: {state} -> {state_text(labels, nxt)}; "
            f"r = ({rewards[0]:.3f}, {rewards[1]:.3f}, {rewards[2]:.3f})"
        )
        events.append(EpisodeEvent(t_end, b, "block", "INFO", message))
    summary = BlockSummary(
        b, strategy, controller, run.status, state, nxt, actions, rewards, feats, run.metrics, t_start, t_end
    )
    return row, summary, reward, tuple(events)


def end_event(t: float, block: int, episode: int, ended: Ended | None, transitions: int, failures: int) -> EpisodeEvent:
    """The ``episode_end`` event: ``INFO`` if completed (or still going on), ``ERROR`` after too many failures."""
    why = ended or "completed"
    return EpisodeEvent(
        t,
        block,
        "episode_end",
        "INFO" if why == "completed" else "ERROR",
        f"episode {episode} {why}: {transitions} transitions, {failures} diverged blocks",
    )
