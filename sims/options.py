"""The rule of every option a study or an episode takes, written once.

Each rule is one object with two faces: :meth:`Count.parse` / :meth:`Number.parse` read the text of
a command-line option (the ``type=`` of :mod:`sims.cli.options`; argparse puts the option's name in
front of the message, ``--patients: expected an integer >= 2, got 1``), and :meth:`Count.check` /
:meth:`Number.check` check a value given in Python (a config field; the caller's error type,
naming the field). ``camdp episode``, ``camdp trial`` and ``camdp campaign`` take their options
through the same rules, so one option means one range everywhere.

A fixed pair of actions is written ``fixed:CONTROLLER,STRATEGY`` in every command
(:func:`parse_fixed`); the other order is refused with the right one as a hint.

Block duration: a command takes :data:`MIN_BLOCK_DURATION` to :data:`MAX_BLOCK_DURATION` s
(:data:`BLOCK_DURATION`); a config built in Python also takes shorter blocks, down to any positive
duration (:data:`BLOCK_DURATION_ANY`), which the tests use to stay fast.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

__all__ = [
    "BATCH",
    "BLOCK_DURATION",
    "BLOCK_DURATION_ANY",
    "FIXED_SYNTAX",
    "HOURS_BETWEEN",
    "MAX_BLOCK_DURATION",
    "MAX_HOURS_BETWEEN",
    "MAX_REST",
    "MAX_SEED",
    "MAX_SESSION_PRACTICE",
    "MAX_UNCERTAINTY",
    "MIN_BLOCK_DURATION",
    "REST",
    "SEED",
    "SESSION_PRACTICE",
    "UNCERTAINTY",
    "Count",
    "Number",
    "parse_fixed",
]

#: Shortest block a command accepts, s: the default exercise's minimum-jerk lead-in (1.5 s) plus one
#: reach and hold (1.5 s + 0.5 s), rounded up. A shorter block holds no complete repetition, so its
#: rating (performance, effort, fatigue) would describe only the lead-in.
MIN_BLOCK_DURATION: Final = 4.0
#: Longest block, s: :data:`low_layer.rates.MAX_DURATION` (one hour of simulated exercise).
MAX_BLOCK_DURATION: Final = 3600.0
#: Longest supported rest between two blocks, s (one hour).
MAX_REST: Final = 3600.0
#: Most practice one session may stand for, s (a whole day).
MAX_SESSION_PRACTICE: Final = 86400.0
#: Longest time between two sessions, h (a year).
MAX_HOURS_BETWEEN: Final = 8760.0
#: Largest seed, ``2**32 - 1`` (every seed of the project enters a numpy ``SeedSequence``; 32-bit
#: words keep the streams of :mod:`sims.campaign.closed_loop` far apart).
MAX_SEED: Final = 2**32 - 1


def _is_int(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


@dataclass(frozen=True)
class Count:
    """An integer in ``[low, high]`` (``high`` None: no upper bound)."""

    low: int
    high: int | None = None

    def want(self) -> str:
        """The rule in words: ``a positive integer``, ``an integer >= 2``, ``a non-negative integer up to 9``."""
        base = {0: "a non-negative integer", 1: "a positive integer"}.get(self.low, f"an integer >= {self.low}")
        return base if self.high is None else f"{base} up to {self.high}"

    def ok(self, value: Any) -> bool:
        """Whether ``value`` keeps the rule."""
        return _is_int(value) and value >= self.low and (self.high is None or value <= self.high)

    def check(self, value: Any, name: str, error: type[Exception]) -> int:
        """``value`` as an int, or ``error("<name>: expected <rule>, got <value>")``."""
        if not self.ok(value):
            raise error(f"{name}: expected {self.want()}, got {value!r}")
        return int(value)

    def parse(self, text: str) -> int:
        """An option's text as an int (argparse ``type=``; raises :class:`argparse.ArgumentTypeError`)."""
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not self.ok(value):
            raise argparse.ArgumentTypeError(f"expected {self.want()}, got {value}")
        return value


@dataclass(frozen=True)
class Number:
    """A finite number in ``[low, high]`` (``(low, high]`` with ``open_low``); ``what`` names its unit."""

    low: float
    high: float | None = None
    open_low: bool = False
    what: str = "a number"

    def want(self) -> str:
        """The rule in words: ``seconds from 4 to 3600``, ``a number > 0``."""
        lo = f"> {self.low:g}" if self.open_low else f">= {self.low:g}"
        if self.high is None:
            return f"{self.what} {lo}"
        if self.open_low:
            return f"{self.what} {lo} and <= {self.high:g}"
        return f"{self.what} from {self.low:g} to {self.high:g}"

    def ok(self, value: Any) -> bool:
        """Whether ``value`` keeps the rule."""
        if not _is_number(value) or not math.isfinite(value):
            return False
        above = value > self.low if self.open_low else value >= self.low
        return above and (self.high is None or value <= self.high)

    def check(self, value: Any, name: str, error: type[Exception]) -> float:
        """``value`` as a float, or ``error("<name>: expected <rule>, got <value>")``."""
        if not self.ok(value):
            raise error(f"{name}: expected {self.want()}, got {value!r}")
        return float(value)

    def parse(self, text: str) -> float:
        """An option's text as a float (argparse ``type=``; raises :class:`argparse.ArgumentTypeError`)."""
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {self.want()}, got {text!r}") from None
        if not self.ok(value):
            raise argparse.ArgumentTypeError(f"expected {self.want()}, got {text}")
        return value


#: Seconds per block of a command (``--block-duration``).
BLOCK_DURATION: Final = Number(MIN_BLOCK_DURATION, MAX_BLOCK_DURATION, what="seconds")
#: Seconds per block of a config built in Python (any positive duration up to the low layer's limit).
BLOCK_DURATION_ANY: Final = Number(0.0, MAX_BLOCK_DURATION, open_low=True, what="seconds")
#: Supported rest between blocks, s (``--rest``).
REST: Final = Number(0.0, MAX_REST, what="seconds")
#: Practice one session stands for, s (``--session-practice``).
SESSION_PRACTICE: Final = Number(0.0, MAX_SESSION_PRACTICE, open_low=True, what="seconds")
#: Time between sessions, h (``--hours-between``).
HOURS_BETWEEN: Final = Number(0.0, MAX_HOURS_BETWEEN, open_low=True, what="hours")
#: Largest factor on a recovery parameter (``--factors``).
MAX_FACTOR: Final = 1e6
#: A factor on a recovery parameter's draws (``camdp calibrate --factors``, a replication's ``recovery_scale``).
FACTOR: Final = Number(0.0, MAX_FACTOR, open_low=True, what="a factor")
#: Every seed (``--seed``, ``--trial-seed``).
SEED: Final = Count(0, MAX_SEED)
#: Courses per task (``--batch``, ``--trial-batch``).
BATCH: Final = Count(1)
#: Most physiology draws of a robust trial.
MAX_UNCERTAINTY: Final = 1000
#: Physiology draws of a robust trial (``--uncertainty``): at least two, so that draws can disagree.
UNCERTAINTY: Final = Count(2, MAX_UNCERTAINTY)


def check_study_arm(
    arm: Any, name: str, error: type[Exception], *, built_in: Collection[str], registered: Collection[str]
) -> str:
    """``arm`` if an episode or a study (exploration, trial) can run on it (a built-in arm), else ``error``.

    Episodes and studies use an arm's default exercise, its unassisted probe and the clinical rating
    of its blocks, which only the built-in arms have; an arm registered by the user
    (:func:`low_layer.physics.register_arm`) runs blocks with an exercise of its own (``run_block``,
    ``run_blocks``) and the Gymnasium env, and is refused here saying so.
    """
    if isinstance(arm, str) and arm in built_in:
        return arm
    if isinstance(arm, str) and arm in registered:
        raise error(
            f"{name}: arm {arm!r} is registered, not built in: episodes and studies need an arm's default exercise, "
            f"unassisted probe and clinical rating, which the built-in arms {list(built_in)} have; a registered "
            "arm runs blocks (run_block, run_blocks) and the Gymnasium env with an exercise of its own"
        )
    raise error(f"{name}: unknown arm {arm!r}; known: {list(built_in)}")


#: The one syntax of a fixed (controller, strategy) pair in every command.
FIXED_SYNTAX: Final = "fixed:CONTROLLER,STRATEGY"


def parse_fixed(
    text: str,
    *,
    controllers: Sequence[str],
    strategies: Sequence[str],
    name: str,
    error: type[Exception],
    known_controllers: Collection[str] = (),
    known_strategies: Collection[str] = (),
) -> tuple[str, str]:
    """``fixed:CONTROLLER,STRATEGY`` as ``(controller, strategy)``, checked against a spec's actions.

    Parameters
    ----------
    text : str
        The option's value, starting with ``fixed:``.
    controllers, strategies : sequence of str
        The spec's robot (``A1``) and patient (``A0``) action labels.
    name : str
        The option, for messages (``"--schedule"``, ``"--policies"``).
    error : type of Exception
    known_controllers, known_strategies : collection of str
        Every controller and strategy the low layer has, to tell "not an action of this spec" from
        "unknown".

    Raises
    ------
    error
        One line: a malformed value, the pair in the other order (with the right one as a hint), or
        a label the spec does not have.
    """
    parts = [p.strip() for p in text.removeprefix("fixed:").split(",")]
    if not text.startswith("fixed:") or len(parts) != 2 or not all(parts):
        example = f"fixed:{controllers[0]},{strategies[0]}" if controllers and strategies else FIXED_SYNTAX
        raise error(f"{name} {text!r}: expected {FIXED_SYNTAX}, e.g. {example}")
    controller, strategy = parts
    swapped = f"the order is {FIXED_SYNTAX}: fixed:{strategy},{controller}"
    if controller not in controllers and strategy not in strategies and controller in strategies:
        raise error(f"{name} {text!r}: {swapped}")
    for label, allowed, other, registry, what in (
        (controller, controllers, strategies, known_controllers, "controller"),
        (strategy, strategies, controllers, known_strategies, "strategy"),
    ):
        if label in allowed:
            continue
        hint = (
            f"; {label!r} is a {'strategy' if what == 'controller' else 'controller'}, {swapped}"
            if label in other
            else ""
        )
        if label in registry:  # a real low-layer choice the CaMDP does not offer
            raise error(
                f"{name} {text!r}: {what} {label!r} is not an action of the spec (its {what} actions: "
                f"{', '.join(allowed)}){hint}"
            )
        raise error(f"{name} {text!r}: unknown {what} {label!r} (the spec's: {', '.join(allowed)}){hint}")
    return controller, strategy
