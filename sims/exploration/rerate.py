"""Rating an exploration table again with other thresholds, from its stored block features (no simulation)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pandas as pd

from sims.designs import ClinicalAbstraction
from sims.exploration.design import WARM_KEYS, ExplorationError

__all__ = ["rerate"]


def rerate(table: pd.DataFrame, abstraction: ClinicalAbstraction) -> pd.DataFrame:
    """The table's transitions rated again by ``abstraction`` from the stored block features (no simulation).

    Uses the ``f_*`` feature columns, ``impairment`` and ``status`` of :func:`~sims.exploration.session.explore`'s rows;
    each session's first state is
    :meth:`ClinicalAbstraction.initial_state <sims.designs.clinical.ClinicalAbstraction.initial_state>` of its
    impairment (or the rating of its last warm-up block, ``warm_*`` columns), every later state the previous row's next
    state.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`~sims.exploration.session.explore`, ordered by ``(episode, block)``.
    abstraction : ClinicalAbstraction
        Thresholds and rewards to apply (its ``impairment`` is ignored: each row has its own).

    Returns
    -------
    pandas.DataFrame
        A copy with ``s0, ss, s1, s0_next, ss_next, s1_next, r0, rs, r1`` replaced.
    """
    keys = ("fatigue", "participation", "share", "progress", "error", "assistance", "effort_level")
    missing = [f"f_{k}" for k in keys if f"f_{k}" not in table] + [
        c for c in ("impairment", "status", "episode") if c not in table
    ]
    if missing:
        raise ExplorationError(f"table: missing columns {missing} (not a table of sims.exploration.explore)")
    out = table.copy()
    cols: dict[str, list[Any]] = {c: [] for c in ("s0", "ss", "s1", "s0_next", "ss_next", "s1_next", "r0", "rs", "r1")}
    feats = {k: out[f"f_{k}"].to_numpy(dtype=np.float64) for k in keys}
    imp = out["impairment"].to_numpy()
    status = out["status"].to_numpy()
    episode = out["episode"].to_numpy()
    state: tuple[int, int, int] = (0, 0, 0)
    for i in range(len(out)):
        if i == 0 or episode[i] != episode[i - 1]:
            state = dataclasses.replace(abstraction, impairment=int(imp[i])).initial_state()
            if "warm_fatigue" in out and np.isfinite(out["warm_fatigue"].iat[i]):  # the session began tired
                w = {k: float(out[f"warm_{k}"].iat[i]) for k in WARM_KEYS} | {"impairment": float(imp[i])}
                state = abstraction.rate(w).state
        f = {k: float(v[i]) for k, v in feats.items()} | {"impairment": float(imp[i])}
        rated = abstraction.rate(f, status=str(status[i]))
        for j, name in enumerate(("s0", "ss", "s1")):
            cols[name].append(state[j])
            cols[f"{name}_next"].append(rated.state[j])
        for j, name in enumerate(("r0", "rs", "r1")):
            cols[name].append(rated.rewards[j])
        state = rated.state
    for c, v in cols.items():
        out[c] = np.asarray(v)
    return out
