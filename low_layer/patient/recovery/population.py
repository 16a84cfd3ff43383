"""Physiology draws: the population-level centres of the card's distributions, with patients nested inside.

The parameter card (``card.toml``) gives each uncertain recovery parameter a distribution over
patients around a centre that is itself uncertain (its source pins it down only roughly). A cohort is
therefore drawn in two levels: a **physiology draw** (one value of every population centre: the
"true" physiology of the population a trial samples from) and the patients within it.

The rule (a modelling choice; one number per distributed entry, its *position* ``u`` in ``[-1, 1]``,
``0`` the card as written):

========================  ===========================================================================
``lognormal`` median m,   population median ``m * gsd**u``: the centre moves by up to one patient-level
gsd g                     geometric SD either way; the patients' spread (``gsd``) is kept
``beta`` mean, sd         population mean ``mean + u * sd`` (up to one patient-level SD); ``sd`` kept
``uniform`` low, high     the patients of a population come from a window of half the card's range,
                          centred at ``(low + high) / 2 + u * (high - low) / 4``: the window slides
                          inside the card's range, never out of it
========================  ===========================================================================

"Within what the source allows": the card's distribution is what its source says about patients, so
a population centre is kept within the card's patient-level spread (about one SD of it) rather than
wider; e.g. ``session_gain`` (calibrated on Lo et al. 2010, whose effect interval spans about half to
twice its estimate) moves by a factor 1/1.65-1.65, ``spontaneous_fraction`` between 0.6 and 0.8 (the
0.7 of proportional recovery and the SD the card gives), ``error_scale`` windows inside 0.05-0.4 rad.

Two distributed entries are not physiology and keep their card distribution in every draw
(:data:`NOT_PHYSIOLOGY`): ``days_since_stroke`` is who a trial enrols (its design, chosen by the
protocol or a subgroup), and ``fitter_draw`` only carries a patient's randomness.

Seeds are keyed, so every draw is reproducible on its own: physiology draw ``d`` of seed ``s`` is
:func:`physiology_draw` ``(s, d)`` (its positions uniform on ``[-1, 1]`` from ``default_rng([s, d,
0])``); patient ``k`` of that draw is :func:`~.params.population_patient` ``(s, d, k, population)``,
drawn from ``default_rng([s, d, 1, k])`` (:func:`population_rng`). A patient within a population is
drawn by quantiles (:func:`quantile_draw`: each distributed entry takes exactly ``n`` numbers of the
generator, normal for a log-normal, uniform otherwise, transformed by the entry's quantile
function), so the same patient seed gives the same patient *quantiles* in every population: across
physiology draws (or the parameter samples of a sensitivity analysis) only the population moves, the
patients' luck does not (common random numbers).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Final

import numpy as np
from numpy.typing import NDArray
from scipy.special import betaincinv

from .card import Card, CardError, CardParameter, load_card

__all__ = [
    "NOT_PHYSIOLOGY",
    "Population",
    "centre_range",
    "physiology_draw",
    "physiology_names",
    "population_rng",
    "quantile_draw",
    "shifted",
]

#: Distributed ``[recovery]`` entries that are not physiology, with the reason (their card
#: distribution is used in every population).
NOT_PHYSIOLOGY: Final = MappingProxyType(
    {
        "days_since_stroke": "who a trial enrols (its design: a protocol or a subgroup chooses it), not physiology",
        "fitter_draw": "a patient's uniform draw that only carries randomness (no physical meaning)",
    }
)
_POPULATION_STREAM: Final = 0
_PATIENT_STREAM: Final = 1


def physiology_names(card: Card | None = None) -> tuple[str, ...]:
    """The ``[recovery]`` entries a physiology draw moves: every distributed one but :data:`NOT_PHYSIOLOGY`.

    Returns
    -------
    tuple of str
        Short names (``"session_gain"``), in card order.
    """
    card = load_card() if card is None else card
    return tuple(n for n, p in card.section("recovery").items() if p.dist is not None and n not in NOT_PHYSIOLOGY)


def _position(name: str, u: float) -> float:
    if isinstance(u, bool) or not isinstance(u, int | float | np.integer | np.floating) or not -1.0 <= u <= 1.0:
        raise CardError(f"population position of {name}: expected a number in [-1, 1], got {u!r}")
    return float(u)


def shifted(param: CardParameter, u: float) -> CardParameter:
    """The card entry's distribution in a population at position ``u`` (the module's rule).

    Parameters
    ----------
    param : CardParameter
        A distributed entry.
    u : float
        In ``[-1, 1]``; ``0`` gives the entry itself for a log-normal or beta, the central half of the
        range for a uniform.

    Returns
    -------
    CardParameter
        Same name, unit, source, origin and distribution family, other arguments.
    """
    u = _position(param.name, u)
    if param.dist is None:
        raise CardError(f"{param.name}: a fixed value has no population centre to move")
    a, b = param.args
    if param.dist == "lognormal":
        args = (a * b**u, b)
    elif param.dist == "beta":
        mean = a + u * b
        if not (0.0 < mean < 1.0 and mean * (1.0 - mean) > b * b):
            raise CardError(f"{param.name}: population mean {mean:g} at position {u:g} is no beta with sd {b:g}")
        args = (mean, b)
    else:
        width = b - a
        centre = 0.5 * (a + b) + 0.25 * u * width
        args = (centre - 0.25 * width, centre + 0.25 * width)
    return dataclasses.replace(param, args=args)


def centre_range(param: CardParameter) -> tuple[float, float]:
    """The population centre of ``param`` at positions ``-1`` and ``+1`` (median, mean or window midpoint)."""
    return shifted(param, -1.0).center(), shifted(param, 1.0).center()


def quantile_draw(param: CardParameter, rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    """``n`` draws of ``param`` by quantiles: always ``n`` numbers of ``rng`` per distributed entry.

    Log-normal: ``median * gsd**z`` with ``n`` standard normals; uniform: ``low + (high - low) v``,
    beta: the beta quantile of ``v`` (:func:`scipy.special.betaincinv`), with ``n`` uniforms ``v``.
    A fixed value takes no number of ``rng``.

    Returns
    -------
    ndarray, shape (n,)
    """
    if param.dist is None:
        return np.full(n, param.center())
    a, b = param.args
    if param.dist == "lognormal":
        return np.asarray(a * np.exp(math.log(b) * rng.standard_normal(n)), dtype=np.float64)
    v = rng.random(n)
    if param.dist == "uniform":
        return np.asarray(a + (b - a) * v, dtype=np.float64)
    nu = a * (1.0 - a) / (b * b) - 1.0
    return np.asarray(betaincinv(a * nu, (1.0 - a) * nu, v), dtype=np.float64)


@dataclass(frozen=True)
class Population:
    """One physiology draw: the position ``u`` in ``[-1, 1]`` of each moved entry (see the module's rule).

    Attributes
    ----------
    positions : mapping of str to float
        Short ``[recovery]`` name -> position; entries not named stay as the card has them (``u = 0``
        for a log-normal or beta; a uniform not named keeps its whole range).
    """

    positions: Mapping[str, float] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        checked = {str(k): _position(str(k), v) for k, v in dict(self.positions).items()}
        bad = sorted(k for k in checked if k in NOT_PHYSIOLOGY)
        if bad:
            raise CardError(f"population: {bad[0]} is not a physiology parameter ({NOT_PHYSIOLOGY[bad[0]]})")
        object.__setattr__(self, "positions", MappingProxyType(checked))

    def __reduce__(self) -> tuple[type[Population], tuple[dict[str, float]]]:
        """Pickle as the plain positions (a read-only mapping does not pickle; workers rebuild it)."""
        return (Population, (dict(self.positions),))

    def parameter(self, name: str, param: CardParameter) -> CardParameter:
        """The distribution patients of this population draw ``name`` from."""
        return shifted(param, self.positions[name]) if name in self.positions else param

    def check(self, card: Card | None = None) -> Population:
        """Self, after checking every name is a physiology entry of ``card`` (its shifted arguments valid)."""
        section = (load_card() if card is None else card).section("recovery")
        known = physiology_names(card)
        for name in self.positions:
            if name not in known:
                raise CardError(f"population: {name!r} is not a distributed recovery entry (one of {', '.join(known)})")
            self.parameter(name, section[name])
        return self

    def as_dict(self) -> dict[str, float]:
        """JSON-ready positions."""
        return dict(self.positions)


def physiology_draw(seed: int, draw: int, *, card: Card | None = None) -> Population:
    """Physiology draw ``draw`` of ``seed``: every :func:`physiology_names` entry at a uniform position.

    The positions come from ``default_rng([seed, draw, 0])``, in card order: the draw depends on
    ``(seed, draw)`` only.
    """
    names = physiology_names(card)
    u = np.random.default_rng([int(seed), int(draw), _POPULATION_STREAM]).uniform(-1.0, 1.0, len(names))
    return Population(dict(zip(names, (float(x) for x in u), strict=True))).check(card)


def population_rng(seed: int, draw: int, k: int) -> np.random.Generator:
    """The generator of patient ``k`` of draw ``draw``: ``default_rng([seed, draw, 1, k])``."""
    return np.random.default_rng([int(seed), int(draw), _PATIENT_STREAM, int(k)])
