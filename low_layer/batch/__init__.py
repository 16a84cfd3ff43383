"""Batched block runner: many independent blocks stepped together, each as :func:`~low_layer.block.run_block` alone.

:mod:`~low_layer.batch.runner`: :class:`~low_layer.batch.runner.BlockJob` (``run_block``'s arguments) and
:func:`~low_layer.batch.runner.run_blocks` (one ``MjData`` per block, all run by the compiled loop of
:mod:`low_layer.loop`).
"""

from __future__ import annotations

from .runner import BlockJob, run_blocks

__all__ = ["BlockJob", "run_blocks"]
