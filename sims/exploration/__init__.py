"""Exploration design for estimating the clinical CaMDP, and the coverage report of what it visited.

- :mod:`~sims.exploration.design`: :class:`~sims.exploration.design.ExplorationDesign` (sessions, blocks, rests,
  balanced actions, warm-up), :func:`~sims.exploration.design.session_actions`,
  :data:`~sims.exploration.design.EXPLORATION_SEED`;
- :mod:`~sims.exploration.session`: the sessions on the episode stepper and :func:`~sims.exploration.session.explore`,
  their table;
- :mod:`~sims.exploration.coverage`: :func:`~sims.exploration.coverage.coverage_report`, visits per row of each factor
  and the policy's decisions that rest on the prior alone;
- :mod:`~sims.exploration.rerate`: :func:`rerate`, a table rated again with other thresholds.
"""

from __future__ import annotations

from sims.exploration.coverage import Coverage, coverage_report
from sims.exploration.design import EXPLORATION_SEED, ExplorationDesign, ExplorationError, session_actions, with_design
from sims.exploration.rerate import rerate
from sims.exploration.session import explore

__all__ = [
    "EXPLORATION_SEED",
    "Coverage",
    "ExplorationDesign",
    "ExplorationError",
    "coverage_report",
    "explore",
    "rerate",
    "session_actions",
    "with_design",
]
