"""The transitions table: one row per block, the interchange format between simulator and estimator.

Columns (:data:`~high_layer.transitions.schema.TRANSITION_COLUMNS`): ``episode, block`` (identifiers), ``s0, ss, s1``
(abstract state at the start of the block), ``a0, a1`` (the patient's and the robot's action), ``s0_next,
ss_next, s1_next`` (abstract state at its end) and ``r0, rs, r1`` (reward components). Indices are
int64, rewards float64 and finite.

:func:`load_transitions` reads any mix of ``.jsonl``, ``.csv`` and ``.parquet`` tables (the readers
of one file: :mod:`high_layer.transitions.readers`) into one table. Another layer can hand it its
own reader of one file (``read_file=``): :mod:`sims.recording` does, to read Rerun recordings and
delegate everything else here. A file that lacked its end is never read silently: it is reported
with :class:`IncompleteInputWarning` and in ``table.attrs["incomplete"]``.

This module knows nothing of MuJoCo, of the simulator or of Rerun.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, Literal

import pandas as pd

from high_layer.transitions.readers import IncompleteFile, read_transitions_file
from high_layer.transitions.schema import (
    INDEX_COLUMNS,
    REWARD_COLUMNS,
    TRANSITION_COLUMNS,
    TransitionsError,
    empty_transitions,
    validate_transitions,
)

__all__ = [
    "INDEX_COLUMNS",
    "REWARD_COLUMNS",
    "TRANSITION_COLUMNS",
    "FileReader",
    "IncompleteFile",
    "IncompleteInputWarning",
    "TransitionsError",
    "TransitionsLoadError",
    "empty_transitions",
    "load_transitions",
    "read_transitions_file",
    "validate_transitions",
]

#: Reads one file into a validated table: ``read_file(path, sizes=...) -> (table, incomplete or None)``.
FileReader = Callable[..., tuple[pd.DataFrame, IncompleteFile | None]]


class IncompleteInputWarning(UserWarning):
    """An input file lacked its end; the message names it and how many rows were lost (or are unknown)."""


class TransitionsLoadError(TransitionsError):
    """Some of the files given to :func:`load_transitions` failed (``errors="raise"``).

    Attributes
    ----------
    errors : list of (str, str)
        ``(path, message)`` for each file that failed.
    loaded : pandas.DataFrame
        The table of the files that did load.
    """

    def __init__(self, errors: list[tuple[str, str]], loaded: pd.DataFrame) -> None:
        self.errors = errors
        self.loaded = loaded
        lines = "; ".join(msg for _, msg in errors)
        super().__init__(f"{len(errors)} of the transitions files failed to load: {lines}")


def load_transitions(
    paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    *,
    sizes: Sequence[int] | Any | None = None,
    errors: Literal["raise", "skip"] = "raise",
    read_file: FileReader = read_transitions_file,
    on_incomplete: Callable[[IncompleteFile], None] | None = None,
) -> pd.DataFrame:
    """Read tables into one transitions table (one row per block).

    Parameters
    ----------
    paths : path-like or iterable of path-like
        ``.jsonl``, ``.csv`` or ``.parquet`` tables, in any mix (and whatever ``read_file`` reads).
    sizes : (S0, Ss, S1, A0, A1) or CaMDP, optional
        When given, every state and action index is range-checked.
    errors : {"raise", "skip"}
        Every file is tried either way. ``"raise"``: if any failed, raise
        :class:`TransitionsLoadError` whose ``errors`` lists ``(path, message)`` per failed file and
        whose ``loaded`` holds the table of the others. ``"skip"``: return the table of the files that
        loaded; the failures are in ``table.attrs["load_errors"]``.
    read_file : callable
        The reader of one file (default :func:`~high_layer.transitions.readers.read_transitions_file`).
    on_incomplete : callable, optional
        Called with each :class:`~high_layer.transitions.readers.IncompleteFile` instead of warning (a command line
        prints its one-line message).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`~high_layer.transitions.schema.TRANSITION_COLUMNS`, files concatenated in the order given, each
        sorted by ``(episode, block)``. ``attrs["load_errors"]``: list of ``(path, message)``;
        ``attrs["incomplete"]``: one :class:`~high_layer.transitions.readers.IncompleteFile` per file that lacked its
        end (each also warned with :class:`IncompleteInputWarning`); ``attrs["salvaged"]``: their paths.

    Examples
    --------
    >>> table = load_transitions(["runs/a.parquet", "runs/b.csv"])  # doctest: +SKIP
    >>> table.groupby(["a0", "a1"]).rs.mean()  # doctest: +SKIP
    """
    if errors not in ("raise", "skip"):
        raise ValueError(f"errors: must be 'raise' or 'skip', got {errors!r}")
    if isinstance(paths, str | os.PathLike):
        paths = [paths]
    tables: list[pd.DataFrame] = []
    failed: list[tuple[str, str]] = []
    incomplete: list[IncompleteFile] = []
    for p in paths:
        try:
            table, note = read_file(Path(p), sizes=sizes)
        except TransitionsError as exc:
            failed.append((str(p), str(exc)))
            continue
        if note is not None:
            incomplete.append(note)
            if on_incomplete is None:
                warnings.warn(note.message, IncompleteInputWarning, stacklevel=3)
            else:
                on_incomplete(note)
        tables.append(table)
    result = pd.concat(tables, ignore_index=True) if tables else empty_transitions()
    result.attrs["load_errors"] = failed
    result.attrs["incomplete"] = incomplete
    result.attrs["salvaged"] = [note.path for note in incomplete]
    if failed and errors == "raise":
        raise TransitionsLoadError(failed, result)
    return result
