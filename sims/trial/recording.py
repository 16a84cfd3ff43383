"""The Rerun recording of a trial (``DIR/trial.rrd``): sessions and probes on a timeline, per patient.

Timelines: ``probe`` (sequence: ``2 s`` = the probe at the start of session ``s + 1``, ``2 s + 1``
the one at its end, ``2 S`` the post-course probe) and ``day`` (duration since the first session; a
session's end probe is placed an hour after its start).

=======================================  ========================================================
entity                                   content
=======================================  ========================================================
``/trial/<policy>/mean``, ``/ci``        mean FM-proxy change from baseline over the patients and its
                                         95 % t interval, at the rested probes (Scalars)
``/trial/<policy>/fm_proxy/<k>``         patient ``k``'s FM proxy at every probe (start and end of
                                         each session, post-course)
``/trial/<policy>/change/<k>``           the same as change from the patient's baseline
``/trial/<policy>/dose/<k>``             active repetitions of each session (at its end probe)
``/trial/<policy>/strength/<k>``         strength factor per joint at the end of each session
``/events``                              ``TextLog``: one line per session and per post-course probe
``/meta``                                the trial's configuration and comparisons (Markdown ``TextDocument``)
=======================================  ========================================================

The default blueprint shows the policies' mean curves (one colour per policy, the figures' colours),
the event log and the configuration beside one tab per policy with every patient's change (thin grey),
the mean (thick, the policy's colour) and its 95 % interval (a thin pair in the dimmed colour); every
plot spans the whole trial.

Everything is logged with ``send_columns`` once the courses are finished (the client writes it; the
workers never touch the file), through the project's one writer of ``.rrd`` files
(:class:`sims.recording.writer.RrdWriter`: lock, no silent overwrite, bounded flushes after each
policy, verification after the last one, one-line errors). :func:`read_trial_recording` reads the
per-patient probe series back into a table through :func:`sims.recording.reader.read_store`, and
refuses a file that is not whole.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from datetime import timedelta
from pathlib import Path
from typing import Any, Final

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from sims.recording.framing import RrdFramingError, scan_rrd
from sims.recording.metadoc import metadata_markdown
from sims.recording.reader import entity_columns, read_store
from sims.recording.writer import RrdWriter
from sims.trial.config import TrialConfig
from sims.trial.endpoints import endpoint
from sims.trial.policies import policy_key
from sims.trial.report import policy_colors, short_labels
from sims.trial.results import CourseResult

__all__ = ["APPLICATION_ID", "read_trial_recording", "trial_markdown", "write_trial_recording"]

APPLICATION_ID: Final = "camdp-rehab-trial"
_HOUR: Final = 1.0 / 24.0


def _whole(timeline: str) -> rrb.VisibleTimeRange:
    return rrb.VisibleTimeRange(timeline, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())


def _series_view(origin: str, contents: list[str], name: str) -> rrb.TimeSeriesView:
    """A plot of the whole trial on both timelines, its legend top left (changes start at 0 and mostly rise)."""
    return rrb.TimeSeriesView(
        origin=origin,
        contents=contents,
        name=name,
        time_ranges=[_whole("probe"), _whole("day")],
        plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.LeftTop, visible=True),
    )


def _blueprint(keys: Sequence[str], names: Sequence[str]) -> rrb.Blueprint:
    labels = short_labels(names)
    overview = _series_view(
        "/trial", [f"/trial/{k}/mean" for k in keys], "mean FM-proxy change from baseline, every policy"
    )
    tabs = [
        _series_view(
            f"/trial/{k}",
            [f"/trial/{k}/change/**", f"/trial/{k}/mean", f"/trial/{k}/ci"],
            f"{labels[n]}: every patient, mean, 95 % CI",
        )
        for k, n in zip(keys, names, strict=True)
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                overview,
                rrb.TextLogView(origin="/events", name="events"),
                rrb.TextDocumentView(origin="/meta", name="trial"),
            ),
            rrb.Tabs(*tabs),
            column_shares=[1, 1],
        ),
        collapse_panels=True,
    )


def _rgba(hex_color: str, alpha: float = 1.0) -> list[int]:
    r, g, b = (int(hex_color[i : i + 2], 16) for i in (1, 3, 5))
    return [r, g, b, round(255 * alpha)]


def _dimmed(hex_color: str, towards: float = 0.55) -> list[int]:
    """``hex_color`` mixed with white: the interval's pair of lines, visibly the mean's but fainter."""
    r, g, b = (round(int(hex_color[i : i + 2], 16) * (1 - towards) + 255 * towards) for i in (1, 3, 5))
    return [r, g, b, 255]


def trial_markdown(report: Mapping[str, Any]) -> str:
    """The trial's configuration, endpoint and paired comparisons as a Markdown page (the ``/meta`` document)."""
    head = {"endpoint": report["endpoint"], "config": report["config"]}
    lines = [metadata_markdown(head, "CaMDP virtual trial", "Trial")]
    comps = report.get("comparisons") or []
    if comps:
        measure = endpoint(report["endpoint"]).quantity
        lines += [f"## Paired comparisons (a - b, {measure})", "", "| a | b | difference | 95 % t CI | p |",
                  "| --- | --- | --- | --- | --- |"]  # fmt: skip
        for c in comps:
            lo, hi = c["ci"]
            ci = "-" if lo is None else f"[{lo:.2f}, {hi:.2f}]"
            diff = "-" if c["diff"] is None else f"{c['diff']:+.2f}"
            p = "-" if c.get("p_value") is None else f"{c['p_value']:.3g}"
            lines.append(f"| {c['a']} | {c['b']} | {diff} | {ci} | {p} |")
    return "\n".join(lines) + "\n"


def _days(values: Sequence[float]) -> rr.TimeColumn:
    return rr.TimeColumn("day", duration=[timedelta(days=float(v)) for v in values])


def write_trial_recording(
    path: str | Path,
    config: TrialConfig,
    courses: Mapping[str, Sequence[CourseResult | None]],
    report: Mapping[str, Any],
    *,
    replace: bool = True,
) -> Path:
    """Write the trial's recording to ``path`` and return it.

    Parameters
    ----------
    path : path-like
        The ``.rrd`` file (``DIR/trial.rrd``).
    config, courses, report
        The trial's configuration, its finished courses per policy (None for a failed one) and its
        report (:func:`sims.trial.report.write_report`).
    replace : bool
        Replace an existing recording. True by default: the trial's folder belongs to its run (the
        runner refuses a folder holding another trial unless resuming it), and a resumed or re-run
        trial writes its recording again.

    Raises
    ------
    RecordingError
        If another process writes the file, the disk is full or read-only, or the file is not whole
        after its last flush (one line naming the file).
    """
    keys = [policy_key(n) for n in config.policies]
    done = [0]
    with RrdWriter(
        path,
        application_id=APPLICATION_ID,
        recording_id=f"trial-seed-{config.seed}",
        blueprint=_blueprint(keys, config.policies),
        replace=replace,
        contents=lambda: f"series of {done[0]} of the {len(keys)} policies",
        redo="run the trial again with --resume",
    ) as writer:
        _log_trial(writer, config, courses, report, done)
    return Path(path)


def _log_trial(
    writer: RrdWriter,
    config: TrialConfig,
    courses: Mapping[str, Sequence[CourseResult | None]],
    report: Mapping[str, Any],
    done: list[int],
) -> None:
    """Log the trial's layout (module docstring) through ``writer``, flushing after each policy."""
    keys = [policy_key(n) for n in config.policies]
    gap = config.hours_between_sessions / 24.0
    S = config.sessions
    rec = writer.stream
    rec.log("/meta", rr.TextDocument(trial_markdown(report), media_type=rr.MediaType.MARKDOWN), static=True)
    colors = policy_colors(config.policies)
    rested = 2 * np.arange(S + 1)  # probe index of each rested assessment (session starts, post)
    events: list[tuple[int, float, str]] = []

    def send(entity: str, probe: Any, day: Any, values: Any) -> None:
        idx = [rr.TimeColumn("probe", sequence=np.asarray(probe, dtype=np.int64)), _days(day)]
        rec.send_columns(entity, indexes=idx, columns=rr.Scalars.columns(scalars=np.asarray(values, float)))

    for name, key in zip(config.policies, keys, strict=True):
        curve = report["policies"][name]["curve"]
        if curve:
            day0 = (rested // 2) * gap
            color = colors[name]
            mean_line = rr.SeriesLines(names=[f"{name}: mean"], colors=[_rgba(color)], widths=[3.0])
            rec.log(f"/trial/{key}/mean", mean_line, static=True)
            send(f"/trial/{key}/mean", rested, day0, [c["mean"] for c in curve])
            ci_lines = rr.SeriesLines(  # a dimmed, thin pair in the mean's colour: read as its bounds, not as data
                names=[f"{name}: 95 % CI low", f"{name}: 95 % CI high"], colors=[_dimmed(color)] * 2, widths=[1.0] * 2
            )
            rec.log(f"/trial/{key}/ci", ci_lines, static=True)
            send(f"/trial/{key}/ci", rested, day0, [[np.nan if v is None else v for v in c["ci"]] for c in curve])
        for c in courses[name]:
            if c is None:
                continue
            k = c.index
            sess = c.sessions
            fm = [p.fm_proxy for s in sess for p in s.probes()]
            fm.append(c.post.fm_proxy)
            probe = np.arange(2 * len(sess) + 1)
            day = (probe // 2) * gap + (probe % 2) * _HOUR  # a session's end probe an hour after its start
            label = f"patient {k} ({c.patient})"
            patient_line = rr.SeriesLines(names=[label], colors=[[150, 150, 150, 255]], widths=[0.75])
            for what, values in (("fm_proxy", fm), ("change", np.asarray(fm) - c.baseline.fm_proxy)):
                rec.log(f"/trial/{key}/{what}/{k:03d}", patient_line, static=True)
                send(f"/trial/{key}/{what}/{k:03d}", probe, day, values)
            ends = 2 * np.arange(len(sess)) + 1
            rec.log(f"/trial/{key}/dose/{k:03d}", rr.SeriesLines(names=[label]), static=True)
            send(f"/trial/{key}/dose/{k:03d}", ends, day[ends], [s.counts.active_repetitions for s in sess])
            rec.log(f"/trial/{key}/strength/{k:03d}", rr.SeriesLines(names=[f"{label} shoulder", f"{label} elbow"]),
                    static=True)  # fmt: skip
            send(f"/trial/{key}/strength/{k:03d}", ends, day[ends], [s.strength for s in sess])
            who = f"{name} patient {k} ({c.patient})"
            for s, x in enumerate(sess):
                fm0, fm1 = (p.fm_proxy for p in x.probes())
                text = (
                    f"{who} session {s + 1}: probe FM {fm0:.1f} -> {fm1:.1f}, "
                    f"{x.counts.active_repetitions:.0f} active repetitions, {x.counts.safety_stops} safety stops"
                )
                events.append((2 * s + 1, float(day[2 * s + 1]), text))
            text = f"{who} post-course probe FM {c.post.fm_proxy:.1f} (endpoint {c.endpoint:+.2f})"
            events.append((2 * S, S * gap, text))
        writer.flush()  # this policy's series are on disk (and fd 2 given back)
        done[0] += 1
        rec = writer.stream  # the same stream; fd 2 captured again until the next flush
    if events:
        events.sort(key=lambda e: e[0])
        rec.send_columns(
            "/events",
            indexes=[rr.TimeColumn("probe", sequence=[e[0] for e in events]), _days([e[1] for e in events])],
            columns=rr.TextLog.columns(text=[e[2] for e in events], level=["INFO"] * len(events)),
        )


def read_trial_recording(path: str | Path) -> pd.DataFrame:
    """Read the per-patient probe series of a trial recording back.

    Returns
    -------
    pandas.DataFrame
        Columns ``policy`` (key), ``patient`` (index), ``probe`` (the timeline's index), ``fm_proxy``:
        one row per logged probe, sorted.

    Raises
    ------
    OSError
        If the file cannot be read as a recording, or is not whole (cut, or its writer stopped
        before closing it): its probe series would be silently short.
    """
    path = Path(path)

    def refused(why: object) -> OSError:
        return OSError(f"{path}: cannot read the trial recording ({str(why).removeprefix(f'{path}: ')})")

    try:
        framing = scan_rrd(path)
    except RrdFramingError as exc:
        raise refused(exc) from None
    if framing.state != "whole":
        raise refused(f"it {framing.describe()}")
    try:
        table = read_store(path).reader(index="probe").to_pandas()
    except Exception as exc:  # read_store's OSError, or the query's own error on a bad store
        raise refused(exc) from None
    rows = []
    for entity, col in entity_columns(table, "Scalars:scalars").items():
        parts = entity.split("/")  # ['', 'trial', key, 'fm_proxy', k]: this module's layout
        if not (len(parts) == 5 and parts[1] == "trial" and parts[3] == "fm_proxy"):
            continue
        key, k = parts[2], int(parts[4])
        for seq, val in zip(table["probe"], table[col], strict=True):
            if val is None or (isinstance(val, float) and np.isnan(val)):
                continue
            for v in np.atleast_1d(np.asarray(val, dtype=float)).ravel():
                rows.append((key, k, int(seq), float(v)))
    return pd.DataFrame(rows, columns=["policy", "patient", "probe", "fm_proxy"]).sort_values(
        ["policy", "patient", "probe"], ignore_index=True
    )
