"""Assistance controllers of the exoskeleton: one module per controller, a common interface, gain design.

====================  =============================================================================
``base``              :class:`~.base.Observation` (what the exo measures), :class:`~.base.Plant` (what it knows),
                      :class:`~.base.Controller` (``torque(obs) -> tau``), :class:`~.base.ControllerState`
``compensation``      the exo's self-compensation and a planar chain's gravity (compiled formulas)
``design``            python-control gain design and sampled closed-loop stability checks
``transparent``       the exo compensates its own gravity/friction/inertia; interaction ~ 0
``assist_as_needed``  deadband impedance + weight support with a forgetting assistance level
``passive_tracking``  computed torque along the reference whatever the patient does
``resistive``         viscous resistance to motion
``safety``            saturation, torque rate limit (bumpless switching), safety stops
``kinds``             the compiled dispatch: one call for any controller's torque kernel
====================  =============================================================================

:data:`CONTROLLERS` is the one registry of controllers (the robot agent's actions), by name; a new
controller is a module here (its ``torque`` formula a compiled kernel) plus one entry in it and one
branch in :mod:`.kinds`. Its order is alphabetical and means nothing: the
order of the robot's actions in a CaMDP belongs to the CaMDP's labels (``sims``).
:func:`resolve_controller` is the one unknown-name check.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Final

from .assist_as_needed import AssistAsNeeded, AssistAsNeededParams
from .base import Controller, ControllerError, ControllerParams, ControllerState, Observation, Plant
from .design import UnstableDesignError, design_pd
from .passive_tracking import PassiveTracking, PassiveTrackingParams
from .resistive import Resistive, ResistiveParams
from .safety import SafetyEvent, SafetyLimits, Supervisor
from .transparent import Transparent, TransparentParams

__all__ = [
    "CONTROLLERS",
    "AssistAsNeeded",
    "AssistAsNeededParams",
    "Controller",
    "ControllerError",
    "ControllerParams",
    "ControllerState",
    "Observation",
    "PassiveTracking",
    "PassiveTrackingParams",
    "Plant",
    "Resistive",
    "ResistiveParams",
    "SafetyEvent",
    "SafetyLimits",
    "Supervisor",
    "Transparent",
    "TransparentParams",
    "UnstableDesignError",
    "design_pd",
    "make_controller",
    "resolve_controller",
]

_CLASSES: Final[tuple[type[Controller], ...]] = (AssistAsNeeded, PassiveTracking, Resistive, Transparent)
#: Controller classes by registry name, alphabetical (read-only).
CONTROLLERS: Final[MappingProxyType[str, type[Controller]]] = MappingProxyType(
    {c.name: c for c in sorted(_CLASSES, key=lambda c: c.name)}
)


def resolve_controller(
    value: object, *, argument: str = "controller", error: type[ValueError] = ControllerError
) -> type[Controller]:
    """The controller class registered as ``value`` in :data:`CONTROLLERS`.

    Raises ``error`` (a ``ValueError`` subclass) naming ``argument`` on an unknown name or a non-string.
    """
    if not isinstance(value, str) or value not in CONTROLLERS:
        raise error(f"{argument}: unknown controller {value!r}; known: {sorted(CONTROLLERS)}")
    return CONTROLLERS[value]


def make_controller(
    name: str, plant: Plant, params: ControllerParams | None = None, state: ControllerState | None = None
) -> Controller:
    """Build the controller registered as ``name`` (default parameters unless ``params``).

    Raises
    ------
    ControllerError
        On an unknown name.
    """
    return resolve_controller(name)(params, plant, state)
