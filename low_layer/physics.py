"""The compiled model a block runs on: MuJoCo model and the plant its controllers know, per body (cached)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import mujoco

from .arm import ArmExo
from .controllers import Plant
from .model import build_model
from .rates import CONTROL_DT

__all__ = ["BlockPhysics", "block_physics"]


@dataclass(frozen=True)
class BlockPhysics:
    """A compiled model for a body and the plant its controllers know (shared, never mutated).

    Attributes
    ----------
    model : mujoco.MjModel
    plant : Plant
    """

    model: mujoco.MjModel
    plant: Plant


@lru_cache(maxsize=32)
def block_physics(
    height: float, mass: float, timestep: float | None = None, integrator: str | None = None
) -> BlockPhysics:
    """Compiled model and identified plant for a body and physics options (cached).

    Parameters
    ----------
    height, mass : float
        Body height (m) and mass (kg).
    timestep, integrator : optional
        Physics options of :func:`~low_layer.model.build_model` (default: the MJCF's).

    Raises
    ------
    ModelParameterError
        On a bad body or physics option.
    """
    model = build_model(height=height, mass=mass, timestep=timestep, integrator=integrator)
    plant = Plant.from_arm(ArmExo(model), height=height, mass=mass, dt=CONTROL_DT)
    return BlockPhysics(model, plant)
