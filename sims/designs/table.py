"""The named abstractions an episode can rate blocks in, each with its shipped spec, policy and session design.

- ``clinical``: :class:`sims.clinical.ClinicalAbstraction <sims.designs.clinical.ClinicalAbstraction>` (participation;
  impairment x fatigue; assistance; ``A0 = (active, rest)``), spec ``clinical_camdp.json``, policy
  ``clinical_policy.json``; 10 s blocks, a 60 s supported rest between blocks, the impairment rated
  by the session's unassisted probe;
- ``nihss``: :class:`sims.abstraction.Abstraction` (fatigue; NIHSS-like performance; assistance;
  ``A0 = (active, passive)``), spec ``rehab_camdp.json``, policy ``default_policy.json``; 20 s
  blocks, no rest between them, the start state from the preset's NIHSS score.

``clinical`` is the default (:data:`DEFAULT_DESIGN`, issue 14): its spec was estimated from sessions of
exactly that design (:mod:`sims.clinical.build`: 10 s blocks, 60 s supported rest between blocks,
the session's probe rating the impairment), so an episode on the defaults plays the policy in the
regime its model describes. ``nihss`` is the earlier NIHSS-like abstraction, kept by name (the
campaign's ``abstraction="nihss"``, ``camdp episode --abstraction nihss``).

An :class:`~sims.episode.config.EpisodeConfig` names its abstraction (a name here or an instance);
left unset, the spec decides: the design whose abstraction has the spec's state shape
(:func:`design_for_shape`; no spec: the default's spec), else (a model simulator's small spec) the
NIHSS-like one, whose start state is clipped to the spec (:func:`sims.episode.setup.resolve_setting`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from sims.abstraction import Abstraction
from sims.designs.clinical import ClinicalAbstraction

__all__ = ["DATA", "DEFAULT_DESIGN", "DESIGNS", "EpisodeDesign", "design_for_shape", "design_named", "design_of"]

#: The shipped data folder, ``sims/data``.
DATA: Final = Path(__file__).resolve().parents[1] / "data"


@dataclass(frozen=True)
class EpisodeDesign:
    """One named abstraction with the spec, policy and session design it ships with.

    Attributes
    ----------
    name : str
    abstraction : type
        The abstraction class (instantiated with its defaults by :meth:`make`).
    spec_file, policy_file : str
        File names in :data:`DATA`.
    block_duration : float
        Simulated seconds per block the spec was estimated with.
    rest_between_blocks : float
        Supported rest between blocks, s (0: none).
    """

    name: str
    abstraction: type
    spec_file: str
    policy_file: str
    block_duration: float
    rest_between_blocks: float

    def make(self) -> Any:
        """A fresh abstraction with its default thresholds."""
        return self.abstraction()

    @property
    def spec_path(self) -> Path:
        """The shipped spec of this design."""
        return DATA / self.spec_file

    @property
    def policy_path(self) -> Path:
        """The shipped policy of this design (best decentralized policy of its spec)."""
        return DATA / self.policy_file


#: The named designs (the module docstring describes each), by name.
DESIGNS: Final = {
    "clinical": EpisodeDesign(
        "clinical", ClinicalAbstraction, "clinical_camdp.json", "clinical_policy.json", 10.0, 60.0
    ),
    "nihss": EpisodeDesign("nihss", Abstraction, "rehab_camdp.json", "default_policy.json", 20.0, 0.0),
}
#: The design of an episode on built-in defaults.
DEFAULT_DESIGN: Final = "clinical"


def design_named(name: str) -> EpisodeDesign:
    """The design called ``name``; ``ValueError`` naming the known ones otherwise."""
    try:
        return DESIGNS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown abstraction {name!r}; known: {', '.join(DESIGNS)}") from None


def design_of(abstraction: Any) -> EpisodeDesign | None:
    """The design whose abstraction class ``abstraction`` is an instance of, if any."""
    for design in DESIGNS.values():
        if type(abstraction) is design.abstraction:
            return design
    return None


def design_for_shape(shape: tuple[int, int, int]) -> EpisodeDesign | None:
    """The design whose abstraction rates into ``shape = (S0, Ss, S1)``, if one does."""
    for design in DESIGNS.values():
        if design.make().state_shape == tuple(shape):
            return design
    return None
