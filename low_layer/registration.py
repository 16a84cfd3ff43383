"""The Gymnasium registration of the low layer's env: its id and :func:`~.register_env`, with nothing heavy.

Importing :mod:`low_layer` registers ``camdp/ArmExo-v0`` through this module, which imports
Gymnasium's registry only: the env's module (and with it MuJoCo) loads when ``gymnasium.make``
builds the env, through the entry point.
"""

from __future__ import annotations

from typing import Final

import gymnasium as gym

__all__ = ["ENTRY_POINT", "ENV_ID", "register_env"]

#: The env's Gymnasium id.
ENV_ID: Final = "camdp/ArmExo-v0"
#: Where Gymnasium finds the env class (``module:class``).
ENTRY_POINT: Final = "low_layer.env:ArmExoEnv"


def register_env() -> None:
    """Register :data:`ENV_ID` with Gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=ENTRY_POINT)
