"""Reading one transitions table file: ``.jsonl``, ``.csv`` or ``.parquet``.

- ``.jsonl``: one JSON object per line with the table's columns (the recorder's block sidecars are
  such files); a torn (unterminated, unparseable) last line is dropped and reported;
- ``.csv`` and ``.parquet`` tables with (at least) the table's columns.

:func:`read_transitions_file` picks the reader by suffix and validates the result
(:func:`high_layer.transitions.schema.validate_transitions`). Rerun recordings (``.rrd``) are not
read here: the recording format has one owner, :mod:`sims.recording`, whose ``load_transitions``
reads them and hands every other file to this module.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from high_layer.jsonfile import check_input_file, read_text
from high_layer.transitions.schema import TRANSITION_COLUMNS, TransitionsError, empty_transitions, validate_transitions

__all__ = ["IncompleteFile", "reject_booleans", "read_jsonl", "read_table", "read_transitions_file"]


@dataclass(frozen=True)
class IncompleteFile:
    """A file that lacked its end: what was read from it, and how much is lost.

    Attributes
    ----------
    path : str
        The file given.
    message : str
        One line naming the file and what was lost (or that nothing was).
    rows_read : int
        Rows in the table returned for it.
    rows_lost : int or None
        Rows known to be lost; None when nothing tells how many.
    source : str
        Where the rows came from: the file itself or a stand-in (a recording's sidecar).
    """

    path: str
    message: str
    rows_read: int
    rows_lost: int | None
    source: str


def reject_booleans(frame: pd.DataFrame, source: str) -> None:
    """Refuse a boolean in any transition column (``true`` is not the index 1, nor a reward of 1.0).

    Raises
    ------
    TransitionsError
        Naming ``source``, the 0-based row and the column.
    """
    for col in TRANSITION_COLUMNS:
        if col not in frame.columns:
            continue
        values = frame[col]
        if values.dtype == bool:
            rows = np.arange(len(values))
        elif values.dtype == object:
            rows = np.flatnonzero([isinstance(v, bool | np.bool_) for v in values.tolist()])
        else:
            continue
        if rows.size:
            row = int(rows[0])
            raise TransitionsError(f"{source}: row {row}, column {col}: expected a number, got a boolean")


def read_jsonl(path: str | os.PathLike[str]) -> tuple[pd.DataFrame, bool]:
    """Read a JSON-lines table (unvalidated).

    Returns
    -------
    frame : pandas.DataFrame
        One row per JSON object.
    torn : bool
        Whether a torn last line (unterminated and not valid JSON: the writer stopped in the middle
        of it) was dropped. Any other bad line is an error.
    """
    path = Path(path)
    text = read_text(path, kind="JSON-lines", error=TransitionsError)
    lines = text.split("\n")
    complete, tail = lines[:-1], lines[-1]  # tail is "" when the file ends with a newline
    rows = []
    for i, line in enumerate(complete):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            raise TransitionsError(f"{path}: line {i + 1}: invalid JSON ({exc.msg})") from None
        except RecursionError:
            raise TransitionsError(f"{path}: line {i + 1}: JSON nested too deep") from None
        if not isinstance(obj, dict):
            raise TransitionsError(f"{path}: line {i + 1}: expected a JSON object")
        rows.append(obj)
    torn = False
    if tail.strip():  # a line being written when the process died: kept only if it parses
        try:
            obj = json.loads(tail)
        except (json.JSONDecodeError, RecursionError):
            obj = None
        if isinstance(obj, dict):
            rows.append(obj)
        else:
            torn = True
    return (pd.DataFrame(rows) if rows else empty_transitions()), torn


def read_table(path: str | os.PathLike[str]) -> tuple[pd.DataFrame, IncompleteFile | None]:
    """Read a ``.jsonl``, ``.csv`` or ``.parquet`` file into an unvalidated frame.

    Returns
    -------
    frame : pandas.DataFrame
    incomplete : IncompleteFile or None
        For a JSON-lines file whose last line is torn.

    Raises
    ------
    TransitionsError
        If the file is missing, unreadable, of an unknown type or not parseable.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".rrd":
        raise TransitionsError(f"{path}: a Rerun recording: read it with sims.recording.load_transitions")
    check_input_file(path, kind="transitions", error=TransitionsError)
    if suffix == ".jsonl":
        frame, torn = read_jsonl(path)
        note = None
        if torn:
            note = IncompleteFile(
                str(path),
                f"{path}: its last line is torn (the writer stopped mid-line): 1 row lost, {len(frame)} read",
                len(frame),
                1,
                str(path),
            )
        return frame, note
    if suffix == ".csv":
        try:
            return pd.read_csv(path), None
        except (OSError, ValueError, pd.errors.ParserError) as exc:
            raise TransitionsError(
                f"{path}: cannot read CSV ({str(exc).splitlines()[0] if str(exc) else exc!r})"
            ) from None
    if suffix in (".parquet", ".pq"):
        try:
            return pd.read_parquet(path), None
        except (OSError, ValueError) as exc:
            raise TransitionsError(f"{path}: cannot read Parquet ({str(exc).splitlines()[0]})") from None
        except Exception as exc:  # pyarrow raises its own ArrowInvalid (a ValueError) or others
            raise TransitionsError(f"{path}: cannot read Parquet ({type(exc).__name__})") from None
    raise TransitionsError(f"{path}: unknown file type {suffix!r} (expected .jsonl, .csv or .parquet)")


def read_transitions_file(
    path: str | os.PathLike[str], *, sizes: Sequence[int] | Any | None = None
) -> tuple[pd.DataFrame, IncompleteFile | None]:
    """Read one ``.jsonl``, ``.csv`` or ``.parquet`` file into a validated table.

    Parameters
    ----------
    path : path-like
    sizes : (S0, Ss, S1, A0, A1) or CaMDP, optional
        Range check, as in :func:`~high_layer.transitions.schema.validate_transitions`.

    Returns
    -------
    table : pandas.DataFrame
        Sorted by ``(episode, block)``.
    incomplete : IncompleteFile or None
        Set when the file lacked its end (a torn last JSON line).

    Raises
    ------
    TransitionsError
        If the file is missing, unreadable, of an unknown type or malformed.
    """
    frame, note = read_table(path)
    reject_booleans(frame, str(path))
    table = validate_transitions(frame, source=str(path), sizes=sizes)
    return table.sort_values(["episode", "block"], kind="stable").reset_index(drop=True), note
