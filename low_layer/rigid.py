"""The rigid-body model a controller may know: a planar two-link chain hanging from the shoulder.

:class:`RigidModel` holds the chain's parameters: the exoskeleton's own links as identified from the
compiled MJCF (:meth:`RigidModel.exo_from_model`, what its maker knows), the human arm estimated from
the anthropometric tables (:meth:`RigidModel.from_anthropometry`), and their sum (the arm worn in the
exo). :func:`rigid_dynamics` gives its mass matrix and bias torques, :func:`rigid_terms` the same as
scalars (the compiled formula :func:`chain_terms`, which passive tracking's kernel calls),
:func:`gravity_terms` the gravity torques alone.

Joint order is ``(shoulder, elbow)``; angles in rad from hanging down, torques in N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .anthropometry import Anthropometry, ModelParameterError
from .jit import compiled
from .model import EXO_JOINTS

__all__ = [
    "GRAVITY",
    "RigidModel",
    "gravity_terms",
    "rigid_dynamics",
    "chain_terms",
    "rigid_terms",
]

#: Gravitational acceleration, m/s^2.
GRAVITY: Final = 9.81


@dataclass(frozen=True)
class RigidModel:
    """Planar two-link rigid-body parameters (shoulder at the origin, angles from hanging down).

    Attributes
    ----------
    m1, c1, i1, l1 : float
        Upper link mass (kg), COM distance (m), inertia about the COM (kg m^2), length (m).
    m2, c2, i2 : float
        Lower link mass, COM distance from the elbow, inertia about the COM.
    armature : tuple of float, length 2
        Reflected rotor inertia per joint, kg m^2.
    damping : tuple of float, length 2
        Viscous joint friction, N m s/rad.
    frictionloss : tuple of float, length 2
        Coulomb joint friction, N m.
    """

    m1: float
    c1: float
    i1: float
    l1: float
    m2: float
    c2: float
    i2: float
    armature: tuple[float, float] = (0.0, 0.0)
    damping: tuple[float, float] = (0.0, 0.0)
    frictionloss: tuple[float, float] = (0.0, 0.0)

    def __add__(self, other: RigidModel) -> RigidModel:
        """Combine two rigidly coupled chains with the same joint axes (arm worn in the exo)."""
        if abs(self.l1 - other.l1) > 1e-9:
            raise ModelParameterError(f"l1: chains of different upper-link length ({self.l1} vs {other.l1})")

        def merge(ma: float, ca: float, ia: float, mb: float, cb: float, ib: float) -> tuple[float, float, float]:
            m = ma + mb
            c = (ma * ca + mb * cb) / m
            return m, c, ia + ma * (ca - c) ** 2 + ib + mb * (cb - c) ** 2

        m1, c1, i1 = merge(self.m1, self.c1, self.i1, other.m1, other.c1, other.i1)
        m2, c2, i2 = merge(self.m2, self.c2, self.i2, other.m2, other.c2, other.i2)
        pair = lambda a, b: (a[0] + b[0], a[1] + b[1])  # noqa: E731
        return RigidModel(
            m1,
            c1,
            i1,
            self.l1,
            m2,
            c2,
            i2,
            pair(self.armature, other.armature),
            pair(self.damping, other.damping),
            pair(self.frictionloss, other.frictionloss),
        )

    @classmethod
    def from_anthropometry(cls, body: Anthropometry) -> RigidModel:
        """The human arm as a controller estimates it from the patient's height and mass."""
        u, f = body.upper_arm, body.forearm
        return cls(u.mass, u.com, u.inertia, u.length, f.mass, f.com, f.inertia)

    @classmethod
    def exo_from_model(cls, model: mujoco.MjModel) -> RigidModel:
        """The exoskeleton's own links as identified from the compiled MJCF (what its maker knows)."""
        up, lo = model.body("exo_upper_arm"), model.body("exo_forearm")
        l1 = float(-model.body("exo_forearm").pos[2])
        ja, jb = model.joint(EXO_JOINTS[0]), model.joint(EXO_JOINTS[1])
        da, db = int(ja.dofadr[0]), int(jb.dofadr[0])
        return cls(
            float(up.mass[0]),
            float(-up.ipos[2]),
            float(up.inertia[1]),
            l1,
            float(lo.mass[0]),
            float(-lo.ipos[2]),
            float(lo.inertia[1]),
            (float(model.dof_armature[da]), float(model.dof_armature[db])),
            (float(model.dof_damping[da]), float(model.dof_damping[db])),
            (float(model.dof_frictionloss[da]), float(model.dof_frictionloss[db])),
        )


def rigid_terms(
    p: RigidModel, q1: float, q2: float, dq1: float, dq2: float, gravity: float = GRAVITY
) -> tuple[float, float, float, float, float]:
    """Scalar kernel of :func:`rigid_dynamics`: ``(M11, M12, M22, h1, h2)`` as floats (:func:`chain_terms`)."""
    a0, a1 = p.armature
    return chain_terms(p.m1, p.l1, p.c1, p.i1, p.m2, p.c2, p.i2, a0, a1, gravity, q1, q2, dq1, dq2)


@compiled
def chain_terms(
    m1: float, l1: float, c1: float, i1: float, m2: float, c2: float, i2: float, arm0: float, arm1: float,
    gravity: float, q1: float, q2: float, dq1: float, dq2: float,
) -> tuple[float, float, float, float, float]:  # fmt: skip
    """``(M11, M12, M22, h1, h2)`` of the two-link chain with links ``m, l, c, i`` and armature (the formula)."""
    cq2, sq2 = math.cos(q2), math.sin(q2)
    a = m2 * l1 * c2
    m22 = i2 + m2 * c2 * c2
    m12 = m22 + a * cq2
    m11 = i1 + m1 * c1 * c1 + m22 + m2 * l1 * l1 + 2.0 * a * cq2
    g2 = gravity * m2 * c2 * math.sin(q1 + q2)
    g1 = gravity * (m1 * c1 + m2 * l1) * math.sin(q1) + g2
    h1 = -a * sq2 * (2.0 * dq1 * dq2 + dq2 * dq2) + g1
    h2 = a * sq2 * dq1 * dq1 + g2
    return m11 + arm0, m12, m22 + arm1, h1, h2


def gravity_terms(p: RigidModel, q1: float, q2: float, gravity: float = GRAVITY) -> tuple[float, float]:
    """Gravity torques ``(G1, G2)`` that hold the chain still at ``(q1, q2)``, N m."""
    g2 = gravity * p.m2 * p.c2 * math.sin(q1 + q2)
    return gravity * (p.m1 * p.c1 + p.m2 * p.l1) * math.sin(q1) + g2, g2


def rigid_dynamics(
    params: RigidModel, q: ArrayLike, dq: ArrayLike, gravity: float = GRAVITY
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mass matrix and bias torques of a planar two-link chain hanging from the shoulder.

    ``tau = M(q) ddq + h(q, dq)``, ``h`` = Coriolis/centrifugal + gravity (joint friction excluded);
    the armature is on the diagonal of ``M``.

    Parameters
    ----------
    params : RigidModel
    q, dq : array_like, shape (2,)
        Angles (rad, 0 = hanging) and velocities (rad/s).
    gravity : float
        m/s^2.

    Returns
    -------
    M : ndarray, shape (2, 2)
    h : ndarray, shape (2,)
    """
    qa, dqa = np.asarray(q, dtype=np.float64), np.asarray(dq, dtype=np.float64)
    m11, m12, m22, h1, h2 = rigid_terms(params, float(qa[0]), float(qa[1]), float(dqa[0]), float(dqa[1]), gravity)
    return np.array([[m11, m12], [m12, m22]]), np.array([h1, h2])
