"""The randomness of an episode: one seed sequence, a schedule generator and a seed per block slot.

``SeedSequence([seed, episode])`` spawns four children. The first seeds the schedule's generator
(the exploration draws of :mod:`sims.schedules`); the second gives block slot ``b`` the seed
``generate_state(b + 1)[b]`` (a 32-bit word), which :func:`low_layer.run_block <low_layer.block.run_block>` (or the
model backend's generator) uses, and which a supported rest in that slot uses instead; the third gives
the supported rest before slot ``b`` its seed the same way; the fourth seeds the session-start
probe. Every block slot has its own seed, diverged blocks included: no seed is ever reused by a
retry. (Spawning four children instead of two leaves the first two, and so every block seed, as
they were.)

A driver with seeds of its own (a trial's course, an exploration session) gives the stepper any
object with the methods of :class:`SeedSource`.

The seed of block ``b`` is computed on demand in O(1), without the list of the words before it:
word ``b`` of :meth:`numpy.random.SeedSequence.generate_state` depends only on the pool word
``b mod pool_size`` and on the ``b``-th power of the sequence's hash multiplier (numpy's
``_bit_generator.pyx``; the SeedSequence algorithm is covered by numpy's stream-compatibility
policy, and ``tests/sims/test_stepper.py`` checks the closed form against ``generate_state``).
An episode therefore has no precomputed seed list and no length limit.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Final, Protocol

import numpy as np

__all__ = ["EpisodeSeeds", "SeedSource", "block_seed"]

# numpy SeedSequence.generate_state constants (numpy/random/bit_generator.pyx)
_INIT_B: Final = 0x8B51F9DD
_MULT_B: Final = 0x58F38DED
_XSHIFT: Final = 16
_MASK: Final = 0xFFFFFFFF


def block_seed(seq: np.random.SeedSequence, block: int) -> int:
    """Word ``block`` of ``seq.generate_state(block + 1, dtype=np.uint32)``, in O(1).

    Parameters
    ----------
    seq : numpy.random.SeedSequence
    block : int
        Non-negative block index.

    Returns
    -------
    int
        A seed in ``[0, 2**32)``.
    """
    if block < 0:
        raise ValueError(f"block_seed: block must be >= 0, got {block}")
    pool = seq.pool
    hash_const = (_INIT_B * pow(_MULT_B, block, 1 << 32)) & _MASK
    value = int(pool[block % len(pool)]) ^ hash_const
    hash_const = (hash_const * _MULT_B) & _MASK
    value = (value * hash_const) & _MASK
    return value ^ (value >> _XSHIFT)


class SeedSource(Protocol):
    """Where an episode's seeds come from (:class:`EpisodeSeeds`, or a driver's own)."""

    def schedule_rng(self) -> np.random.Generator:
        """A fresh generator for the schedule."""
        ...

    def block_seed(self, block: int) -> int:
        """The seed of the block run in slot ``block``."""
        ...

    def slot_rest_seed(self, block: int) -> int:
        """The seed of a supported rest run in slot ``block`` (the patient's rest action)."""
        ...

    def rest_seed(self, block: int) -> int:
        """The seed of the supported rest between slot ``block - 1`` and slot ``block``."""
        ...

    def probe_seed(self) -> int:
        """The seed of the session-start probe (non-negative, below ``2**31 - 3``)."""
        ...


@dataclass(frozen=True)
class EpisodeSeeds:
    """Seeds of one episode, from its ``seed`` and ``episode`` index.

    Parameters
    ----------
    seed : int
        The configuration's base seed.
    episode : int
        The episode index (mixed into the sequence, so that episodes of one seed differ).
    """

    seed: int
    episode: int

    @functools.cached_property
    def _children(self) -> tuple[np.random.SeedSequence, ...]:
        return tuple(np.random.SeedSequence([int(self.seed), int(self.episode)]).spawn(4))

    def schedule_rng(self) -> np.random.Generator:
        """A fresh generator for the schedule (the first child of the sequence)."""
        return np.random.default_rng(self._children[0])

    def block_seed(self, block: int) -> int:
        """The seed of block slot ``block`` (the second child's word ``block``)."""
        return block_seed(self._children[1], block)

    def slot_rest_seed(self, block: int) -> int:
        """The seed of a supported rest in slot ``block``: the slot's own seed (one thing runs in a slot)."""
        return self.block_seed(block)

    def rest_seed(self, block: int) -> int:
        """The seed of the supported rest before slot ``block`` (the third child's word ``block``)."""
        return block_seed(self._children[2], block)

    def probe_seed(self) -> int:
        """The seed of the session-start probe (the fourth child's first word, 31 bits less 3)."""
        return int(self._children[3].generate_state(1, dtype=np.uint32)[0]) % (2**31 - 3)
