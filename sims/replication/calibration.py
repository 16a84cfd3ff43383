"""Calibration of one recovery parameter on the protocols marked ``calibration`` (``camdp calibrate``).

The parameter card (``low_layer/patient/recovery/card.toml``) marks some entries ``calibrated``. Their
values are chosen by this command, re-runnable by anyone, on the protocols whose ``role`` is
``calibration`` only (a validation protocol is refused: a model tuned on a trial cannot be validated
on it). For each candidate factor ``f`` the calibration protocols are replicated with every patient's
draw of the parameter times ``f`` (:class:`~sims.replication.runner.ReplicationConfig`'s
``recovery_scale``; on a log-normal entry this moves the median and keeps the spread), each in its
own study directory ``DIR/factor-<f>`` (resumable). The loss of a factor is the mean over the
published rows of ``z^2``, ``z = (simulated - published) / se_published``, with ``se_published`` the
half-width of the published 95 % interval over 1.96; the best factor is the one of least loss on the
grid. The command does not edit the card: it prints the value to write there (``median x f``) and
writes ``DIR/calibration.json`` and ``DIR/calibration.md``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from low_layer.patient.recovery.card import load_card
from sims.replication.analysis import Z95
from sims.replication.course import ReplicationError
from sims.replication.protocol import Protocol
from sims.replication.runner import ReplicationConfig, run_replication
from sims.runtime.files import staged_outputs

__all__ = ["CalibrationResult", "calibrate", "row_loss"]


def row_loss(row: dict[str, Any]) -> float | None:
    """``z^2`` of one compared row (:func:`sims.replication.analysis.compare_row`); None without a number."""
    pub, sim = row["published"], row["simulated"]
    value, ci = (pub["value"], pub["ci"]) if row["compared_on"] == "points" else (pub["smd"], pub["smd_ci"])
    if value is None or ci is None or sim["value"] is None:
        return None
    se = (ci[1] - ci[0]) / (2.0 * Z95)
    return ((sim["value"] - value) / se) ** 2 if se > 0 else None


@dataclass(frozen=True)
class CalibrationResult:
    """The grid, its losses and the chosen factor (also ``DIR/calibration.json``).

    Attributes
    ----------
    parameter : str
    factors, losses : tuple of float
        The grid and each factor's mean ``z^2`` (NaN where no row could be compared).
    best : float
        The factor of least loss.
    card : dict
        The card entry (``dist``, ``args`` or ``value``) and the value to write (``suggested``).
    report : dict
    """

    parameter: str
    factors: tuple[float, ...]
    losses: tuple[float, ...]
    best: float
    card: dict[str, Any]
    report: dict[str, Any]


def _markdown(report: dict[str, Any]) -> str:
    lines = [
        f"# Calibration of `recovery.{report['parameter']}`",
        "",
        f"Protocols (role calibration): {', '.join(report['protocols'])}; seed {report['seed']}; "
        f"{report['blocks']} block(s) per session. Loss: mean over the published rows of z^2, "
        "z = (simulated - published) / (half-width of the published 95 % CI / 1.96).",
        "",
        "| Factor | Value | Loss | Rows (simulated vs published) |",
        "|---|---|---|---|",
    ]
    for g in report["grid"]:
        shown = [r for r in g["rows"] if r["simulated"] is not None]
        rows = "; ".join(f"{r['label']}: {r['simulated']:.2f} vs {r['published']:.2f}" for r in shown)
        loss = "n/a" if g["loss"] is None else f"{g['loss']:.2f}"
        lines.append(f"| {g['factor']:g} | {g['value']:.4g} | {loss} | {rows} |")
    card = report["card"]
    lines += ["", f"Best factor {report['best']:g}: write `{card['write']}` in the card's "
              f"`[recovery.{report['parameter']}]` (now `{card['now']}`).", ""]  # fmt: skip
    return "\n".join(lines)


def calibrate(
    protocols: Sequence[Protocol],
    parameter: str,
    factors: Sequence[float],
    directory: str | Path,
    executor: Executor | None = None,
    *,
    n: int | None = None,
    seed: int = 0,
    blocks: int = ReplicationConfig.blocks,
    block_duration: float = ReplicationConfig.block_duration,
    resume: bool = False,
    progress: bool = True,
    on_event: Callable[[str], None] | None = None,
) -> CalibrationResult:
    """Replicate the calibration protocols at every factor of the grid; choose the factor of least loss.

    Raises
    ------
    ReplicationError
        A protocol marked ``validation``, an unknown or uncalibrated parameter, an empty grid.
    """
    for p in protocols:
        if p.role != "calibration":
            raise ReplicationError(
                f"{p.path}: role {p.role!r}: only protocols marked calibration may be calibrated on "
                "(a validation trial is run after calibration, with its result reported as it comes out)"
            )
    entry = load_card().section("recovery").get(parameter)
    if entry is None:
        raise ReplicationError(f"recovery.{parameter}: not in the parameter card")
    if entry.origin != "calibrated":
        raise ReplicationError(
            f"recovery.{parameter}: its origin is {entry.origin!r}; only parameters marked calibrated are calibrated"
        )
    grid = sorted({float(f) for f in factors})
    if not grid:
        raise ReplicationError("--factors: at least one factor is needed")
    out = Path(directory)
    center = entry.center()
    rows_by_factor: list[dict[str, Any]] = []
    for f in grid:
        config = ReplicationConfig(protocols=tuple(protocols), n=n, seed=seed, blocks=blocks,
                                   block_duration=block_duration, recovery_scale=((parameter, f),))  # fmt: skip
        sub = out / f"factor-{f:g}"
        result = run_replication(config, sub, executor, resume=resume and (sub / "manifest.json").exists(),
                                 progress=progress, plots=False, on_event=on_event)  # fmt: skip
        rows = [r for p in result.report["protocols"] for r in p["rows"]]
        losses = [x for x in (row_loss(r) for r in rows) if x is not None]
        rows_by_factor.append(
            {
                "factor": f,
                "value": center * f,
                "loss": sum(losses) / len(losses) if losses else None,
                "failed": len(result.failed),
                "rows": [
                    {
                        "label": r["label"],
                        "simulated": r["simulated"]["value"],
                        "published": r["published"]["value"] if r["compared_on"] == "points" else r["published"]["smd"],
                        "z2": row_loss(r),
                    }
                    for r in rows
                ],
            }
        )
    losses = [g["loss"] if g["loss"] is not None else math.nan for g in rows_by_factor]
    finite = [(x, g["factor"]) for x, g in zip(losses, rows_by_factor, strict=True) if math.isfinite(x)]
    if not finite:
        raise ReplicationError("no factor of the grid gave a comparable row (every patient failed?)")
    best = min(finite)[1]
    if entry.dist == "lognormal":
        now, write = f"median = {entry.args[0]:g}", f"median = {entry.args[0] * best:.4g}"
    elif entry.value is not None:
        now, write = f"value = {entry.value:g}", f"value = {entry.value * best:.4g}"
    else:
        now, write = f"{entry.dist} {entry.args}", f"the {entry.dist} distribution scaled by {best:g}"
    card = {"dist": entry.dist, "args": list(entry.args), "value": entry.value, "now": now, "write": write}
    report = {
        "parameter": parameter,
        "protocols": [p.name for p in protocols],
        "seed": seed,
        "n": n,
        "blocks": blocks,
        "block_duration": block_duration,
        "grid": rows_by_factor,
        "best": best,
        "card": card,
    }
    with staged_outputs(out) as stage:  # each file replaced whole
        (stage / "calibration.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
        (stage / "calibration.md").write_text(_markdown(report), encoding="utf-8")
    return CalibrationResult(parameter, tuple(grid), tuple(losses), best, card, report)
