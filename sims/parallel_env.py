"""The rehabilitation episode as a PettingZoo ``ParallelEnv``: agents ``patient`` and ``robot``.

Both agents act once per block; the step is :meth:`sims.episode.stepper.EpisodeStepper.step` (the
same step as :func:`sims.episode.loop.run_episode`, driven from outside): the same seeds, the same
divergence policy, the same abstraction and reward rule, so that the env and the loop give the
same transitions for the same seed and actions.

==========  =====================================  ==========================================
agent       observation                            action
==========  =====================================  ==========================================
patient     ``MultiDiscrete([S0, Ss])``:           ``Discrete(A0)``: the spec's ``A0`` labels,
            ``(s0, ss)``, its own factor and the   patient strategies (``active``, ...) or the
            shared one                             supported rest (``rest``)
robot       ``MultiDiscrete([S1, Ss])``:           ``Discrete(A1)``: the spec's ``A1`` labels,
            ``(s1, ss)``                           controllers (``assist_as_needed``, ...)
==========  =====================================  ==========================================

Reward: the team is cooperative, both agents receive the global reward of the block's components
combined by the spec's rule (``r0 * rs * r1`` for ``"product"``, ``r0 + rs + r1`` for ``"sum"``);
``infos[agent]`` carries the components, the status, the block slot, the failures so far, the
transition row (``None`` if diverged) and the full abstract state before and after. Episodes are
truncated (never terminated) after ``config.blocks`` block slots, or after more than
``config.max_failures`` diverged blocks; a diverged block uses up its slot, returns reward 0 and
leaves the state unchanged. The session's probe (for the clinical abstraction), the patient's
supported rest and the supported rest between blocks are the stepper's, as in the loop.

Actions are integers in their agent's range (a Python ``int`` or a numpy integer, also as a
0-d array): ``2.999``, ``"1"``, ``True`` are refused, never truncated or converted. A seed is a
non-negative integer (``reset(seed=1.9)`` is refused). Stepping after the episode ended is refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Final

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from high_layer.model import CaMDP
from sims.episode.config import EpisodeConfig, EpisodeError
from sims.episode.stepper import EpisodeStepper
from sims.options import Count

__all__ = ["RehabParallelEnv", "check_action"]

AGENTS: Final = ("patient", "robot")


def check_action(agent: str, action: Any, space: spaces.Discrete) -> int:
    """``action`` as an int when it is an integer in ``space`` (no float, string or bool).

    Raises
    ------
    EpisodeError
        Naming the agent, the action and the space.
    """
    value = action
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise EpisodeError(
            f"step: action {action!r} of {agent} is not an integer (a {type(action).__name__}); "
            f"expected 0 .. {int(space.n) - 1}"
        )
    if not space.contains(int(value)):
        raise EpisodeError(f"step: action {int(value)} of {agent} is outside {space}")
    return int(value)


class RehabParallelEnv(ParallelEnv):
    """Patient and robot co-adapting block by block on the MuJoCo arm-exoskeleton.

    Parameters
    ----------
    config : EpisodeConfig, optional
        Blocks per episode, patient, block duration, abstraction, seed (its ``schedule`` is unused:
        the agents act).
    spec : CaMDP or path, optional
        The CaMDP naming the actions; default the shipped spec.
    """

    metadata: dict[str, Any] = {"name": "camdp_rehab_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, config: EpisodeConfig | None = None, *, spec: CaMDP | str | Path | None = None) -> None:
        self.config = config if config is not None else EpisodeConfig()
        self.stepper = EpisodeStepper(self.config, spec)
        self.model = self.stepper.model
        S0, Ss, S1 = self.stepper.shape
        A0, A1 = len(self.stepper.labels.A0), len(self.stepper.labels.A1)
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self.observation_spaces = {
            "patient": spaces.MultiDiscrete([S0, Ss]),
            "robot": spaces.MultiDiscrete([S1, Ss]),
        }
        self.action_spaces = {"patient": spaces.Discrete(A0), "robot": spaces.Discrete(A1)}
        self._seed = int(self.config.seed)
        self._resets = 0

    def observation_space(self, agent: str) -> spaces.Space:
        """The agent's observation space (the same object on every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        """The agent's action space (the same object on every call)."""
        return self.action_spaces[agent]

    def _observe(self) -> dict[str, np.ndarray]:
        s0, ss, s1 = self.stepper.state
        return {"patient": np.array([s0, ss], dtype=np.int64), "robot": np.array([s1, ss], dtype=np.int64)}

    def state(self) -> np.ndarray:
        """The full abstract state ``(s0, ss, s1)``."""
        return np.array(self.stepper.state, dtype=np.int64)

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start an episode: a fresh patient, in the abstraction's start state (see :meth:`.EpisodeStepper.reset`).

        With ``seed`` the episode's randomness is ``SeedSequence([seed, config.episode])``, exactly
        as :func:`sims.episode.loop.run_episode` with ``config.seed = seed``; without, the last seed
        with the episode index advanced on every reset.
        """
        if seed is not None:
            self._seed, self._resets = Count(0).check(seed, "reset: seed", EpisodeError), 0
        state = self.stepper.reset(seed=self._seed, episode=int(self.config.episode) + self._resets)
        self._resets += 1
        self.agents = list(AGENTS)
        info = {"state": state, "block": 0}
        return self._observe(), {a: dict(info) for a in self.agents}

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]]:
        """Run one block slot with ``actions = {"patient": a0, "robot": a1}``."""
        if not self.agents:
            raise EpisodeError("step: the episode is over; call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise EpisodeError(f"step: no action for agent(s) {', '.join(missing)}")
        unknown = sorted(str(a) for a in actions if a not in self.agents)
        if unknown:
            raise EpisodeError(f"step: no agent named {', '.join(unknown)} (agents: {', '.join(self.agents)})")
        a0 = check_action("patient", actions["patient"], self.action_spaces["patient"])
        a1 = check_action("robot", actions["robot"], self.action_spaces["robot"])
        out = self.stepper.step(a0, a1)
        s = out.summary
        info: dict[str, Any] = {
            "status": s.status,
            "block": s.block,
            "strategy": s.strategy,
            "controller": s.controller,
            "state": s.next_state,
            "previous_state": s.state,
            "rewards": s.rewards,
            "failures": out.failures,
            "row": out.row,
        }
        obs = self._observe()
        agents = list(self.agents)
        if out.truncated:
            self.agents = []
        return (
            obs,
            dict.fromkeys(agents, out.reward),
            dict.fromkeys(agents, False),
            dict.fromkeys(agents, out.truncated),
            {a: dict(info) for a in agents},
        )

    def close(self) -> None:
        """Nothing to release."""
