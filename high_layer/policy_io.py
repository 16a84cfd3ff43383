"""The policy file: a decentralized CaMDP policy as JSON.

Format (one JSON object)::

    {
      "pi0": [[a0, ...], ...],        # S0 rows x Ss columns: pi0[s0][ss], the patient's action
      "pi1": [[a1, ...], ...],        # S1 rows x Ss columns: pi1[s1][ss], the robot's action
      "labels": {"S0": [...], "Ss": [...], "S1": [...], "A0": [...], "A1": [...]}   # optional
    }

An action is an index into ``A0``/``A1`` or the action's label (e.g. ``"assist_as_needed"``); labels
are resolved against the model's labels when a model is given, else against the file's ``labels``.
Any other top-level key (``"comment"``, ``"source"``, ...) is kept in
:class:`Policy.meta <high_layer.policy_io.Policy>`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from high_layer.files import atomic_write_text
from high_layer.jsonfile import read_json
from high_layer.model import CaMDP, Labels, ModelError, check_policy

__all__ = ["Policy", "PolicyError", "load_policy", "policy_to_dict", "save_policy"]

_LABEL_KEYS: Final = ("S0", "Ss", "S1", "A0", "A1")
_MAX_ACTION_INDEX: Final = 2**31 - 1  # larger indices (1e300, 2**63) would overflow the int array


class PolicyError(ModelError):
    """A policy file cannot be read or does not fit the model; the message names the file and entry."""


@dataclass(frozen=True, eq=False)
class Policy:
    """A decentralized joint policy read from a file.

    Unpacks as ``pi0, pi1 = load_policy(path)``.

    Attributes
    ----------
    pi0 : ndarray of intp, shape (S0, Ss)
        ``pi0[s0, ss]``, the patient's action index.
    pi1 : ndarray of intp, shape (S1, Ss)
        ``pi1[s1, ss]``, the robot's action index.
    labels : dict of str to tuple of str
        The labels known for the policy (from the model if given, else from the file); may be empty.
    meta : dict
        Other top-level keys of the file.
    """

    pi0: NDArray[np.intp]
    pi1: NDArray[np.intp]
    labels: dict[str, tuple[str, ...]] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def __iter__(self) -> Iterator[NDArray[np.intp]]:
        yield self.pi0
        yield self.pi1


def _labels_dict(labels: Labels | Mapping[str, Sequence[str]] | None) -> dict[str, tuple[str, ...]]:
    if labels is None:
        return {}
    raw = labels.as_dict() if isinstance(labels, Labels) else dict(labels)
    return {k: tuple(str(x) for x in raw[k]) for k in _LABEL_KEYS if k in raw}


def _resolve(name: str, value: Any, actions: tuple[str, ...] | None, source: str) -> NDArray[np.intp]:
    """Turn a nested list of indices or labels into an int array (shape not yet checked)."""
    if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
        raise PolicyError(f"{source}: {name}: expected a list of lists (rows of actions)")
    widths = {len(row) for row in value}
    if len(widths) > 1:
        raise PolicyError(f"{source}: {name}: rows have different lengths {sorted(widths)}")
    width = widths.pop() if widths else 0
    out = np.zeros((len(value), width), dtype=np.intp)
    for i, row in enumerate(value):
        for j, a in enumerate(row):
            if isinstance(a, bool):
                raise PolicyError(f"{source}: {name}[{i}][{j}]: expected an action index or label, got {a!r}")
            if isinstance(a, str):
                if actions is None:
                    raise PolicyError(f"{source}: {name}[{i}][{j}]: action label {a!r} but no action labels known")
                if a not in actions:
                    raise PolicyError(f"{source}: {name}[{i}][{j}]: unknown action {a!r} (known: {', '.join(actions)})")
                out[i, j] = actions.index(a)
            elif isinstance(a, int) or (isinstance(a, float) and a.is_integer()):
                if a < 0:
                    raise PolicyError(f"{source}: {name}[{i}][{j}]: negative action index {a}")
                if a > _MAX_ACTION_INDEX:
                    raise PolicyError(f"{source}: {name}[{i}][{j}]: action index {a} is far beyond any action count")
                out[i, j] = int(a)
            else:
                raise PolicyError(f"{source}: {name}[{i}][{j}]: expected an action index or label, got {a!r}")
    return out


def policy_from_dict(data: Any, model: CaMDP | None = None, *, source: str = "policy") -> Policy:
    """Build a :class:`Policy` from a parsed policy object (see the module docstring for the format).

    Raises
    ------
    PolicyError
        On a missing key, a bad label or index, a wrong shape, or labels that contradict the model's.
    """
    if not isinstance(data, dict):
        raise PolicyError(f"{source}: expected a JSON object at top level, got {type(data).__name__}")
    for key in ("pi0", "pi1"):
        if key not in data:
            raise PolicyError(f"{source}: missing key {key}")
    file_labels = data.get("labels")
    if file_labels is not None:
        if not isinstance(file_labels, dict):
            raise PolicyError(f"{source}: labels: expected an object with keys {', '.join(_LABEL_KEYS)}")
        bad = sorted(set(file_labels) - set(_LABEL_KEYS))
        if bad:
            raise PolicyError(f"{source}: labels: unknown key(s) {', '.join(bad)}")
        for k, v in file_labels.items():
            if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
                raise PolicyError(f"{source}: labels.{k}: expected a list of strings")
    flabels = _labels_dict(file_labels)
    if model is not None:
        mlabels = _labels_dict(model.labels)
        for k, v in flabels.items():
            if v != mlabels[k]:
                raise PolicyError(f"{source}: labels.{k} {list(v)} differ from the model's {list(mlabels[k])}")
        labels = mlabels
    else:
        labels = flabels
    pi0 = _resolve("pi0", data["pi0"], labels.get("A0"), source)
    pi1 = _resolve("pi1", data["pi1"], labels.get("A1"), source)
    if model is not None:
        try:
            pi0, pi1 = check_policy(model, pi0, pi1)
        except ModelError as exc:
            raise PolicyError(f"{source}: {exc}") from None
    else:
        if pi0.shape[1] != pi1.shape[1]:
            raise PolicyError(f"{source}: pi0 has {pi0.shape[1]} columns (Ss) but pi1 has {pi1.shape[1]}")
        for name, pi, rows_key, act_key in (("pi0", pi0, "S0", "A0"), ("pi1", pi1, "S1", "A1")):
            if rows_key in labels and pi.shape[0] != len(labels[rows_key]):
                raise PolicyError(
                    f"{source}: {name} has {pi.shape[0]} rows but labels.{rows_key} has {len(labels[rows_key])}"
                )
            if "Ss" in labels and pi.shape[1] != len(labels["Ss"]):
                raise PolicyError(f"{source}: {name} has {pi.shape[1]} columns but labels.Ss has {len(labels['Ss'])}")
            if act_key in labels and pi.size and int(pi.max()) >= len(labels[act_key]):
                idx = tuple(int(i) for i in np.argwhere(pi >= len(labels[act_key]))[0])
                raise PolicyError(
                    f"{source}: {name}{list(idx)}: action {pi[idx]} is outside range({len(labels[act_key])})"
                )
        pi0.setflags(write=False)
        pi1.setflags(write=False)
    meta = {k: v for k, v in data.items() if k not in ("pi0", "pi1", "labels")}
    return Policy(pi0=pi0, pi1=pi1, labels=labels, meta=meta)


def load_policy(path: str | os.PathLike[str], model: CaMDP | None = None) -> Policy:
    """Read a policy file.

    Parameters
    ----------
    path : path-like
        The JSON policy file.
    model : CaMDP, optional
        When given, shapes and action ranges are checked against it and action labels are resolved
        against its labels (the file's labels, if any, must equal the model's).

    Returns
    -------
    Policy
        ``pi0`` (S0, Ss) and ``pi1`` (S1, Ss) as read-only intp arrays; unpacks as ``pi0, pi1``.

    Raises
    ------
    PolicyError
        Naming the file (and line/column for invalid JSON, the entry for bad actions).
    """
    data = read_json(path, kind="policy", error=PolicyError)
    return policy_from_dict(data, model, source=str(path))


def policy_to_dict(
    pi0: ArrayLike,
    pi1: ArrayLike,
    labels: Labels | Mapping[str, Sequence[str]] | None = None,
    *,
    actions_as: str = "index",
    meta: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The JSON object of a policy; ``actions_as="label"`` writes action labels instead of indices."""
    a0 = np.asarray(pi0, dtype=np.intp)
    a1 = np.asarray(pi1, dtype=np.intp)
    if a0.ndim != 2 or a1.ndim != 2:
        raise PolicyError(f"policy: pi0 and pi1 must be 2-D, got shapes {a0.shape} and {a1.shape}")
    lab = _labels_dict(labels)
    out: dict[str, Any] = dict(meta or {})
    if actions_as == "label":
        if "A0" not in lab or "A1" not in lab:
            raise PolicyError("policy: actions_as='label' needs labels A0 and A1")
        out["pi0"] = [[lab["A0"][a] for a in row] for row in a0.tolist()]
        out["pi1"] = [[lab["A1"][a] for a in row] for row in a1.tolist()]
    elif actions_as == "index":
        out["pi0"] = a0.tolist()
        out["pi1"] = a1.tolist()
    else:
        raise PolicyError(f"policy: actions_as must be 'index' or 'label', got {actions_as!r}")
    if lab:
        out["labels"] = {k: list(v) for k, v in lab.items()}
    return out


def save_policy(
    path: str | os.PathLike[str],
    pi0: ArrayLike,
    pi1: ArrayLike,
    labels: Labels | Mapping[str, Sequence[str]] | None = None,
    *,
    actions_as: str = "index",
    meta: Mapping[str, Any] | None = None,
) -> None:
    """Write a policy file (atomically), readable by :func:`load_policy`.

    Parameters
    ----------
    path : path-like
    pi0 : array_like of int, shape (S0, Ss)
    pi1 : array_like of int, shape (S1, Ss)
    labels : Labels or mapping, optional
        Written under ``"labels"`` (e.g. ``model.labels``).
    actions_as : {"index", "label"}
        Write actions as indices or as their labels.
    meta : mapping, optional
        Extra top-level keys (e.g. ``{"comment": "best decentralized of rehab_camdp.json"}``).
    """
    data = policy_to_dict(pi0, pi1, labels, actions_as=actions_as, meta=meta)
    rows = ",\n".join
    # one row of the policy per line keeps the file readable as a table
    body = {k: v for k, v in data.items() if k not in ("pi0", "pi1")}
    parts = [
        '  "pi0": [\n' + rows("    " + json.dumps(r) for r in data["pi0"]) + "\n  ]",
        '  "pi1": [\n' + rows("    " + json.dumps(r) for r in data["pi1"]) + "\n  ]",
    ]
    parts += [f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in body.items()]
    atomic_write_text(path, "{\n" + ",\n".join(parts) + "\n}\n")


__all__ += ["policy_from_dict"]
