"""Virtual clinical trials: a cohort x policies x sessions of blocks, paired by patient and seed.

- :mod:`~sims.trial.config`: :class:`~sims.trial.config.TrialConfig` (what a trial is; what a block stands for);
- :mod:`~sims.trial.policies`: the therapy policies (CaMDP file, fixed, random, none, clinician heuristic);
- :mod:`~sims.trial.course`: one patient's course under one policy (the only contact with the low layer);
- :mod:`~sims.trial.measures` and :mod:`~sims.trial.endpoints`: the probe's outcome measures and the
  endpoints (each measure's change, the rated FM-UE's), chosen by name from registries;
- :mod:`~sims.trial.runner`: :func:`~sims.trial.runner.run_trial` on an executor, resumable;
- :mod:`~sims.trial.stats`: intervals, paired differences, sample size;
- :mod:`~sims.trial.report`: ``trial.json``, ``summary.md``, figures;
- :mod:`~sims.trial.recording`: the trial's Rerun recording and its reader.

>>> from sims.trial import TrialConfig, run_trial
>>> config = TrialConfig(patients=4, sessions=2, blocks=3, policies=("heuristic", "none"))
>>> result = run_trial(config, "runs/trial")  # doctest: +SKIP
"""

from __future__ import annotations

from sims.trial.config import TrialConfig, TrialError
from sims.trial.runner import TrialResult, run_trial

__all__ = ["TrialConfig", "TrialError", "TrialResult", "run_trial"]
