"""Low layer: MuJoCo arm-exoskeleton, simulated patient, assistance controllers, block runner, Gymnasium env.

Knows nothing of MDPs. Importing it registers the Gymnasium env ``camdp/ArmExo-v0``.

Modules, one idea each:

- :mod:`~low_layer.model`: the MuJoCo model's files and names, compiled for a body (``MjSpec``);
- :mod:`~low_layer.anthropometry`: arm segments from height and mass (Winter's tables);
- :mod:`~low_layer.rigid`: the two-link rigid-body model a controller may know;
- :mod:`~low_layer.arm`: :class:`~low_layer.arm.ArmExo`, named, copying access to the simulation, and
  the one definition of the cuffs' interaction torque and of a diverged state;
- :mod:`~low_layer.exercise`: the reaching exercise's reference;
- :mod:`~low_layer.patient`, :mod:`~low_layer.controllers`: the simulated patient, the assistance
  controllers and their safety supervisor;
- :mod:`~low_layer.rates`: the block's rates (physics, controller, patient, trace, poses);
  :mod:`~low_layer.physics`: the compiled model and plant a block runs on;
- :mod:`~low_layer.block`: :func:`~low_layer.block.run_block` and :func:`~low_layer.block.rest`;
  :mod:`~low_layer.batch`: :func:`~low_layer.batch.runner.run_blocks`;
- :mod:`~low_layer.stepping`: setting blocks up and running them (one driver for one block or many),
  :mod:`~low_layer.loop`: the compiled block loop (``numba``; ``mj_step`` through MuJoCo's C symbol),
  on per-joint arrays; :mod:`~low_layer.layout`: the named parameter layouts of its components
  (declared once, they give the packing and the positions); :mod:`~low_layer.jit`: compiled on first use;
- :mod:`~low_layer.results`, :mod:`~low_layer.metrics`: what a block returns and its metrics;
- :mod:`~low_layer.env`: the Gymnasium env; :mod:`~low_layer.registration`: its id and registration.

Importing the package is cheap: it registers the env with Gymnasium (:mod:`~low_layer.registration`)
and nothing more. The names below load their module on first use (``lazy_loader``, the scientific
Python packages' lazy attributes), so MuJoCo, SciPy and the rest load with the first of them; numba
(and llvmlite) load, and the block loop compiles or loads from numba's cache, when the first block
runs (:mod:`low_layer.jit`); :func:`~low_layer.loop.compile_pending` says beforehand whether that first block will
compile (20-35 s on a first run on a machine).

The registries, by name: :data:`~low_layer.controllers.CONTROLLERS` (defined in :mod:`~low_layer.controllers`),
:data:`~low_layer.patient.params.PATIENTS` and :data:`~low_layer.patient.strategies.STRATEGIES` (defined in
:mod:`~low_layer.patient`); all read-only.

>>> import low_layer
>>> sorted(low_layer.CONTROLLERS)
['assist_as_needed', 'passive_tracking', 'resistive', 'transparent']
>>> result = low_layer.run_block("assist_as_needed", "active", "moderate", duration=2.0, seed=0)
>>> result.status
'ok'
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import lazy_loader

from .registration import ENV_ID, register_env

if TYPE_CHECKING:  # what the lazy attributes are, for type checkers and IDEs
    from .batch import BlockJob, run_blocks
    from .block import rest, run_block
    from .controllers import CONTROLLERS
    from .loop import compile_pending
    from .outcomes import log_dimensionless_jerk, sparc
    from .patient import PATIENTS, STRATEGIES
    from .results import BlockEvent, BlockMetrics, BlockResult, BlockTrace, LowLevelState

#: Each lazy attribute by the module that defines it.
_LAZY = {
    "batch": ["BlockJob", "run_blocks"],
    "block": ["rest", "run_block"],
    "controllers": ["CONTROLLERS"],
    "loop": ["compile_pending"],
    "outcomes": ["log_dimensionless_jerk", "sparc"],
    "patient": ["PATIENTS", "STRATEGIES"],
    "results": ["BlockEvent", "BlockMetrics", "BlockResult", "BlockTrace", "LowLevelState"],
}
__getattr__, __dir__, _ = lazy_loader.attach(__name__, submod_attrs=_LAZY)

__all__ = [
    "CONTROLLERS",
    "ENV_ID",
    "PATIENTS",
    "STRATEGIES",
    "BlockEvent",
    "BlockJob",
    "BlockMetrics",
    "BlockResult",
    "BlockTrace",
    "LowLevelState",
    "compile_pending",
    "log_dimensionless_jerk",
    "register_env",
    "rest",
    "run_block",
    "run_blocks",
    "sparc",
]

register_env()
