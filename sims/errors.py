"""The base class of every error a user of :mod:`sims` (and of the ``camdp`` command) can act on.

Bad options, episode, trial and campaign settings, recordings and output paths raise
:class:`SimsError` or a subclass (``CampaignError``, ``TrialError``, the study runtime's
``StateError``, ``UsageError`` of the command line) with a one-line message naming the option or
file. It derives from :class:`ValueError`, so ``except ValueError`` keeps
working. The ``camdp`` command catches exactly this, :class:`high_layer.errors.HighLayerError`,
:class:`low_layer.errors.LowLayerError` and :class:`OSError` as bad input (exit status 2); any
other exception is a bug and is reported as one.
"""

from __future__ import annotations

__all__ = ["ResultFormatError", "SimsError"]


class SimsError(ValueError):
    """Bad input to the simulations or the command line; the message is one line naming the option or file."""


class ResultFormatError(SimsError):
    """A stored result is not the shape its type expects; the message names the key's path.

    Raised by the ``from_json`` of the typed results (:mod:`sims.trial.results`); the study runtime's
    :meth:`~sims.runtime.store.ResultStore.load` turns it into a ``StateError`` naming the file.
    """
