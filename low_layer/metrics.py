"""Metrics of one exercise block, computed from its trace.

The metrics are the fields of :class:`low_layer.results.BlockMetrics` (with their units): tracking,
effort (patient and exo), fatigue, interaction and reflex torques, range of motion and the
patient's share of it. Every value is a finite float: an empty trace (a block that diverged at
once) gives zeros, and a non-finite value is replaced by 0. A new metric is a field there and one
line here.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .results import BlockMetrics, BlockTrace

__all__ = ["block_metrics"]


def _mean(x: NDArray[np.float64]) -> float:
    return float(np.mean(x)) if x.size else 0.0


def _peak(x: NDArray[np.float64]) -> float:
    return float(np.max(x)) if x.size else 0.0


def _finite(x: float | np.floating) -> float:
    v = float(x)
    return v if math.isfinite(v) else 0.0


@np.errstate(over="ignore", invalid="ignore")  # a wild trace's overflow ends as 0 (_finite), unwarned
def block_metrics(
    trace: BlockTrace, *, fatigue: float, assistance: float, effort_level: float, valid_duration: float
) -> BlockMetrics:
    """The metrics of a block (see :class:`~low_layer.results.BlockMetrics`), from its trace.

    Parameters
    ----------
    trace : BlockTrace
        The valid part of the block (T samples at the control rate, T may be 0).
    fatigue : float
        The patient's mean fatigued fraction MF at the end, 0..1.
    assistance : float
        The controller's assistance level at the end.
    effort_level : float
        The patient's slacking effort at the end.
    valid_duration : float
        Simulated time before a divergence, else the requested duration, s.

    Returns
    -------
    BlockMetrics
        All finite.
    """
    q, dq, q_ref = trace.q, trace.dq, trace.q_ref
    tau_v, tau_r, tau_e, tau_i = trace.tau_voluntary, trace.tau_reflex, trace.tau_exo, trace.tau_interaction
    rom = np.ptp(q, axis=0) if q.shape[0] else np.zeros(q.shape[1])
    w_pat = np.maximum(tau_v * dq, 0.0).sum(axis=0)
    w_exo = np.maximum(tau_i * dq, 0.0).sum(axis=0)
    share = np.where(w_pat + w_exo > 0, w_pat / np.maximum(w_pat + w_exo, 1e-300), 0.0)
    abs_i = np.abs(tau_i)
    return BlockMetrics(
        tracking_rmse=_finite(math.sqrt(_mean((q - q_ref) ** 2))),
        patient_effort=_finite(_mean(np.abs(tau_v))),
        exo_effort=_finite(_mean(np.abs(tau_e))),
        fatigue=_finite(fatigue),
        peak_interaction_torque=_finite(_peak(abs_i)),
        active_rom=_finite(np.mean(rom * share)),
        rom=_finite(np.mean(rom)),
        mean_interaction_torque=_finite(_mean(abs_i)),
        reflex_torque=_finite(_mean(np.abs(tau_r))),
        assistance=_finite(assistance),
        effort_level=_finite(effort_level),
        valid_duration=_finite(valid_duration),
    )
