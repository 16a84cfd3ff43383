"""Estimating a CaMDP from transition tables.

- :mod:`~high_layer.estimation.estimator`: counts, Dirichlet posterior,
  :func:`~high_layer.estimation.estimator.estimate_camdp`;
- :mod:`~high_layer.estimation.study`: factored versus joint estimators on sampled data;
- :mod:`~high_layer.estimation.factorization`: does the data fit Definition 1's factorization?
- :mod:`~high_layer.estimation.independence`: targeted tests of Definition 1, one per factor and
  candidate parent, on :mod:`~high_layer.estimation.permutation` (G statistic, permutations within
  strata) and :mod:`~high_layer.estimation.power` (power, detectable effect);
- :mod:`~high_layer.estimation.posterior`: sampling the Dirichlet posterior, solving every draw: how
  sure a policy's decisions and value are.

The table itself (its record, columns, validation) is :mod:`high_layer.transitions.schema`'s.
"""
