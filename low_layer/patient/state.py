"""What a patient carries from one block to the next (:class:`~.PatientState`), and the patient's error class."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from low_layer.errors import LowLayerError, is_number

from .fatigue import FRESH

__all__ = ["PatientError", "PatientState"]


class PatientError(LowLayerError):
    """Bad arguments to the patient generator (names the argument)."""


def _frozen(x: ArrayLike, shape: tuple[int, ...], name: str) -> NDArray[np.float64]:
    try:
        arr = np.array(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise PatientError(f"{name}: not a numeric array") from None
    if arr.shape != shape and not (name == "reflex_history" and arr.ndim == 2 and arr.shape[1] == shape[1]):
        raise PatientError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise PatientError(f"{name}: non-finite values")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class PatientState:
    """What carries over from one block to the next.

    Attributes
    ----------
    fatigue : ndarray, shape (n_joints, 3)
        ``[MA, MR, MF]`` per joint (default: two fresh joints, ``(shoulder, elbow)``); each row sums to 1.
    effort : float
        Slacking effort level in [0, 1] (1 = full effort).
    reflex_history : ndarray, shape (d, n_joints), optional
        Joint velocities in the reflex delay line, oldest first (dropped if ``dt`` changes; default empty).
    noise_state : ndarray, shape (n_joints,), optional
        Values of the coloured noise processes (default zeros).
    time : float
        Simulated time the patient has lived through, s (blocks and rests).
    """

    fatigue: NDArray[np.float64] = field(default_factory=lambda: np.array([FRESH, FRESH]))
    effort: float = 1.0
    # None: filled in __post_init__ for the joint count of ``fatigue`` (always an array after it)
    reflex_history: NDArray[np.float64] = field(default=None, repr=False)  # type: ignore[arg-type]
    noise_state: NDArray[np.float64] = None  # type: ignore[assignment]
    time: float = 0.0

    @classmethod
    def fresh(cls, n_joints: int) -> PatientState:
        """A rested patient of ``n_joints`` joints (full effort, no fatigue, nothing in the delay line)."""
        if isinstance(n_joints, bool) or not isinstance(n_joints, int) or n_joints < 1:
            raise PatientError(f"n_joints: expected an int >= 1, got {n_joints!r}")
        return cls(fatigue=np.array([FRESH] * n_joints))

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return int(self.fatigue.shape[0])

    def __post_init__(self) -> None:
        try:
            n = int(np.shape(self.fatigue)[0]) if np.ndim(self.fatigue) == 2 else 2
        except (TypeError, ValueError):
            n = 2
        n = max(n, 1)
        fat = _frozen(self.fatigue, (n, 3), "fatigue")
        if np.any(fat < -1e-9) or np.any(fat > 1 + 1e-9):
            raise PatientError(f"fatigue: fractions must be in [0, 1], got {fat.tolist()}")
        sums = fat.sum(axis=1)
        bad = np.flatnonzero(np.abs(sums - 1.0) > 1e-6)
        if bad.size:
            raise PatientError(f"fatigue[{int(bad[0])}]: MA + MR + MF must be 1, got {sums[bad[0]]}")
        object.__setattr__(self, "fatigue", fat)
        if not (is_number(self.effort) and 0.0 <= self.effort <= 1.0):
            raise PatientError(f"effort: must be a number in [0, 1], got {self.effort!r}")
        object.__setattr__(self, "effort", float(self.effort))
        history = np.zeros((0, n)) if self.reflex_history is None else self.reflex_history
        noise = np.zeros(n) if self.noise_state is None else self.noise_state
        object.__setattr__(self, "reflex_history", _frozen(history, (0, n), "reflex_history"))
        object.__setattr__(self, "noise_state", _frozen(noise, (n,), "noise_state"))
        if not (is_number(self.time) and math.isfinite(self.time) and self.time >= 0):
            raise PatientError(f"time: must be a finite number >= 0 s, got {self.time!r}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PatientState):
            return NotImplemented
        return (
            self.effort == other.effort
            and self.time == other.time
            and np.array_equal(self.fatigue, other.fatigue)
            and np.array_equal(self.reflex_history, other.reflex_history)
            and np.array_equal(self.noise_state, other.noise_state)
        )

    @property
    def fatigued_fraction(self) -> float:
        """Mean fatigued fraction ``MF`` over the joints, in [0, 1]."""
        return float(self.fatigue[:, 2].mean())

    @property
    def capacity(self) -> NDArray[np.float64]:
        """Residual capacity ``MA + MR`` per joint, shape (n_joints,)."""
        return 1.0 - self.fatigue[:, 2]
