"""The transitions table: the interchange format between the simulator and the estimator.

- :mod:`~high_layer.transitions.schema`: the columns and their dtypes, validation;
- :mod:`~high_layer.transitions.readers`: CSV, Parquet, JSONL readers;
- :mod:`~high_layer.transitions.load`: :func:`~high_layer.transitions.load.load_transitions` over files and folders.

A new transition column goes in :mod:`~high_layer.transitions.schema`.
"""
