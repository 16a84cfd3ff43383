"""The transition record: one row of the transitions table, from which its columns and dtypes derive.

:class:`TransitionRecord` is the one definition of a transition (one block): ``episode, block``
(identifiers), ``s0, ss, s1`` (abstract state at the start of the block), ``a0, a1`` (the
patient's and the robot's action), ``s0_next, ss_next, s1_next`` (abstract state at its end) and
``r0, rs, r1`` (reward components). Everything else is derived from its fields:

* :data:`TRANSITION_COLUMNS` (the field names, in order) and :data:`COLUMN_DTYPES` (int64 for an
  ``int`` field, float64 for a ``float`` one); :data:`INDEX_COLUMNS` and :data:`REWARD_COLUMNS`;
* :data:`SIZE_OF`: which model size bounds each state and action column (a field's metadata);
* :func:`transitions_frame` (records to a typed table), :func:`empty_transitions`;
* :func:`validate_transitions` (any table to a checked, typed table) and :func:`transition_arrays`
  (any table to validated read-only column arrays, :class:`TransitionArrays`, the form the
  estimators take; pass one and it is not checked again).

Adding a column means adding a field here; readers (:mod:`high_layer.transitions.readers`), the
simulator's rows and the estimators follow. Index values are range-checked *before* any cast to
int64, so a value such as 1e20, 2^63 - 1, 2^64 or 1e300 is reported as written, never wrapped.

Building rows (for the simulator)::

    rec = TransitionRecord.of(episode, block, state, (a0, a1), next_state, (r0, rs, r1))
    table = transitions_frame([rec, ...])
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Final

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from high_layer.errors import HighLayerError
from high_layer.model import Sizes

__all__ = [
    "COLUMN_DTYPES",
    "INDEX_COLUMNS",
    "REWARD_COLUMNS",
    "SIZE_NAMES",
    "SIZE_OF",
    "TRANSITION_COLUMNS",
    "TransitionArrays",
    "TransitionRecord",
    "TransitionsError",
    "empty_transitions",
    "infer_sizes",
    "transition_arrays",
    "transitions_frame",
    "validate_transitions",
]

#: Names of the entries of :data:`~high_layer.model.Sizes`, in order.
SIZE_NAMES: Final = ("S0", "Ss", "S1", "A0", "A1")


def _bounded_by(size: str) -> dict[str, int]:
    """Field metadata: the position in :data:`~high_layer.model.Sizes` of the size that bounds the field."""
    return {"size": SIZE_NAMES.index(size)}


@dataclass(frozen=True)
class TransitionRecord:
    """One transition (one block): the row type of the transitions table.

    Attributes
    ----------
    episode, block : int
        Identifiers: the episode and the block's position in it.
    s0, ss, s1 : int
        Abstract state at the start of the block (patient-only, shared, robot-only factor).
    a0, a1 : int
        The patient's and the robot's action.
    s0_next, ss_next, s1_next : int
        Abstract state at the end of the block.
    r0, rs, r1 : float
        Reward components (finite).
    """

    episode: int
    block: int
    s0: int = field(metadata=_bounded_by("S0"))
    ss: int = field(metadata=_bounded_by("Ss"))
    s1: int = field(metadata=_bounded_by("S1"))
    a0: int = field(metadata=_bounded_by("A0"))
    a1: int = field(metadata=_bounded_by("A1"))
    s0_next: int = field(metadata=_bounded_by("S0"))
    ss_next: int = field(metadata=_bounded_by("Ss"))
    s1_next: int = field(metadata=_bounded_by("S1"))
    r0: float
    rs: float
    r1: float

    @classmethod
    def of(
        cls,
        episode: int,
        block: int,
        state: Sequence[int],
        actions: Sequence[int],
        next_state: Sequence[int],
        rewards: Sequence[float],
    ) -> TransitionRecord:
        """A record from ``state = (s0, ss, s1)``, ``actions = (a0, a1)``, ``next_state``, ``rewards``.

        Every value is converted with ``int`` or ``float`` (NumPy scalars become Python numbers).
        """
        s0, ss, s1 = (int(v) for v in state)
        a0, a1 = (int(v) for v in actions)
        n0, ns, n1 = (int(v) for v in next_state)
        r0, rs, r1 = (float(v) for v in rewards)
        return cls(int(episode), int(block), s0, ss, s1, a0, a1, n0, ns, n1, r0, rs, r1)

    def as_dict(self) -> dict[str, int | float]:
        """The record keyed by :data:`TRANSITION_COLUMNS` (plain Python numbers, JSON-ready)."""
        return {name: getattr(self, name) for name in TRANSITION_COLUMNS}


_FIELDS: Final = dataclasses.fields(TransitionRecord)
#: The columns of the transitions table, in order: the fields of :class:`TransitionRecord`.
TRANSITION_COLUMNS: Final = tuple(f.name for f in _FIELDS)
#: dtype of each column: int64 for the ``int`` fields, float64 for the ``float`` ones.
COLUMN_DTYPES: Final[Mapping[str, np.dtype[Any]]] = MappingProxyType(
    {f.name: np.dtype(np.int64 if f.type in ("int", int) else np.float64) for f in _FIELDS}
)
#: Integer (int64, non-negative) columns: identifiers, states and actions.
INDEX_COLUMNS: Final = tuple(c for c in TRANSITION_COLUMNS if COLUMN_DTYPES[c].kind == "i")
#: Reward (float64, finite) columns.
REWARD_COLUMNS: Final = tuple(c for c in TRANSITION_COLUMNS if COLUMN_DTYPES[c].kind == "f")
#: State and action columns -> position in :data:`~high_layer.model.Sizes` of the size that bounds them.
SIZE_OF: Final[Mapping[str, int]] = MappingProxyType(
    {f.name: f.metadata["size"] for f in _FIELDS if "size" in f.metadata}
)

#: Indices are int64: a value from here on cannot be represented and is rejected before the cast.
_INT64_LIMIT: Final = 2**63


class TransitionsError(HighLayerError):
    """A transitions file cannot be read or is malformed; the message names the file, row and column."""


def empty_transitions() -> pd.DataFrame:
    """An empty table with the right columns and dtypes."""
    return pd.DataFrame({c: np.zeros(0, dtype=COLUMN_DTYPES[c]) for c in TRANSITION_COLUMNS})


def transitions_frame(records: Iterable[TransitionRecord]) -> pd.DataFrame:
    """The typed transitions table of some records, in their order (empty table for none)."""
    rows = [dataclasses.astuple(r) for r in records]
    if not rows:
        return empty_transitions()
    cols = list(zip(*rows, strict=True))
    return pd.DataFrame(
        {c: np.asarray(v, dtype=COLUMN_DTYPES[c]) for c, v in zip(TRANSITION_COLUMNS, cols, strict=True)}
    )


def _normalize_sizes(sizes: Any) -> Sizes | None:
    if sizes is None:
        return None
    if hasattr(sizes, "sizes"):  # a CaMDP
        sizes = sizes.sizes
    try:
        out = tuple(int(n) for n in sizes)
    except (TypeError, ValueError):
        raise TransitionsError(f"sizes: expected 5 positive ints (S0, Ss, S1, A0, A1), got {sizes!r}") from None
    if len(out) != 5 or min(out) < 1:
        raise TransitionsError(f"sizes: expected 5 positive ints (S0, Ss, S1, A0, A1), got {sizes!r}")
    return out[0], out[1], out[2], out[3], out[4]


def _as_written(raw: Any) -> str:
    """A cell as its file wrote it, for messages (a float that is an integer keeps its exponent form)."""
    if isinstance(raw, np.generic):
        raw = raw.item()
    return repr(raw)


def _index_column(raw: pd.Series, col: str, source: str, bound: int | None, copy: bool) -> NDArray[np.int64]:
    """Check one index column and cast it to int64, comparing in the column's own number type first."""
    values = raw.to_numpy() if raw.dtype.kind in "iuf" else pd.to_numeric(raw, errors="coerce").to_numpy()
    limit = _INT64_LIMIT if bound is None else bound
    if values.dtype.kind in "iu":  # exact integers: compare as integers (no float rounding at 2^63)
        bad_value = values < 0
        over = values >= limit
    else:
        f = values.astype(np.float64) if values.dtype != object else np.array([_to_float(v) for v in values])
        bad_value = ~np.isfinite(f) | (f != np.round(f)) | (f < 0)
        # as a float, 2^63 - 1 rounds up to 2^63: a float index that large never fits int64 either
        with np.errstate(invalid="ignore"):
            over = ~bad_value & (f >= float(limit))
    bad = bad_value | over
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        written = _as_written(raw.iloc[row])
        if bad_value[row]:
            raise TransitionsError(f"{source}: row {row}, column {col}: expected a non-negative integer, got {written}")
        if bound is None:
            raise TransitionsError(
                f"{source}: row {row}, column {col}: index {written} does not fit a 64-bit integer (at most 2^63 - 1)"
            )
        k = SIZE_OF[col]
        raise TransitionsError(
            f"{source}: row {row}, column {col}: index {written} is outside range({bound}) ({SIZE_NAMES[k]} = {bound})"
        )
    return values.astype(np.int64, copy=copy)


def _to_float(value: Any) -> float:
    """A cell of an object column as a float (NaN if it is not a number); Python ints of any size stay ordered."""
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return float("inf") if isinstance(value, int) else float("nan")


def _reject_booleans(raw: pd.Series, col: str, source: str) -> None:
    """``true`` is neither the index 1 nor the reward 1.0: a boolean cell is refused, naming its row."""
    if raw.dtype == bool:
        rows = np.arange(len(raw))
    elif raw.dtype == object:
        rows = np.flatnonzero([isinstance(v, bool | np.bool_) for v in raw.tolist()])
    else:
        return
    if rows.size:
        raise TransitionsError(f"{source}: row {int(rows[0])}, column {col}: expected a number, got a boolean")


def _checked_columns(
    table: pd.DataFrame | Mapping[str, Any], source: str, bounds: Sizes | None, copy: bool = True
) -> dict[str, NDArray[Any]]:
    columns = table.columns if isinstance(table, pd.DataFrame) else table.keys()
    missing = [c for c in TRANSITION_COLUMNS if c not in columns]
    if missing:
        raise TransitionsError(f"{source}: missing column(s) {', '.join(missing)}")
    frame = table if isinstance(table, pd.DataFrame) else None
    out: dict[str, NDArray[Any]] = {}
    lengths = set()
    for col in TRANSITION_COLUMNS:
        raw = frame[col] if frame is not None else pd.Series(np.asarray(table[col]).reshape(-1))
        lengths.add(len(raw))
        _reject_booleans(raw, col, source)
        if COLUMN_DTYPES[col].kind == "i":
            bound = bounds[SIZE_OF[col]] if bounds is not None and col in SIZE_OF else None
            out[col] = _index_column(raw, col, source, bound, copy)
        else:
            if raw.dtype.kind in "iuf":
                values = raw.to_numpy(dtype=np.float64, copy=copy)
            else:
                values = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)
            bad = ~np.isfinite(values)
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                raise TransitionsError(
                    f"{source}: row {row}, column {col}: expected a finite reward, got {_as_written(raw.iloc[row])}"
                )
            out[col] = values
    if len(lengths) > 1:
        raise TransitionsError(f"{source}: columns have different lengths {sorted(lengths)}")
    return out


def validate_transitions(
    frame: pd.DataFrame, *, source: str = "table", sizes: Sequence[int] | Any | None = None
) -> pd.DataFrame:
    """Check a table and return it with exactly :data:`TRANSITION_COLUMNS` and their dtypes.

    Parameters
    ----------
    frame : pandas.DataFrame
        Any table with (at least) the transition columns; extra columns are dropped.
    source : str
        Where it came from (a file name), for error messages.
    sizes : (S0, Ss, S1, A0, A1) or CaMDP, optional
        When given, every state and action index must lie in its range; without it an index must
        still fit int64.

    Returns
    -------
    pandas.DataFrame
        A new table with a fresh ``RangeIndex``; int64 index columns, float64 rewards.

    Raises
    ------
    TransitionsError
        Naming ``source``, the 0-based data row and the column: a missing column, a boolean, a
        non-integer or negative index, an index out of range (the value as written, never a
        wrapped one), a non-numeric or non-finite reward.
    """
    return pd.DataFrame(_checked_columns(frame, source, _normalize_sizes(sizes)), columns=list(TRANSITION_COLUMNS))


@dataclass(frozen=True, eq=False)
class TransitionArrays:
    """A validated transitions table as one read-only array per column (what the estimators take).

    Index like a mapping: ``arrays["s0"]`` is an int64 array of shape ``(n,)``, ``arrays["r0"]``
    float64. Build it with :func:`transition_arrays`; passing one to an estimator skips the check.

    Attributes
    ----------
    columns : mapping of str to ndarray, shape (n,)
        Every column of :data:`TRANSITION_COLUMNS`.
    sizes : tuple of int or None
        The bounds the state and action columns were checked against (``None``: only int64).
    source : str
        Where the table came from, for messages.
    """

    columns: Mapping[str, NDArray[Any]]
    sizes: Sizes | None
    source: str

    def __getitem__(self, name: str) -> NDArray[Any]:
        """The column ``name``."""
        return self.columns[name]

    def __len__(self) -> int:
        """Number of transitions."""
        return len(self.columns[TRANSITION_COLUMNS[0]])

    def __iter__(self) -> Iterator[str]:
        """The column names, in order."""
        return iter(TRANSITION_COLUMNS)

    def frame(self) -> pd.DataFrame:
        """The table as a typed :class:`pandas.DataFrame` (a copy)."""
        return pd.DataFrame({c: np.array(self.columns[c]) for c in TRANSITION_COLUMNS})


def transition_arrays(
    table: TransitionArrays | pd.DataFrame | Mapping[str, Any],
    *,
    sizes: Sequence[int] | Any | None = None,
    source: str = "table",
    copy: bool = True,
) -> TransitionArrays:
    """Validate a transitions table once and return its columns as read-only arrays.

    Parameters
    ----------
    table : TransitionArrays, pandas.DataFrame or mapping of str to array_like
        Needs the columns :data:`TRANSITION_COLUMNS`, all of one length. A :class:`TransitionArrays`
        is returned as is when it was checked against the same ``sizes`` (or ``sizes`` is None);
        with other sizes only the state and action bounds are checked again.
    sizes : (S0, Ss, S1, A0, A1) or CaMDP, optional
        Bounds of the state and action columns.
    source : str
        Name of the table (e.g. its file) for messages.
    copy : bool
        Copy every column (the default). ``False`` keeps read-only views of columns that already
        have their dtype, for a caller that uses the arrays at once and does not keep them (the
        estimators do this): the table must not change while the arrays are in use.

    Raises
    ------
    TransitionsError
        As :func:`validate_transitions`.
    """
    bounds = _normalize_sizes(sizes)
    if isinstance(table, TransitionArrays):
        if bounds is None or bounds == table.sizes:
            return table
        for col, k in SIZE_OF.items():
            arr = table[col]
            over = np.flatnonzero(arr >= bounds[k])
            if over.size:
                row = int(over[0])
                raise TransitionsError(
                    f"{table.source}: row {row}, column {col}: index {arr[row]} is outside "
                    f"range({bounds[k]}) ({SIZE_NAMES[k]} = {bounds[k]})"
                )
        return TransitionArrays(table.columns, bounds, table.source)
    cols = {c: arr.view() for c, arr in _checked_columns(table, source, bounds, copy).items()}
    for arr in cols.values():  # a view's flags are its own: the caller's arrays stay writable
        arr.setflags(write=False)
    return TransitionArrays(MappingProxyType(cols), bounds, source)


def infer_sizes(arrays: TransitionArrays) -> Sizes:
    """Sizes ``(S0, Ss, S1, A0, A1)`` as one more than the largest index seen in each factor (at least 1)."""
    top = [1, 1, 1, 1, 1]
    for col, k in SIZE_OF.items():
        arr = arrays[col]
        if arr.size:
            top[k] = max(top[k], int(arr.max()) + 1)
    return top[0], top[1], top[2], top[3], top[4]
