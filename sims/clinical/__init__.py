"""The clinical CaMDP: estimated from exploration sessions, its policies, and the centralized alternative.

- :mod:`sims.clinical.build`: the shipped spec and policies built from exploration sessions
  (``python -m sims.clinical.build``);
- :mod:`sims.clinical.analysis`: the estimate of an exploration table and its analysis (factor
  tests, policy, centralized cost, coverage);
- :mod:`sims.clinical.centralized`: the joint (centralized) model estimated from the same table, its
  optimal policy, and the value the decentralized restriction of Definition 1 costs;
- :mod:`sims.clinical.policy`: clinical policy files as trial policies.

The abstraction it rates in, :class:`~sims.designs.clinical.ClinicalAbstraction`, is a design
(:mod:`sims.designs.clinical`, a floor below the episode core, :mod:`sims.layers`); its names are re-exported here.
"""

from __future__ import annotations

from sims.designs.clinical import (
    ASSISTANCE_LABELS,
    FATIGUE_LABELS,
    IMPAIRMENT_LABELS,
    PARTICIPATION_LABELS,
    SHARED_LABELS,
    ClinicalAbstraction,
    ClinicalAbstractionError,
    challenge,
    impairment_from_fm,
    preset_probe_fm,
)

__all__ = [
    "ASSISTANCE_LABELS",
    "FATIGUE_LABELS",
    "IMPAIRMENT_LABELS",
    "PARTICIPATION_LABELS",
    "SHARED_LABELS",
    "ClinicalAbstraction",
    "ClinicalAbstractionError",
    "challenge",
    "impairment_from_fm",
    "preset_probe_fm",
]
