"""A small bounded memo: what a block's setup computed before for the same inputs (model, patient, design).

Every block builds its patient and controllers anew, their state its own; their constants depend on
inputs that repeat from block to block (the same plant, patient and parameters), so the objects
that define those inputs (:class:`~low_layer.controllers.base.Plant`, :class:`~low_layer.patient.joints.PatientArm`)
keep what was computed for them in a :class:`BoundedMemo`. It holds at most ``size`` entries and
forgets the oldest first, so a long study whose patients change every session does not grow it.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Final, Generic, TypeVar

__all__ = ["MEMO_SIZE", "BoundedMemo"]

_V = TypeVar("_V")

#: Entries a memo keeps at most.
MEMO_SIZE: Final = 256


class BoundedMemo(Generic[_V]):
    """A mapping of at most ``size`` entries that forgets the oldest first (safe to share between threads).

    Parameters
    ----------
    size : int
        Entries kept at most, >= 1.

    Examples
    --------
    >>> memo = BoundedMemo(size=2)
    >>> memo.put("a", 1); memo.put("b", 2); memo.put("c", 3)
    >>> memo.get("a"), memo.get("c"), len(memo)
    (None, 3, 2)
    """

    def __init__(self, size: int = MEMO_SIZE) -> None:
        if size < 1:
            raise ValueError(f"size: expected >= 1, got {size!r}")
        self.size: Final = int(size)
        self._items: dict[Hashable, _V] = {}

    def __len__(self) -> int:
        return len(self._items)

    def get(self, key: Hashable) -> _V | None:
        """The value kept for ``key``, or None (``TypeError`` if ``key`` is not hashable)."""
        return self._items.get(key)

    def get_or_make(self, key: Hashable, make: Callable[[], _V]) -> _V:
        """The value kept for ``key``, else ``make()``, kept and returned (a key that cannot be hashed:
        ``make()`` each time, nothing kept).
        """  # noqa: D205
        try:
            value = self._items.get(key)
        except TypeError:
            return make()
        if value is None:
            value = make()
            self.put(key, value)
        return value

    def put(self, key: Hashable, value: _V) -> None:
        """Keep ``value`` for ``key``, forgetting the oldest entries beyond :class:`size <.BoundedMemo>`."""
        self._items[key] = value
        while len(self._items) > self.size:
            try:
                self._items.pop(next(iter(self._items)))
            except (StopIteration, KeyError, RuntimeError):  # another thread changed it meanwhile
                break
