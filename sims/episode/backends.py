"""Block backends: what one block of an episode is simulated with.

:class:`~sims.episode.stepper.EpisodeStepper` owns everything around a block (seeds, divergence
policy, reward rule, events, rows); a backend only turns ``(a0, a1)`` in an abstract state into an
outcome (:class:`BlockRun`):

- :class:`PhysicsBackend`: the MuJoCo low layer (a :class:`low_layer.BlockJob <low_layer.batch.runner.BlockJob>` for
  :func:`low_layer.run_block <low_layer.block.run_block>` or
  :func:`low_layer.run_blocks <low_layer.batch.runner.run_blocks>`), its outcome rated by the episode's abstraction; the
  physical state (fatigue, slacking, controller adaptation, joint positions) carries over from block to block; it also
  runs the supported rests and the session's probe;
- :class:`ModelBackend`: samples a CaMDP's own factors (the campaign's ``simulator="model"``: fast,
  with a known truth); next states from ``P0, Ps, P1``, rewards from ``R0, Rs, R1``.
"""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from high_layer.model import CaMDP, Labels
from low_layer import BlockJob
from low_layer.probe import fresh_state, run_probe, supported_rest
from sims.episode.rows import block_end

__all__ = ["BlockBackend", "BlockRun", "ModelBackend", "PhysicsBackend", "run_jobs"]

T = TypeVar("T")


@dataclass(frozen=True)
class BlockRun:
    """What a backend returns for one block.

    Attributes
    ----------
    status : {"ok", "safety_stop", "diverged"}
    next_state : (int, int, int)
        The rated abstract state at the end (ignored by the stepper when ``status == "diverged"``).
    rewards : (float, float, float)
        ``(r0, rs, r1)`` (ignored when diverged).
    features : dict of str to float
        The continuous quantities of the rating (empty for the model backend).
    metrics : dict of str to float
        The low layer's block metrics (empty for the model backend).
    t_end : float
        Episode time at the end of the block, s.
    events : tuple of (float, str, str)
        ``(time in the block, kind, message)`` of the low layer's events.
    carry : object
        The physical state the next block starts from (``None`` for the model backend).
    result : object
        The low layer's ``BlockResult`` (its trace is what a recording logs), else ``None`` (the
        model backend, a supported rest).
    rated : bool
        False for a supported rest that the abstraction cannot rate (no transition, state unchanged).
    rate_seconds : float
        Wall time spent rating the block, s.
    """

    status: str
    next_state: tuple[int, int, int]
    rewards: tuple[float, float, float]
    features: dict[str, float] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    t_end: float = 0.0
    events: tuple[tuple[float, str, str], ...] = ()
    carry: Any = None
    result: Any = None
    rated: bool = True
    rate_seconds: float = 0.0


class BlockBackend(Protocol):
    """Simulates one block; see :class:`PhysicsBackend` and :class:`ModelBackend`."""

    #: Whether the block depends on the patient's parameters (``step(..., patient=...)`` is allowed)
    #: and the backend has a physical state (rests, probes, ``carry``).
    takes_patient: ClassVar[bool]

    def jobs(
        self,
        actions: tuple[int, int],
        state: tuple[int, int, int],
        *,
        carry: Any,
        seed: int,
        patient: Any,
        duration: float,
        t_start: float,
        rater: Any,
    ) -> Generator[Any, Any, BlockRun]:
        """One block with the joint action ``actions = (a0, a1)`` from abstract ``state``, as a generator.

        It yields the low layer's ``BlockJob`` of each block it needs simulated and is sent its
        ``BlockResult`` (a backend without physics yields nothing); it returns the
        :class:`BlockRun`. ``carry`` is the physical state the block starts from (``None``: a fresh
        patient), ``seed`` the block slot's seed, ``patient`` the patient's parameters (unused by a
        backend whose ``takes_patient`` is false), ``duration`` the block's simulated seconds,
        ``t_start`` the episode time at its start and ``rater`` the abstraction that rates it.
        """
        ...


def run_jobs(jobs: Generator[Any, Any, T], run_block: Any) -> T:
    """Drive a generator of block jobs to its return value, answering each job with ``run_block``.

    (A backend's :meth:`~BlockBackend.jobs`, or the stepper's ``step_jobs``.)
    """
    try:
        job = next(jobs)
        while True:
            job = jobs.send(run_block(**{f: getattr(job, f) for f in job.__dataclass_fields__}))
    except StopIteration as done:
        return done.value


@dataclass(frozen=True)
class PhysicsBackend:
    """The MuJoCo low layer, rated by the episode's abstraction.

    Parameters
    ----------
    labels : high_layer.model.Labels
        Name the actions: ``A0`` labels are low-layer strategies or the supported rest
        (:data:`sims.episode.actions.REST`), ``A1`` labels controllers.
    arm : str
        The arm-exo model the blocks, rests and probes run on (:data:`low_layer.model.ARMS`).
    """

    takes_patient: ClassVar[bool] = True

    labels: Labels
    arm: str = "arm_exo"

    def jobs(
        self,
        actions: tuple[int, int],
        state: tuple[int, int, int],
        *,
        carry: Any,
        seed: int,
        patient: Any,
        duration: float,
        t_start: float,
        rater: Any,
    ) -> Generator[Any, Any, BlockRun]:
        """Yield the block's :class:`~.BlockJob`; rate a non-diverged outcome with ``rater``."""
        labels = self.labels
        result = yield BlockJob(
            controller=labels.A1[actions[1]],
            strategy=labels.A0[actions[0]],
            patient=patient,
            duration=float(duration),
            seed=int(seed),
            state=carry,
            arm=self.arm,
        )
        status = str(result.status)
        events = tuple((float(ev.time), str(ev.kind), str(ev.message)) for ev in result.events)
        common = {
            "metrics": result.metrics.as_dict(),
            "t_end": block_end(result, float(t_start)),
            "events": events,
            "carry": result.final_state,
            "result": result,
        }
        if status == "diverged":
            return BlockRun(status, state, (0.0, 0.0, 0.0), **common)
        t0 = time.perf_counter()
        outcome = rater(result)
        rated = {"features": outcome.features, "rate_seconds": time.perf_counter() - t0}
        return BlockRun(status, outcome.state, outcome.rewards, **rated, **common)

    def supported_rest(self, carry: Any, duration: float, patient: Any, seed: int) -> Any:
        """:func:`low_layer.probe.supported_rest` from ``carry`` (``None``: a fresh patient at rest)."""
        start = fresh_state(self.arm) if carry is None else carry
        return supported_rest(start, float(duration), patient, seed=int(seed), arm=self.arm)

    def rest_slot(
        self,
        state: tuple[int, int, int],
        *,
        carry: Any,
        seed: int,
        patient: Any,
        duration: float,
        t_start: float,
        rater: Any,
    ) -> BlockRun:
        """The patient's rest action: a supported rest of ``duration`` s, rated by ``rater.rate_rest``.

        The status is the simulated hold's. An abstraction without ``rate_rest`` (the NIHSS-like one
        rates blocks only) leaves the abstract state as it was and gives no reward components
        (``rated`` false): the stepper records no transition for it.
        """
        held = self.supported_rest(carry, duration, patient, seed)
        common = {"t_end": float(t_start) + float(duration), "carry": held.final_state}
        status = str(held.status)
        if status == "diverged" or not callable(getattr(rater, "rate_rest", None)):
            return BlockRun(status, state, (0.0, 0.0, 0.0), rated=status == "diverged", **common)
        t0 = time.perf_counter()
        outcome = rater.rate_rest(held.final_state, status=status)
        rated = {"features": outcome.features, "rate_seconds": time.perf_counter() - t0}
        return BlockRun(status, outcome.state, outcome.rewards, **rated, **common)

    def probe(self, patient: Any, carry: Any, seed: int) -> Any:
        """The unassisted probe (:func:`low_layer.probe.run_probe`) of ``patient`` where ``carry`` left it."""
        return run_probe(patient, carry, seed=int(seed), arm=self.arm)


def _row_cdfs(P: NDArray[np.float64]) -> NDArray[np.float64]:
    """Normalized cumulative sums of every row of ``P[..., s']``, each as ``Generator.choice`` forms it."""
    out = np.empty_like(P, dtype=np.float64)
    for idx in np.ndindex(P.shape[:-1]):
        cdf = np.asarray(P[idx], dtype=np.float64).cumsum()
        cdf /= cdf[-1]
        out[idx] = cdf
    return out


@dataclass(frozen=True)
class ModelBackend:
    """Samples a CaMDP's factors: ``s0' ~ P0[a0, s0]``, ``ss' ~ Ps[a0, a1, ss]``, ``s1' ~ P1[a1, s1]``.

    Each block draws from its own generator ``default_rng(seed)``, in the order ``s0', ss', s1'``,
    exactly as ``Generator.choice(n, p=row)`` does (one uniform each, searched in the row's
    normalized cumulative sum, here computed once per row); the rewards are ``R0[a0, s0, s0']``,
    ``Rs[a0, a1, ss, ss']``, ``R1[a1, s1, s1']``. The patient is the model itself: ``patient`` is
    not used (``takes_patient`` is false).

    Parameters
    ----------
    model : CaMDP
    """

    takes_patient: ClassVar[bool] = False

    model: CaMDP
    _cdf: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] = field(
        init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "_cdf", tuple(_row_cdfs(P) for P in (self.model.P0, self.model.Ps, self.model.P1)))

    def jobs(
        self,
        actions: tuple[int, int],
        state: tuple[int, int, int],
        *,
        carry: Any,
        seed: int,
        patient: Any,
        duration: float,
        t_start: float,
        rater: Any,
    ) -> Generator[Any, Any, BlockRun]:
        """One sampled transition of the model (yields nothing: there is no physics to run)."""
        return self.run(actions, state, seed=seed, duration=duration, t_start=t_start)
        yield  # a generator, like every backend's jobs

    def run(
        self, actions: tuple[int, int], state: tuple[int, int, int], *, seed: int, duration: float, t_start: float
    ) -> BlockRun:
        """One sampled transition of the model."""
        m = self.model
        a0, a1 = actions
        s0, ss, s1 = state
        c0, cs, c1 = self._cdf
        u = np.random.default_rng(int(seed)).random(3)
        n0 = int(c0[a0, s0].searchsorted(u[0], side="right"))
        ns = int(cs[a0, a1, ss].searchsorted(u[1], side="right"))
        n1 = int(c1[a1, s1].searchsorted(u[2], side="right"))
        rewards = (float(m.R0[a0, s0, n0]), float(m.Rs[a0, a1, ss, ns]), float(m.R1[a1, s1, n1]))
        return BlockRun("ok", (n0, ns, n1), rewards, t_end=float(t_start) + float(duration))
