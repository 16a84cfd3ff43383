"""Use-dependent recovery across blocks and sessions, three modules, one idea each.

- :mod:`.dynamics`: the recovery state and its dynamics (Casadio & Sanguineti 2012; the fast/slow
  split of Smith et al. 2006): :func:`~.dynamics.recovery_step`, :func:`~.dynamics.between_sessions`,
  :func:`~.dynamics.apply_recovery`, :func:`~.dynamics.initial_recovery_state`;
- :mod:`.params`: :class:`~.params.RecoveryParams` and a cohort's spread of them
  (:func:`~.params.sample_recovery_params`);
- :mod:`.dose`: the practice dose a block gives (:func:`~.dose.practice_from_block`), what the
  recovery model learns from.

Nothing is re-exported here: each name has one import path, its module's.
"""
