"""Clinical outcome measures of the low layer, computed from time series (no physics here).

- :mod:`~low_layer.outcomes.smoothness`: :func:`~low_layer.outcomes.smoothness.sparc` and
  :func:`~low_layer.outcomes.smoothness.log_dimensionless_jerk` of a speed profile (Balasubramanian et al. 2015, with
  the published defaults);
- :mod:`~low_layer.outcomes.probe_score`: the score of the standard unassisted probe
  (:class:`~low_layer.outcomes.probe_score.ProbeScore`: active ROM, peak hand speed, smoothness, hold drift, NIHSS
  item-5 estimate, a Fugl-Meyer-like 0-66 proxy);
- :mod:`~low_layer.outcomes.fugl_meyer`: the Fugl-Meyer upper-extremity score on its 0-66 scale from a
  probe score (:func:`~low_layer.outcomes.fugl_meyer.fugl_meyer_ue`: measured and imputed items, rater
  noise with the published SEM, the MCID);
- :mod:`~low_layer.outcomes.work_area`: the reaching work area of Sukal, Ellis & Dewald 2007 (the
  horizontal convex-hull area of the hand's path, :func:`work_area`) and its ratio under load to a
  reference condition (:func:`~low_layer.outcomes.work_area.work_area_ratio`).

The probe that produces the time series, a standard test run with the block runner, is
:mod:`low_layer.probe`.
"""

from __future__ import annotations

from .probe_score import ProbeScore, ProbeScoreError, fugl_meyer_proxy, hand_speed, score_probe
from .smoothness import SmoothnessError, log_dimensionless_jerk, sparc
from .work_area import WorkAreaError, work_area, work_area_ratio

__all__ = [
    "ProbeScore",
    "ProbeScoreError",
    "SmoothnessError",
    "WorkAreaError",
    "fugl_meyer_proxy",
    "hand_speed",
    "log_dimensionless_jerk",
    "score_probe",
    "sparc",
    "work_area",
    "work_area_ratio",
]
