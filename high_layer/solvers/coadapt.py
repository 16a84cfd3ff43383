"""Co-adaptation: both agents improving their policies on a schedule, with exact cycle detection.

A run starts from a decentralized joint policy ``(pi0, pi1)``. At each step the current joint
policy is evaluated, each agent scheduled at that step scores its actions
(:func:`high_layer.solvers.improvement.agent_scores`, the other agent held at its current policy) and
applies its rule. The run ends

* ``"converged"``: a fixed point -- every agent, applied to the current joint policy and its rule's
  memory, changes neither;
* ``"cycle"``: the same (joint policy, rule memories, schedule phase) recurs with something
  changing in between -- the paper's non-stationarity, an oscillation that would last forever;
* ``"max_iter"``: neither within ``max_iter`` steps.

The dynamics are deterministic given (joint policy, rule memories, schedule phase), so a repeat of
that key is a proof of a cycle (keys are kept as 256-bit digests, see ``_digest``);
keying on the memories as well (the PI-alike window) means a policy that merely revisits an earlier one is
never mislabeled. The values of recently visited
joint policies are reused on a revisit, so the scores (and memories) of a revisit are bit for bit
those of the first visit on the structured (iterative) path too.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from high_layer.model import CaMDP, check_policy
from high_layer.solvers.evaluation import EvalMethod, evaluate_policy, initial_distribution
from high_layer.solvers.improvement import Aggregate, Greedy, ImprovementRule, agent_scores

__all__ = ["VALUE_CACHE", "CoadaptResult", "Outcome", "Schedule", "coadapt", "schedule_agents"]

Outcome = Literal["converged", "cycle", "max_iter"]
#: Values of this many recently visited joint policies are kept and reused on a revisit.
VALUE_CACHE: Final = 64

#: Default rule of both agents (a frozen, stateless instance).
_GREEDY: Final = Greedy()

Schedule = str | Sequence[Sequence[int] | int] | Callable[[int], Sequence[int] | int]


@dataclass(frozen=True)
class CoadaptResult:
    """History and outcome of a co-adaptation run.

    Step ``k`` maps entry ``k`` of the history to entry ``k + 1``; entry 0 is the start.

    Attributes
    ----------
    pi0 : ndarray of intp, shape (K + 1, S0, Ss)
        Agent0's policy at each entry.
    pi1 : ndarray of intp, shape (K + 1, S1, Ss)
    V : ndarray, shape (K + 1, S0, Ss, S1)
        Value of each entry's joint policy.
    objective : ndarray, shape (K + 1,)
        ``init_dist``-weighted mean of ``V`` per entry.
    switches : ndarray of int, shape (K, 2)
        Number of observations at which Agent0 (column 0) and Agent1 (column 1) switched at each step.
    agents : tuple of tuple of int, length K
        Which agents were scheduled at each step.
    outcome : {"converged", "cycle", "max_iter"}
    cycle_start : int or None
        For ``"cycle"``, the first entry of the repeating segment: entries ``cycle_start .. K - 1``
        repeat forever (entry ``K`` equals entry ``cycle_start``).
    cycle : tuple of (pi0, pi1)
        The joint policies of one period of the cycle, one per step (empty unless ``"cycle"``).
    iterations : int
        Number of improvement steps ``K``.
    """

    pi0: NDArray[np.intp]
    pi1: NDArray[np.intp]
    V: NDArray[np.float64]
    objective: NDArray[np.float64]
    switches: NDArray[np.int64]
    agents: tuple[tuple[int, ...], ...]
    outcome: Outcome
    cycle_start: int | None
    cycle: tuple[tuple[NDArray[np.intp], NDArray[np.intp]], ...]
    iterations: int

    @property
    def final(self) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """The last joint policy ``(pi0, pi1)``."""
        return self.pi0[-1], self.pi1[-1]

    @property
    def history(self) -> tuple[tuple[NDArray[np.intp], NDArray[np.intp]], ...]:
        """All joint policies ``(pi0, pi1)``, entry by entry."""
        return tuple(zip(self.pi0, self.pi1, strict=True))


def _normalize_agents(entry: Sequence[int] | int, where: str) -> tuple[int, ...]:
    agents = (entry,) if isinstance(entry, int | np.integer) else tuple(entry)
    out = tuple(sorted({int(a) for a in agents}))
    if not out or any(a not in (0, 1) for a in out):
        raise ValueError(f"schedule: {where} must name agents among 0 and 1, got {entry!r}")
    return out


def schedule_agents(schedule: Schedule) -> tuple[Callable[[int], tuple[int, ...]], int | None]:
    """Turn a schedule into ``(agents_at(k), period)``.

    Parameters
    ----------
    schedule : str, sequence or callable
        ``"simultaneous"`` (both agents every step), ``"alternating"`` (Agent0 at even steps,
        Agent1 at odd ones), a sequence such as ``[0, 1, (0, 1)]`` repeated cyclically, or a
        callable ``k -> agents``.

    Returns
    -------
    agents_at : callable
    period : int or None
        The schedule's period (``None`` for a callable, whose phase is unknown).
    """
    if isinstance(schedule, str):
        if schedule == "simultaneous":
            return (lambda k: (0, 1)), 1
        if schedule == "alternating":
            return (lambda k: (k % 2,)), 2
        raise ValueError(
            f"schedule: expected 'simultaneous', 'alternating', a sequence or a callable, got {schedule!r}"
        )
    if callable(schedule):
        fn = schedule
        return (lambda k: _normalize_agents(fn(k), f"schedule({k})")), None
    entries = tuple(_normalize_agents(e, f"entry {i}") for i, e in enumerate(schedule))
    if not entries:
        raise ValueError("schedule: empty sequence")
    return (lambda k: entries[k % len(entries)]), len(entries)


def _state_key(state: Any) -> bytes:
    if state is None:
        return b""
    arr = np.ascontiguousarray(state)
    return arr.dtype.str.encode() + repr(arr.shape).encode() + arr.tobytes()


def _digest(*parts: bytes) -> bytes:
    """A 256-bit BLAKE2b digest of the length-prefixed parts.

    The visited-configuration set keeps digests, not the configurations: a PI-alike memory window
    is ``(M + 1) |S0| |Ss|`` floats, 16 MB per agent per step at 10^6 joint states. A false cycle
    would need a 256-bit hash collision.
    """
    h = hashlib.blake2b(digest_size=32)
    for part in parts:
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.digest()


def coadapt(
    model: CaMDP,
    pi0: ArrayLike,
    pi1: ArrayLike,
    *,
    rule0: ImprovementRule = _GREEDY,
    rule1: ImprovementRule = _GREEDY,
    schedule: Schedule = "simultaneous",
    max_iter: int = 1000,
    method: EvalMethod = "auto",
    aggregate: Aggregate = "sum",
    init_dist: ArrayLike | None = None,
) -> CoadaptResult:
    """Run co-adaptation from ``(pi0, pi1)`` until a fixed point, a detected cycle or ``max_iter``.

    Parameters
    ----------
    model : CaMDP
    pi0 : array_like of int, shape (S0, Ss)
    pi1 : array_like of int, shape (S1, Ss)
    rule0, rule1 : ImprovementRule
        :class:`~high_layer.solvers.improvement.Greedy`, :class:`~high_layer.solvers.improvement.Revised` or
        :class:`~high_layer.solvers.improvement.PIAlike` (or anything with the same ``step``).
    schedule : str, sequence or callable
        See :func:`schedule_agents`. With a callable, cycles cannot be proven (the phase is
        unknown); fixed points still are.
    max_iter : int
        Largest number of improvement steps.
    method : {"auto", "dense", "structured"}
        Policy evaluation path (:func:`high_layer.solvers.evaluation.evaluate_policy`); the structured one
        is warm-started from the previous step's value.
    aggregate : {"sum", "mean"}
        Score aggregation of :func:`high_layer.solvers.improvement.agent_scores`.
    init_dist : array_like, shape (S0, Ss, S1) or (N,), optional
        Weights of :class:`CoadaptResult.objective <high_layer.solvers.coadapt.CoadaptResult>` (uniform by default).

    Returns
    -------
    CoadaptResult
    """
    pi0, pi1 = check_policy(model, pi0, pi1)
    if max_iter < 0:
        raise ValueError(f"max_iter: must be >= 0, got {max_iter}")
    agents_at, period = schedule_agents(schedule)
    mu = initial_distribution(model.state_shape, init_dist)
    rules = (rule0, rule1)
    states: list[Any] = [None, None]
    pols = [pi0, pi1]
    ev = evaluate_policy(model, pi0, pi1, method=method)
    # a revisited policy reuses its value bit for bit (iterative solves from another warm start could
    # differ in the last bits and hide a cycle of the PI-alike memories)
    cache: OrderedDict[bytes, Any] = OrderedDict({pi0.tobytes() + pi1.tobytes(): ev})
    hist_pi0, hist_pi1, hist_V = [pi0], [pi1], [ev.V]
    switches: list[tuple[int, int]] = []
    moved_log: list[bool] = []
    agents_log: list[tuple[int, ...]] = []
    seen: dict[bytes, int] = {}
    clean = [False, False]  # agent i last applied at the current (policy, memories) and changed nothing
    outcome: Outcome = "max_iter"
    cycle_start: int | None = None
    for k in range(max_iter + 1):
        if all(clean):
            outcome = "converged"
            break
        if period is not None:
            key = _digest(
                pols[0].tobytes(), pols[1].tobytes(), _state_key(states[0]), _state_key(states[1]), b"%d" % (k % period)
            )
            if key in seen:
                j = seen[key]
                if any(moved_log[j:k]):
                    outcome, cycle_start = "cycle", j
                else:  # nothing changed over a whole period: a fixed point
                    outcome = "converged"
                break
            seen[key] = k
        if k == max_iter:
            break
        who = agents_at(k)
        score0, score1 = agent_scores(model, ev.V, pols[0], pols[1], aggregate=aggregate)
        scores = (score0, score1)
        new_pols, new_states = list(pols), list(states)
        n_sw = [0, 0]
        for i in who:
            res = rules[i].step(scores[i], pols[i], states[i])
            new_pols[i] = np.asarray(res.policy, dtype=np.intp)
            new_pols[i].setflags(write=False)
            new_states[i] = res.state
            n_sw[i] = int(np.count_nonzero(res.switched))
        pol_changed = any(not np.array_equal(new_pols[i], pols[i]) for i in (0, 1))
        moved = pol_changed or any(_state_key(new_states[i]) != _state_key(states[i]) for i in (0, 1))
        clean = [clean[i] or i in who for i in (0, 1)] if not moved else [False, False]
        pols, states = new_pols, new_states
        switches.append((n_sw[0], n_sw[1]))
        moved_log.append(moved)
        agents_log.append(who)
        if pol_changed:
            ckey = pols[0].tobytes() + pols[1].tobytes()
            if ckey in cache:
                cache.move_to_end(ckey)
                ev = cache[ckey]
            else:
                ev = evaluate_policy(model, pols[0], pols[1], method=method, V0=ev.V)
                cache[ckey] = ev
                if len(cache) > VALUE_CACHE:
                    cache.popitem(last=False)
        hist_pi0.append(pols[0])
        hist_pi1.append(pols[1])
        hist_V.append(ev.V)
    K = len(switches)
    V = np.stack(hist_V)
    cycle: tuple[tuple[NDArray[np.intp], NDArray[np.intp]], ...] = ()
    if cycle_start is not None:
        cycle = tuple((hist_pi0[t], hist_pi1[t]) for t in range(cycle_start, K))
    return CoadaptResult(
        pi0=np.stack(hist_pi0),
        pi1=np.stack(hist_pi1),
        V=V,
        objective=np.einsum("kxyz,xyz->k", V, mu),
        switches=np.array(switches, dtype=np.int64).reshape(K, 2),
        agents=tuple(agents_log),
        outcome=outcome,
        cycle_start=cycle_start,
        cycle=cycle,
        iterations=K,
    )
