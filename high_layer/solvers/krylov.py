"""Krylov policy evaluation for large CaMDPs: ``(I - gamma P_pi) V = r_pi`` with factored products only.

Nothing here forms an ``N x N`` matrix. ``(I - gamma P_pi) V = r_pi`` is solved by a Krylov method
(:mod:`scipy.sparse.linalg`) on a :class:`~scipy.sparse.linalg.LinearOperator` whose product is
the factored one of :mod:`high_layer.operators`; memory is a few vectors of length ``N`` plus the
factors.

Tolerance
---------
``tol`` bounds the *relative 2-norm residual* of the returned value,
``||r_pi - (I - gamma P_pi) V||_2 <= tol ||r_pi||_2``, recomputed from scratch after the solver
stops (a solver's own recursively updated residual can drift, so it is not trusted). Because
``||(I - gamma P_pi)^-1||_inf = 1 / (1 - gamma)`` for a stochastic ``P_pi``, the error of every
entry is then at most ``max|residual| / (1 - gamma)``, reported as
:class:`KrylovInfo.error_bound <high_layer.solvers.krylov.KrylovInfo>`.

Method
------
BiCGSTAB by default: on these operators it needs as many products as GMRES, keeps only 7
vectors and has no restart to tune. When it stalls or breaks down (slowly mixing chains with
``gamma`` near 1 can do that), the solve restarts from its last iterate with GCROT(m, k), which
recycles a subspace across restarts and beat restarted GMRES(30) on such chains. No
preconditioner is used: the spectrum of ``gamma P_pi`` is one eigenvalue ``gamma`` (constants)
and a cluster whose radius is the chain's mixing rate, which Krylov methods already exploit (a
polynomial preconditioner such as a truncated Neumann series costs one product per degree, as a
Krylov iteration does; it was not tried).

From :data:`high_layer.limits.MIXED_MIN_STATES` joint states on, the evaluation first runs mixed-precision iterative
refinement: residuals in float64, corrections from float32 BiCGSTAB solves on a float32 copy of
the operator (about half the time per product). It reaches the same tolerance with about 20%
less time on fast-mixing chains and hands over to float64 as soon as a correction stalls.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse.linalg import LinearOperator, bicgstab, gcrotmk, gmres

from high_layer.limits import MIXED_MIN_STATES
from high_layer.model import CaMDP, ModelError
from high_layer.operators.centralized import apply_joint_policy_transition, check_joint_policy, joint_policy_reward
from high_layer.operators.decentralized import DecentralizedTransition, policy_reward

__all__ = [
    "KrylovInfo",
    "KrylovMethod",
    "KrylovSolution",
    "Precision",
    "evaluate_joint_policy",
    "evaluate_structured",
    "solve_policy_system",
]

KrylovMethod = Literal["auto", "bicgstab", "gmres", "gcrotmk"]
Precision = Literal["auto", "double", "mixed"]

#: Largest number of Krylov iterations per solver call.
_MAXITER: Final = 2000
#: Restart length of GMRES (memory ``_RESTART * N`` floats).
_RESTART: Final = 30
#: Smallest relative residual asked of a single-precision correction in mixed-precision refinement.
_INNER_RTOL: Final = 1e-5
#: Largest number of refinement steps, and the residual reduction below which refinement has stalled.
_MAX_REFINE: Final = 6
_MIN_GAIN: Final = 0.1
#: Iterations of one single-precision correction; needing more means refinement does not pay.
_INNER_MAXITER: Final = 4


@dataclass(frozen=True)
class KrylovInfo:
    """How a Krylov solve went.

    Attributes
    ----------
    method : str
        Solvers used, joined by ``"+"`` (``"refine"`` for the mixed-precision phase, ``"initial
        guess"`` when the start already met the tolerance).
    iterations : int
        Krylov iterations, all solvers together.
    matvecs : int
        Double-precision products with ``P`` (including the final residual check).
    matvecs_low : int
        Single-precision products (mixed-precision refinement).
    residual : float
        True relative 2-norm residual ``||r - (I - gamma P) V||_2 / ||r||_2``.
    max_residual : float
        Its inf-norm, absolute.
    error_bound : float
        ``max_residual / (1 - gamma)``, a bound on ``max |V - V_exact|``.
    tol : float
        The relative residual asked for.
    converged : bool
        ``residual <= tol``.
    precision : {"double", "mixed"}
        Whether mixed-precision refinement ran first.
    multiply_adds : int or None
        Multiply-adds of one product with ``P_pi`` (decentralized operators only).
    """

    method: str
    iterations: int
    matvecs: int
    matvecs_low: int
    residual: float
    max_residual: float
    error_bound: float
    tol: float
    converged: bool
    precision: Literal["double", "mixed"] = "double"
    multiply_adds: int | None = None


@dataclass(frozen=True, eq=False)
class KrylovSolution:
    """The solution of ``(I - gamma P) V = r`` and how it was found.

    Attributes
    ----------
    V : ndarray, shape (S0, Ss, S1)
        Read-only.
    info : KrylovInfo
    """

    V: NDArray[np.float64]
    info: KrylovInfo


def _krylov(
    name: str, A: LinearOperator, b: NDArray[Any], x0: NDArray[Any] | None, tol: float, maxiter: int
) -> tuple[NDArray[Any], int, int]:
    """Run one scipy Krylov solver; return ``(x, solver_info, iterations)``."""
    count = [0]

    def callback(_: Any) -> None:
        count[0] += 1

    if name == "bicgstab":
        x, flag = bicgstab(A, b, x0=x0, rtol=tol, atol=0.0, maxiter=maxiter, callback=callback)
    elif name == "gmres":
        x, flag = gmres(
            A,
            b,
            x0=x0,
            rtol=tol,
            atol=0.0,
            restart=_RESTART,
            maxiter=maxiter,
            callback=callback,
            callback_type="pr_norm",
        )
    elif name == "gcrotmk":
        x, flag = gcrotmk(A, b, x0=x0, rtol=tol, atol=0.0, maxiter=maxiter, callback=callback)
    else:
        raise ValueError(f"method: expected 'auto', 'bicgstab', 'gmres' or 'gcrotmk', got {name!r}")
    return x, int(flag), count[0]


def solve_policy_system(
    apply_P: Callable[[NDArray[Any]], NDArray[Any]],
    r: NDArray[np.float64],
    gamma: float,
    *,
    tol: float = 1e-10,
    V0: ArrayLike | None = None,
    method: KrylovMethod = "auto",
    maxiter: int = _MAXITER,
    apply_P_low: Callable[[NDArray[Any]], NDArray[Any]] | None = None,
) -> KrylovSolution:
    """Solve ``(I - gamma P) V = r`` given only the product ``V -> P V`` (see the module notes).

    Parameters
    ----------
    apply_P : callable
        ``apply_P(V)`` for ``V`` of shape ``r.shape``, returning an array of that shape.
    r : ndarray, shape (S0, Ss, S1)
    gamma : float
    tol : float
        Relative 2-norm residual to reach.
    V0 : array_like, shape (S0, Ss, S1), optional
        Starting guess (zeros by default), e.g. the previous policy's value.
    method : {"auto", "bicgstab", "gmres", "gcrotmk"}
        ``"auto"`` is BiCGSTAB with a GCROT(m, k) restart if it fails to reach ``tol``.
    maxiter : int
        Iterations per solver call.
    apply_P_low : callable, optional
        The same product in single precision. When given, the solve starts with mixed-precision
        iterative refinement: residuals ``r - (I - gamma P) V`` in double precision, corrections
        from single-precision BiCGSTAB solves to a relative ``1e-5`` (at about half the cost per
        product); the double-precision solvers finish the job if refinement stalls.

    Returns
    -------
    KrylovSolution
        ``V`` of shape ``r.shape`` and its :class:`KrylovInfo` (``precision`` is ``"mixed"`` when
        ``apply_P_low`` was given).
    """
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol: must be finite and > 0, got {tol}")
    shape = r.shape
    n = r.size
    b = np.ascontiguousarray(r, dtype=np.float64).ravel()
    if V0 is None:
        x = np.zeros(n)
    else:
        x = np.asarray(V0, dtype=np.float64)
        if x.size != n:
            raise ModelError(f"V0: expected shape {shape}, got {x.shape}")
        x = x.ravel().copy()
    matvecs = [0]

    def residual_of(v: NDArray[np.float64]) -> NDArray[np.float64]:
        matvecs[0] += 1
        return b - (v - gamma * apply_P(v.reshape(shape)).ravel())

    def mv(v: NDArray[np.float64]) -> NDArray[np.float64]:
        matvecs[0] += 1
        v = np.asarray(v).ravel()
        return v - gamma * apply_P(v.reshape(shape)).ravel()

    A = LinearOperator((n, n), matvec=mv, dtype=np.float64)
    bnorm = float(np.linalg.norm(b))
    plan = ["bicgstab", "gcrotmk", "gmres"] if method == "auto" else [method]
    used: list[str] = []
    iterations = 0
    if bnorm == 0.0:  # r = 0: V = 0 exactly
        x[:] = 0.0
    res = residual_of(x) if x.any() else b.copy()
    rel = float(np.linalg.norm(res)) / bnorm if bnorm > 0 else 0.0
    low = [0]
    if apply_P_low is not None and rel > tol:
        g32 = np.float32(gamma)

        def mv_low(v: NDArray[Any]) -> NDArray[Any]:
            low[0] += 1
            v = np.asarray(v, dtype=np.float32).ravel()
            return v - g32 * apply_P_low(v.reshape(shape)).ravel()

        A_low = LinearOperator((n, n), matvec=mv_low, dtype=np.float32)
        used.append("refine")
        for _ in range(_MAX_REFINE):
            if rel <= tol:
                break
            scale = float(np.linalg.norm(res))
            rhs = (res / scale).astype(np.float32)
            # ask a correction for no more than the remaining factor to tol (with a margin of 2)
            inner = min(0.1, max(_INNER_RTOL, 0.5 * tol * bnorm / scale))
            d, flag, its = _krylov("bicgstab", A_low, rhs, None, inner, _INNER_MAXITER)
            iterations += its
            if not np.all(np.isfinite(d)):
                break
            x_new = x + scale * d.astype(np.float64)
            res_new = residual_of(x_new)
            rel_new = float(np.linalg.norm(res_new)) / bnorm
            # a slowly mixing chain makes single-precision solves slow and weak: hand over to double
            stalled = flag != 0 or not rel_new < _MIN_GAIN * rel
            if rel_new < rel:
                x, res, rel = x_new, res_new, rel_new
            if stalled:  # leave the rest to double precision
                break
    for name in plan:
        if rel <= tol:
            break
        # ask the solver for a little more than tol: its own residual estimate may drift from the true one
        x_new, _flag, its = _krylov(name, A, b, x, 0.5 * tol, maxiter)
        used.append(name)
        iterations += its
        res_new = residual_of(x_new)
        rel_new = float(np.linalg.norm(res_new)) / bnorm
        if np.isfinite(rel_new) and rel_new < rel:
            x, res, rel = x_new, res_new, rel_new
    max_res = float(np.max(np.abs(res))) if n else 0.0
    info = KrylovInfo(
        method="+".join(used) if used else "initial guess",
        iterations=iterations,
        matvecs=matvecs[0],
        matvecs_low=low[0],
        residual=rel,
        max_residual=max_res,
        error_bound=max_res / (1.0 - gamma),
        tol=tol,
        converged=rel <= tol,
        precision="mixed" if apply_P_low is not None else "double",
    )
    V = x.reshape(shape)
    V.setflags(write=False)
    return KrylovSolution(V, info)


def evaluate_structured(
    model: CaMDP,
    pi0: ArrayLike,
    pi1: ArrayLike,
    *,
    tol: float = 1e-10,
    V0: ArrayLike | None = None,
    method: KrylovMethod = "auto",
    precision: Precision = "auto",
) -> KrylovSolution:
    """Value of a decentralized joint policy by a Krylov solve on the factored ``P_pi``.

    Parameters
    ----------
    model : CaMDP
    pi0 : array_like of int, shape (S0, Ss)
    pi1 : array_like of int, shape (S1, Ss)
    tol : float
        Relative 2-norm residual ``||r_pi - (I - gamma P_pi) V||_2 / ||r_pi||_2`` to reach.
    V0 : array_like, shape (S0, Ss, S1), optional
        Warm start (e.g. the value of the previous policy in a co-adaptation run).
    method : {"auto", "bicgstab", "gmres", "gcrotmk"}
        Double-precision solver (see :func:`solve_policy_system`).
    precision : {"auto", "double", "mixed"}
        ``"mixed"``: start with mixed-precision iterative refinement (single-precision products
        for the corrections, double-precision residuals; the tolerance means the same). ``"auto"``:
        mixed from :data:`high_layer.limits.MIXED_MIN_STATES` joint states on, where it saves about a third of the time.

    Returns
    -------
    KrylovSolution
        ``V`` of shape (S0, Ss, S1); its info also gives ``multiply_adds`` of one product with ``P_pi``.
    """
    if precision not in ("auto", "double", "mixed"):
        raise ValueError(f"precision: expected 'auto', 'double' or 'mixed', got {precision!r}")
    mixed = precision == "mixed" or (precision == "auto" and model.n_states >= MIXED_MIN_STATES)
    op = DecentralizedTransition.from_policy(model, pi0, pi1)
    low = DecentralizedTransition.from_policy(model, op.pi0, op.pi1, dtype=np.float32) if mixed else None
    r = policy_reward(model, op.pi0, op.pi1)
    sol = solve_policy_system(op, r, model.gamma, tol=tol, V0=V0, method=method, apply_P_low=low)
    return KrylovSolution(sol.V, dataclasses.replace(sol.info, multiply_adds=op.multiply_adds))


def evaluate_joint_policy(
    model: CaMDP,
    a0: ArrayLike,
    a1: ArrayLike,
    *,
    tol: float = 1e-10,
    V0: ArrayLike | None = None,
    method: KrylovMethod = "auto",
) -> KrylovSolution:
    """Value of a centralized joint policy ``(a0, a1)``, each of shape (S0, Ss, S1), by a Krylov solve.

    Returns a :class:`KrylovSolution` as :func:`evaluate_structured`; each product costs about as
    much as :func:`high_layer.operators.centralized.q_values`.
    """
    a0, a1 = check_joint_policy(model, a0, a1)
    r = joint_policy_reward(model, a0, a1)
    return solve_policy_system(
        lambda V: apply_joint_policy_transition(model, a0, a1, V), r, model.gamma, tol=tol, V0=V0, method=method
    )
