"""The patient action that is a supported rest: the one place that names it.

A CaMDP whose ``A0`` labels include :data:`REST` (the clinical spec, ``A0 = (active, rest)``) offers
the patient a supported rest in place of a block: the exo holds the arm where it is and the patient
relaxes for the block's duration (:func:`low_layer.probe.supported_rest`), rated by the
abstraction's ``rate_rest``
(:meth:`sims.clinical.ClinicalAbstraction.rate_rest <sims.designs.clinical.ClinicalAbstraction.rate_rest>`). Every other
``A0`` label is a :data:`low_layer.STRATEGIES <low_layer.patient.strategies.STRATEGIES>` name. The episode stepper, the
trial's policies and the exploration design all ask this module, never compare the string themselves.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final

from sims.episode.config import EpisodeError

__all__ = ["REST", "ActionError", "action_index", "is_rest", "rest_index"]

#: The ``A0`` label of the supported rest.
REST: Final = "rest"


def is_rest(label: object) -> bool:
    """Whether an ``A0`` label (or a design's strategy name) is the supported rest."""
    return label == REST


def rest_index(labels: Sequence[str]) -> int | None:
    """The index of the rest among ``A0`` labels, or ``None`` if they offer no rest."""
    for i, label in enumerate(labels):
        if is_rest(label):
            return i
    return None


class ActionError(EpisodeError):
    """An action asked for by label that the stepper's labels do not offer; the message names it."""


def action_index(labels: Any, strategy: str, controller: str | None = None) -> tuple[int, int]:
    """``(a0, a1)`` of a strategy (or :data:`REST`) and a controller among ``labels.A0`` / ``labels.A1``.

    For the rest, ``controller`` may be ``None`` (the controller is moot: the exo holds the arm; ``a1``
    is then 0).

    Raises
    ------
    ActionError
        Naming the label that is not offered (e.g. a rest asked of a spec whose ``A0`` has none).
    """
    A0, A1 = tuple(labels.A0), tuple(labels.A1)
    if is_rest(strategy) and rest_index(A0) is None:
        raise ActionError(f"actions: a supported rest was asked for, but A0 ({', '.join(A0)}) has no {REST!r} label")
    if strategy not in A0:
        raise ActionError(f"actions: strategy {strategy!r} is not an A0 label ({', '.join(A0)})")
    if controller is None:
        if not is_rest(strategy):
            raise ActionError(f"actions: strategy {strategy!r} needs a controller")
        return A0.index(strategy), 0
    if controller not in A1:
        raise ActionError(f"actions: controller {controller!r} is not an A1 label ({', '.join(A1)})")
    return A0.index(strategy), A1.index(controller)
