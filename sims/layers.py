"""The floors of ``sims``: each subpackage (or top-level module) imports only from the floors below its own.

:data:`LAYERS` lists the floors bottom first; a name is a subpackage or module directly under
``sims`` (``"__init__"`` is the package's own ``__init__.py``). ``tests/sims/test_import_stack.py``
draws the import graph from the source (module-level and function-level imports) and checks that
no import goes to the same floor or a higher one, that every name under ``sims`` has a floor, and that
no function imports a project module.

From the bottom:

1. ``errors`` (:class:`~sims.errors.SimsError`), ``options`` (each option's rule, written once),
   ``layers`` (this table);
2. ``schedules``, ``recording`` (the one owner of ``.rrd`` files), ``abstraction`` (the abstraction
   interface and the NIHSS-like abstraction);
3. ``designs``: the clinical abstraction and the table of named designs (abstraction, shipped spec and
   policy, session times). It sits under the episode core because an episode on the defaults plays the
   clinical design: the stepper depends on the table, and the table on the abstractions it names;
4. ``episode``: the core (the stepper, its backends, actions, decisions, the episode loop);
5. ``runtime`` (what every study shares: lock, manifest, atomic outputs, tasks, executors, signals,
   cohorts), ``parallel_env`` (the PettingZoo env on the stepper), ``estimate_report``;
6. ``exploration`` (the sessions the clinical CaMDP is estimated from), ``paper`` (the paper's example);
7. ``clinical``: the clinical CaMDP estimated from exploration (analysis, build, its centralized
   alternative) and its trial policies;
8. ``trial``: virtual trials of policies (the clinical ones among them);
9. ``campaign`` (explore, learn, evaluate, and trials of what it learned), ``replication`` (virtual
   replications of published trials);
10. ``sensitivity`` (global sensitivity of a trial question, on the trial's cohort or on a
    replication protocol's population and calendar);
11. ``cli`` (the ``camdp`` command line), the scripts ``make_default_spec`` and ``readme_figures``, and
    the package's ``__init__`` (its lazy PettingZoo attribute).

A new study is a package on floor 9 (or on a new floor above the studies it runs, as ``sensitivity``
is) using ``runtime``; a new design is a module of ``designs`` with one entry in its table.
"""

from __future__ import annotations

from typing import Final

__all__ = ["LAYERS", "floor_of"]

#: The floors of ``sims``, bottom first; a name may import only names of lower floors.
LAYERS: Final[tuple[tuple[str, ...], ...]] = (
    ("errors", "options", "layers"),
    ("schedules", "recording", "abstraction"),
    ("designs",),
    ("episode",),
    ("runtime", "parallel_env", "estimate_report"),
    ("exploration", "paper"),
    ("clinical",),
    ("trial",),
    ("campaign", "replication"),
    ("sensitivity",),
    ("cli", "make_default_spec", "readme_figures", "__init__"),
)


def floor_of(name: str) -> int:
    """The floor (0 at the bottom) of ``name``, a subpackage or module directly under ``sims``.

    Raises ``KeyError`` naming ``name`` if it has no floor in :data:`LAYERS`.
    """
    for floor, names in enumerate(LAYERS):
        if name in names:
            return floor
    raise KeyError(f"sims.{name} has no floor in sims.layers.LAYERS")
