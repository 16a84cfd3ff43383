"""Turning a block's outcome into data and text: its transition row, recording fields, summary line.

Pure functions of the low layer's block result, the abstract states and the spec's labels, used by
the loop of :func:`sims.episode.loop.run_episode`; :func:`summary_table` (re-exported from
:mod:`sims.episode.loop`) is the CLI's per-block table.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from high_layer.joint import state_index
from high_layer.model import CaMDP, Labels
from high_layer.transitions.schema import COLUMN_DTYPES, TRANSITION_COLUMNS, TransitionRecord, empty_transitions
from sims.episode.config import EpisodeResult

__all__ = [
    "block_end",
    "block_metrics",
    "flat_state",
    "recording_extra",
    "state_text",
    "summary_table",
    "transition_row",
    "transitions_frame",
]


def block_metrics(result: Any) -> dict[str, float]:
    """The low layer's block metrics as a plain ``dict`` of ``str`` to ``float``."""
    return result.metrics.as_dict()


def block_end(result: Any, t0: float) -> float:
    """Episode time at the end of a block that started at ``t0`` (its trace's span plus one step), s."""
    time = np.asarray(result.trace.time, dtype=np.float64)
    if time.size >= 2:
        return t0 + float(time[-1] - time[0]) + float(time[1] - time[0])
    return t0 + float(result.duration)


def state_text(labels: Labels, s: tuple[int, int, int]) -> str:
    """An abstract state with its labels, for event messages: ``(s0, ss, s1) (S0 label; Ss label; S1 label)``."""
    lab = labels
    return f"{s} ({lab.S0[s[0]]}; {lab.Ss[s[1]]}; {lab.S1[s[2]]})"


def flat_state(model: CaMDP, state: tuple[int, int, int]) -> int:
    """Joint state number (C order over ``(s0, ss, s1)``, as :mod:`high_layer.joint`)."""
    return int(state_index(model, *state))


def transition_row(
    episode: int,
    block: int,
    state: tuple[int, int, int],
    actions: tuple[int, int],
    next_state: tuple[int, int, int],
    rewards: tuple[float, float, float],
) -> dict[str, Any]:
    """One row of the transitions table: a :class:`~high_layer.transitions.schema.TransitionRecord` as a dict."""
    return TransitionRecord.of(episode, block, state, actions, next_state, rewards).as_dict()


def recording_extra(
    model: CaMDP,
    state: tuple[int, int, int],
    next_state: tuple[int, int, int],
    strategy: str,
    controller: str,
    status: str,
    t_start: float,
    t_end: float,
) -> dict[str, Any]:
    """The fields the recording logs beside a block's transition row (flat states, labels, pair, times)."""
    labels = model.labels
    return {
        "state": flat_state(model, state),
        "state_next": flat_state(model, next_state),
        "s0_label": labels.S0[next_state[0]],
        "ss_label": labels.Ss[next_state[1]],
        "s1_label": labels.S1[next_state[2]],
        "strategy": strategy,
        "controller": controller,
        "status": status,
        "t_start": t_start,
        "t_end": t_end,
    }


def transitions_frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """The transitions table of an episode's rows, int64 indices and float64 rewards (empty if no rows)."""
    table = pd.DataFrame(rows, columns=list(TRANSITION_COLUMNS)) if rows else empty_transitions()
    return table.astype(dict(COLUMN_DTYPES))


def summary_table(result: EpisodeResult, labels: Mapping[str, Any] | None = None) -> str:
    """A plain-text per-block table of an episode (for the CLI)."""
    head = (
        f"{'block':>5}  {'strategy':<10} {'controller':<17} {'status':<11} {'state':<9} -> {'next':<9} "
        f"{'r0':>6} {'rs':>6} {'r1':>6}  {'rmse':>6} {'fatigue':>7}"
    )
    lines = [head, "-" * len(head)]
    for s in result.blocks:
        lines.append(
            f"{s.block:>5}  {s.strategy:<10} {s.controller:<17} {s.status:<11} {str(s.state):<9} -> "
            f"{str(s.next_state):<9} {s.rewards[0]:>6.3f} {s.rewards[1]:>6.3f} {s.rewards[2]:>6.3f}  "
            f"{s.metrics.get('tracking_rmse', float('nan')):>6.3f} {s.features.get('fatigue', float('nan')):>7.3f}"
        )
    return "\n".join(lines)
