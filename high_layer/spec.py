"""The CaMDP JSON spec file: ``load_camdp`` and ``save_camdp``.

A spec is one JSON object with exactly the keys ``gamma``, ``reward``, ``P0``, ``Ps``, ``P1``,
``R0``, ``Rs``, ``R1`` (nested lists in the index order of :class:`high_layer.model.CaMDP`) and an
optional ``labels`` object with any of the keys ``S0``, ``Ss``, ``S1``, ``A0``, ``A1``.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Final

import numpy as np

from high_layer.files import atomic_write_text
from high_layer.jsonfile import read_json
from high_layer.model import CaMDP, Labels, ModelError, RewardRule

__all__ = ["SpecError", "camdp_from_dict", "camdp_to_dict", "load_camdp", "save_camdp"]

_REQUIRED: Final = ("gamma", "reward", "P0", "Ps", "P1", "R0", "Rs", "R1")
_OPTIONAL: Final = ("labels",)
_LABEL_KEYS: Final = ("S0", "Ss", "S1", "A0", "A1")
_ARRAY_KEYS: Final = ("P0", "Ps", "P1", "R0", "Rs", "R1")
#: Largest value magnitude a spec may imply (max abs(r) / (1 - gamma)): far below float overflow, so
#: that every solver's sums and products stay finite.
MAX_VALUE_BOUND: Final = 1e150


def _is_number(value: Any) -> bool:
    """A JSON number: int or float, not a boolean (``True`` is an int to Python), not a string."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_numbers(value: Any, key: str) -> None:
    """Every leaf of a nested list is a JSON number; raise naming the first offender's index."""
    stack: list[tuple[Any, tuple[int, ...]]] = [(value, ())]
    while stack:
        item, where = stack.pop()
        if isinstance(item, list):
            stack.extend((sub, (*where, i)) for i, sub in reversed(list(enumerate(item))))
            continue
        at = key + "".join(f"[{i}]" for i in where)
        if not _is_number(item):  # non-finite numbers: the model names them (CaMDP's own check)
            what = "a boolean" if isinstance(item, bool) else f"{type(item).__name__} {json.dumps(item)[:40]}"
            raise SpecError(f"{at}: expected a number, got {what}")


def _check_value_bound(model: CaMDP) -> None:
    """Rewards whose discounted sums would overflow a float are refused (no NaN values downstream)."""
    with np.errstate(over="ignore", invalid="ignore"):
        peaks = [float(np.max(np.abs(r))) if r.size else 0.0 for r in (model.R0, model.Rs, model.R1)]
        one_step = math.prod(peaks) if model.reward == "product" else math.fsum(peaks)
        bound = one_step / (1.0 - model.gamma) if model.gamma < 1 else math.inf
    if not math.isfinite(bound) or bound > MAX_VALUE_BOUND:
        raise SpecError(
            f"rewards: their discounted values could reach {bound:.3g} (max |R0|, |Rs|, |R1| = "
            f"{peaks[0]:.3g}, {peaks[1]:.3g}, {peaks[2]:.3g}, gamma {model.gamma:g}), past the {MAX_VALUE_BOUND:.0e} "
            "a solver keeps finite: rescale the rewards"
        )


class SpecError(ModelError):
    """A spec file cannot be read or does not describe a valid CaMDP; the message names the file."""


def camdp_from_dict(data: Any, *, source: str = "spec") -> CaMDP:
    """Build a :class:`~high_layer.model.CaMDP` from a parsed spec object.

    Parameters
    ----------
    data : dict
        The parsed JSON object.
    source : str
        Where it came from, for error messages.

    Raises
    ------
    SpecError
        On missing or unknown keys, a value of the wrong JSON type (a boolean or string where a
        number belongs, e.g. ``"gamma": "0.9"`` or ``[true, false]``), a non-finite number, rewards
        whose discounted values would overflow (:data:`MAX_VALUE_BOUND`), or an invalid model.
    """
    if not isinstance(data, dict):
        raise SpecError(f"{source}: expected a JSON object at top level, got {type(data).__name__}")
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise SpecError(f"{source}: missing key(s) {', '.join(missing)}")
    unknown = sorted(set(data) - set(_REQUIRED) - set(_OPTIONAL))
    if unknown:
        raise SpecError(f"{source}: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(_REQUIRED + _OPTIONAL)})")
    arrays = {k: data[k] for k in _ARRAY_KEYS}
    try:
        if not _is_number(data["gamma"]):
            raise SpecError(f"gamma: expected a number, got {json.dumps(data['gamma'])[:40]}")
        if not isinstance(data["reward"], str):
            raise SpecError(f'reward: expected "product" or "sum", got {json.dumps(data["reward"])[:40]}')
        for key in _ARRAY_KEYS:
            if not isinstance(arrays[key], list):
                raise SpecError(f"{key}: expected nested lists of numbers, got {type(arrays[key]).__name__}")
            _check_numbers(arrays[key], key)
    except SpecError as exc:
        raise SpecError(f"{source}: {exc}") from None
    try:
        # sizes for default labels need a model; build once without labels, then with them
        model = CaMDP(**arrays, gamma=data["gamma"], reward=RewardRule.parse(data["reward"]))
        _check_value_bound(model)
        raw = data.get("labels")
        if raw is None:
            return model
        if not isinstance(raw, dict):
            raise ModelError(f"labels: expected an object with keys {', '.join(_LABEL_KEYS)}")
        bad = sorted(set(raw) - set(_LABEL_KEYS))
        if bad:
            raise ModelError(f"labels: unknown key(s) {', '.join(bad)} (allowed: {', '.join(_LABEL_KEYS)})")
        default = model.labels.as_dict()
        merged = {}
        for key in _LABEL_KEYS:
            val = raw.get(key, default[key])
            if not isinstance(val, list) or not all(isinstance(v, str) for v in val):
                raise ModelError(f"labels.{key}: expected a list of strings")
            merged[key] = tuple(val)
        return CaMDP(**arrays, gamma=data["gamma"], reward=RewardRule.parse(data["reward"]), labels=Labels(**merged))
    except (SpecError, ModelError) as exc:
        raise SpecError(f"{source}: {exc}") from None


def camdp_to_dict(model: CaMDP) -> dict[str, Any]:
    """The spec object of a model (the inverse of :func:`camdp_from_dict`)."""
    return {
        "gamma": model.gamma,
        "reward": model.reward,
        "P0": model.P0.tolist(),
        "Ps": model.Ps.tolist(),
        "P1": model.P1.tolist(),
        "R0": model.R0.tolist(),
        "Rs": model.Rs.tolist(),
        "R1": model.R1.tolist(),
        "labels": model.labels.as_dict(),
    }


def load_camdp(path: str | os.PathLike[str]) -> CaMDP:
    """Read a CaMDP spec file.

    Raises
    ------
    SpecError
        If the file is missing, unreadable, not valid JSON (e.g. truncated) or not a valid CaMDP;
        the message names the file and, for JSON errors, the line and column.
    """
    data = read_json(path, kind="spec", error=SpecError)
    return camdp_from_dict(data, source=str(path))


def save_camdp(model: CaMDP, path: str | os.PathLike[str]) -> None:
    """Write a model as a spec file (atomically and fsynced: a partial file never replaces a good one)."""
    atomic_write_text(path, json.dumps(camdp_to_dict(model), indent=1) + "\n")
