"""Inverse dynamics of a serial chain of hinges, compiled: ``tau = M(q) ddq + C(q, dq) dq + G(q)`` for any n.

What a controller or the patient's internal model needs of an arm of any number of joints, in the
block loop: the exo's own bias torques (self-compensation), the arm-plus-exo inverse dynamics
(computed torque), the believed arm's feedforward and gravity. The planar arm keeps its closed forms
(:mod:`low_layer.rigid`, :mod:`low_layer.patient.intention`), bit for bit; an arm of any other shape
uses :func:`chain_torques`.

A chain is one row per joint, proximal to distal (:data:`CHAIN_FIELDS`): the joint's axis and a
point on it, the mass, centre of mass and inertia of what that joint moves alone (the body it ends,
with any bodies welded to it; joints acting in sequence in one body, as the three shoulder hinges
of ``arm4``, leave the earlier ones massless), all in world coordinates at the zero pose (every
joint at its ``qpos0``), and the joint's armature. The pose at ``q`` is the product of exponentials
of the joint screws (Lynch & Park 2017, *Modern Robotics*, ch. 4), and the torques come from the
recursive Newton-Euler algorithm in world coordinates (Featherstone 2008, *Rigid Body Dynamics
Algorithms*, ch. 5; Craig 2005 ch. 6): velocities and accelerations outward, forces and moments
inward, gravity as an upward acceleration of the base. :func:`chain_rows` reads the rows from a
compiled MuJoCo model; the tests check :func:`chain_torques` against MuJoCo's own ``mj_rne`` and
``mj_crb`` (:class:`~low_layer.rigid_chain.ChainDynamics`) and against the planar closed form.

Angles in rad (as ``qpos``), velocities in rad/s, torques in N m, gravity in m/s^2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import LowLayerError
from .jit import compiled, inlined

__all__ = [
    "CHAIN_FIELDS", "GRAVITY_SAMPLES", "ChainError", "chain_gravity_torques", "chain_inertia", "chain_inverse_dynamics",
    "chain_rows", "chain_torques", "chain_torques_and_inertia", "chain_torques_many", "largest_gravity",
]  # fmt: skip

#: Columns of a chain row: the axis (unit) and a point on it at the zero pose, the joint's ``qpos0`` (its zero angle),
#: the mass it moves alone, that mass's centre and its inertia about that centre at the zero pose
#: (``xx, yy, zz, xy, xz, yz``), the joint's armature.
CHAIN_FIELDS: Final = (
    "axis_x", "axis_y", "axis_z", "point_x", "point_y", "point_z", "zero_angle",
    "mass", "com_x", "com_y", "com_z", "i_xx", "i_yy", "i_zz", "i_xy", "i_xz", "i_yz", "armature",
)  # fmt: skip
_AX, _PT, _Q0, _MASS, _COM, _IN, _ARM = (
    CHAIN_FIELDS.index(f) for f in ("axis_x", "point_x", "zero_angle", "mass", "com_x", "i_xx", "armature")
)
#: Columns of the per-joint work rows of :func:`chain_torques`: axis, point, centre, angular velocity and
#: acceleration, the link's own force and moment (3 each).
_WORK: Final = 21


class ChainError(LowLayerError):
    """A model's joints do not form a serial chain of hinges; the message names the joint or body."""


#: Columns of a link's frame at a pose (:func:`_link_frames`): the joint's axis and point, the link's centre
#: relative to that point, its inertia about the centre (``xx, yy, zz, xy, xz, yz``), all in world coordinates.
_FRAME: Final = 15


@inlined
def _link_frames(
    rows: NDArray[np.float64], col: int, q: NDArray[np.float64], frames: NDArray[np.float64], inertia: bool = True
) -> None:
    """Each link's frame at ``q`` into ``frames`` (shape (n, _FRAME)): the product of exponentials, outward.

    ``inertia`` False leaves the inertia columns unset (what gravity alone does not need).
    """
    n = q.shape[0]
    # the pose so far (rotation r, translation t of the product of exponentials)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    t0, t1, t2 = 0.0, 0.0, 0.0
    for k in range(n):
        c = col
        ux, uy, uz = rows[k, c + _AX], rows[k, c + _AX + 1], rows[k, c + _AX + 2]
        sx, sy, sz = rows[k, c + _PT], rows[k, c + _PT + 1], rows[k, c + _PT + 2]
        # the axis and its point now (the pose of the joints before this one)
        zx = r00 * ux + r01 * uy + r02 * uz
        zy = r10 * ux + r11 * uy + r12 * uz
        zz = r20 * ux + r21 * uy + r22 * uz
        ax = r00 * sx + r01 * sy + r02 * sz + t0
        ay = r10 * sx + r11 * sy + r12 * sz + t1
        az = r20 * sx + r21 * sy + r22 * sz + t2
        # this joint's exponential at the zero pose: rotation e about u by q - qpos0 (Rodrigues), then the pose
        th = q[k] - rows[k, c + _Q0]
        ct, st = math.cos(th), math.sin(th)
        vt = 1.0 - ct
        e00, e01, e02 = ct + ux * ux * vt, ux * uy * vt - uz * st, ux * uz * vt + uy * st
        e10, e11, e12 = uy * ux * vt + uz * st, ct + uy * uy * vt, uy * uz * vt - ux * st
        e20, e21, e22 = uz * ux * vt - uy * st, uz * uy * vt + ux * st, ct + uz * uz * vt
        f0 = sx - (e00 * sx + e01 * sy + e02 * sz)
        f1 = sy - (e10 * sx + e11 * sy + e12 * sz)
        f2 = sz - (e20 * sx + e21 * sy + e22 * sz)
        t0, t1, t2 = (
            r00 * f0 + r01 * f1 + r02 * f2 + t0,
            r10 * f0 + r11 * f1 + r12 * f2 + t1,
            r20 * f0 + r21 * f1 + r22 * f2 + t2,
        )
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
            r00 * e00 + r01 * e10 + r02 * e20, r00 * e01 + r01 * e11 + r02 * e21, r00 * e02 + r01 * e12 + r02 * e22,
            r10 * e00 + r11 * e10 + r12 * e20, r10 * e01 + r11 * e11 + r12 * e21, r10 * e02 + r11 * e12 + r12 * e22,
            r20 * e00 + r21 * e10 + r22 * e20, r20 * e01 + r21 * e11 + r22 * e21, r20 * e02 + r21 * e12 + r22 * e22,
        )  # fmt: skip
        # the link's centre now, from the joint's point
        mx, my, mz = rows[k, c + _COM], rows[k, c + _COM + 1], rows[k, c + _COM + 2]
        gx = r00 * mx + r01 * my + r02 * mz + t0 - ax
        gy = r10 * mx + r11 * my + r12 * mz + t1 - ay
        gz = r20 * mx + r21 * my + r22 * mz + t2 - az
        row = frames[k]
        row[0], row[1], row[2], row[3], row[4], row[5] = zx, zy, zz, ax, ay, az
        row[6], row[7], row[8] = gx, gy, gz
        if not inertia:
            continue
        # inertia now, I = R I0 R^T: B = I0 R^T column by column, then J = R B (symmetric: its upper triangle)
        i = c + _IN
        ixx, iyy, izz = rows[k, i], rows[k, i + 1], rows[k, i + 2]
        ixy, ixz, iyz = rows[k, i + 3], rows[k, i + 4], rows[k, i + 5]
        b00 = ixx * r00 + ixy * r01 + ixz * r02
        b10 = ixy * r00 + iyy * r01 + iyz * r02
        b20 = ixz * r00 + iyz * r01 + izz * r02
        b01 = ixx * r10 + ixy * r11 + ixz * r12
        b11 = ixy * r10 + iyy * r11 + iyz * r12
        b21 = ixz * r10 + iyz * r11 + izz * r12
        b02 = ixx * r20 + ixy * r21 + ixz * r22
        b12 = ixy * r20 + iyy * r21 + iyz * r22
        b22 = ixz * r20 + iyz * r21 + izz * r22
        row[9] = r00 * b00 + r01 * b10 + r02 * b20
        row[12] = r00 * b01 + r01 * b11 + r02 * b21
        row[13] = r00 * b02 + r01 * b12 + r02 * b22
        row[10] = r10 * b01 + r11 * b11 + r12 * b21
        row[14] = r10 * b02 + r11 * b12 + r12 * b22
        row[11] = r20 * b02 + r21 * b12 + r22 * b22


@inlined
def _scratch(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The frames (n, _FRAME) and the Newton-Euler work rows (n, _WORK) of one call, in one allocation."""
    buf = np.empty(n * (_FRAME + _WORK))
    return buf[: n * _FRAME].reshape((n, _FRAME)), buf[n * _FRAME :].reshape((n, _WORK))


@compiled
def chain_torques(
    rows: NDArray[np.float64],
    col: int,
    gravity: NDArray[np.float64],
    q: NDArray[np.float64],
    dq: NDArray[np.float64],
    ddq: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """``M(q) ddq + C(q, dq) dq + G(q)`` of a chain into ``out`` (recursive Newton-Euler; the formula).

    Parameters
    ----------
    rows : ndarray, shape (n, >= col + len(CHAIN_FIELDS))
        The chain's rows (:data:`CHAIN_FIELDS`) from column ``col`` (a component's per-joint constants
        may hold other columns first).
    col : int
        First column of the chain's fields.
    gravity : ndarray, shape (3,)
        Gravitational acceleration, m/s^2 (zeros: inertial terms alone).
    q, dq, ddq : ndarray, shape (n,)
        Joint angles (as ``qpos``), velocities and accelerations.
    out : ndarray, shape (n,)
        Receives the joint torques, N m, armature times ``ddq`` included.
    """
    frames, w = _scratch(q.shape[0])
    _link_frames(rows, col, q, frames)
    _newton_euler(rows, col, gravity, frames, dq, ddq, w, out)


@compiled
def chain_torques_and_inertia(
    rows: NDArray[np.float64],
    col: int,
    gravity: NDArray[np.float64],
    q: NDArray[np.float64],
    dq: NDArray[np.float64],
    ddq: NDArray[np.float64],
    out: NDArray[np.float64],
    inertia: NDArray[np.float64],
) -> None:
    """:func:`chain_torques` into ``out`` and :func:`chain_inertia` into ``inertia`` (shape (n, n)), at one ``q``.

    The same numbers as the two calls, bit for bit, from one pass for the link frames (what the
    patient's intention needs at the reference every step).
    """
    frames, w = _scratch(q.shape[0])
    _link_frames(rows, col, q, frames)
    _newton_euler(rows, col, gravity, frames, dq, ddq, w, out)
    _composite_inertia(rows, col, frames, inertia)


@compiled
def chain_gravity_torques(
    rows: NDArray[np.float64], col: int, gravity: NDArray[np.float64], q: NDArray[np.float64], out: NDArray[np.float64]
) -> None:
    """The gravity torques ``G(q)`` of a chain into ``out``: :func:`chain_torques` at rest, at a fraction of its cost.

    The same numbers as ``chain_torques(rows, col, gravity, q, 0, 0, out)`` (the Newton-Euler passes
    with every velocity and acceleration zero, term for term; a zero may differ in sign), without the
    links' inertias and the velocity terms: what a weight support needs every control period.

    Parameters
    ----------
    rows : ndarray, shape (n, >= col + len(CHAIN_FIELDS))
    col : int
    gravity : ndarray, shape (3,)
    q : ndarray, shape (n,)
    out : ndarray, shape (n,)
        Receives the joint torques, N m.
    """
    frames, w = _scratch(q.shape[0])
    _link_frames(rows, col, q, frames, False)
    n = q.shape[0]
    v0, v1, v2 = -gravity[0], -gravity[1], -gravity[2]  # the base's upward acceleration, the same at every link
    for k in range(n):
        fr = frames[k]
        gx, gy, gz = fr[6], fr[7], fr[8]
        m = rows[k, col + _MASS]
        fx, fy, fz = m * v0, m * v1, m * v2
        row = w[k]
        row[6], row[7], row[8] = fx, fy, fz
        # the moment of the link's weight about the joint's point (its centre's own moment is zero at rest)
        row[9], row[10], row[11] = gy * fz - gz * fy, gz * fx - gx * fz, gx * fy - gy * fx
    bx, by, bz, nx, ny, nz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    qx, qy, qz = 0.0, 0.0, 0.0
    for k in range(n - 1, -1, -1):
        fr, row = frames[k], w[k]
        ax, ay, az = fr[3], fr[4], fr[5]
        dx, dy, dz = qx - ax, qy - ay, qz - az
        nx += dy * bz - dz * by + row[9]
        ny += dz * bx - dx * bz + row[10]
        nz += dx * by - dy * bx + row[11]
        bx, by, bz = bx + row[6], by + row[7], bz + row[8]
        qx, qy, qz = ax, ay, az
        out[k] = fr[0] * nx + fr[1] * ny + fr[2] * nz


@inlined
def _newton_euler(
    rows: NDArray[np.float64],
    col: int,
    gravity: NDArray[np.float64],
    frames: NDArray[np.float64],
    dq: NDArray[np.float64],
    ddq: NDArray[np.float64],
    w: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """The Newton-Euler passes of :func:`chain_torques` on the link frames at ``q`` (``w``: work rows)."""
    n = frames.shape[0]
    # the previous link's angular velocity and acceleration, reference point and its linear acceleration
    # (the base: gravity up)
    w0, w1, w2, a0, a1, a2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    v0, v1, v2 = -gravity[0], -gravity[1], -gravity[2]
    for k in range(n):
        fr = frames[k]
        zx, zy, zz, ax, ay, az = fr[0], fr[1], fr[2], fr[3], fr[4], fr[5]
        # acceleration of the joint's point as a point of the previous link
        dx, dy, dz = ax - p0, ay - p1, az - p2
        cx, cy, cz = w1 * dz - w2 * dy, w2 * dx - w0 * dz, w0 * dy - w1 * dx
        v0 += a1 * dz - a2 * dy + w1 * cz - w2 * cy
        v1 += a2 * dx - a0 * dz + w2 * cx - w0 * cz
        v2 += a0 * dy - a1 * dx + w0 * cy - w1 * cx
        p0, p1, p2 = ax, ay, az
        # angular acceleration (with the previous link's velocity) and velocity of this link
        qd, qdd = dq[k], ddq[k]
        a0 += zx * qdd + (w1 * zz - w2 * zy) * qd
        a1 += zy * qdd + (w2 * zx - w0 * zz) * qd
        a2 += zz * qdd + (w0 * zy - w1 * zx) * qd
        w0, w1, w2 = w0 + zx * qd, w1 + zy * qd, w2 + zz * qd
        # the link's centre's acceleration
        gx, gy, gz = fr[6], fr[7], fr[8]
        cx, cy, cz = w1 * gz - w2 * gy, w2 * gx - w0 * gz, w0 * gy - w1 * gx
        m = rows[k, col + _MASS]
        fx = m * (v0 + a1 * gz - a2 * gy + w1 * cz - w2 * cy)
        fy = m * (v1 + a2 * gx - a0 * gz + w2 * cx - w0 * cz)
        fz = m * (v2 + a0 * gy - a1 * gx + w0 * cy - w1 * cx)
        # the link's inertia now times the angular acceleration and velocity
        j00, j11, j22, j01, j02, j12 = fr[9], fr[10], fr[11], fr[12], fr[13], fr[14]
        h0 = j00 * w0 + j01 * w1 + j02 * w2
        h1 = j01 * w0 + j11 * w1 + j12 * w2
        h2 = j02 * w0 + j12 * w1 + j22 * w2
        n0 = j00 * a0 + j01 * a1 + j02 * a2 + w1 * h2 - w2 * h1
        n1 = j01 * a0 + j11 * a1 + j12 * a2 + w2 * h0 - w0 * h2
        n2 = j02 * a0 + j12 * a1 + j22 * a2 + w0 * h1 - w1 * h0
        # the moment of the link's own force about the joint's point, added to its moment about the centre
        n0 += gy * fz - gz * fy
        n1 += gz * fx - gx * fz
        n2 += gx * fy - gy * fx
        row = w[k]
        row[0], row[1], row[2], row[3], row[4], row[5] = zx, zy, zz, ax, ay, az
        row[6], row[7], row[8], row[9], row[10], row[11] = fx, fy, fz, n0, n1, n2
    # inward: the force and moment (about each joint's point) the chain beyond each joint needs
    bx, by, bz, nx, ny, nz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    qx, qy, qz = 0.0, 0.0, 0.0
    for k in range(n - 1, -1, -1):
        row = w[k]
        ax, ay, az = row[3], row[4], row[5]
        dx, dy, dz = qx - ax, qy - ay, qz - az  # from this joint's point to the next one's
        nx += dy * bz - dz * by + row[9]
        ny += dz * bx - dx * bz + row[10]
        nz += dx * by - dy * bx + row[11]
        bx, by, bz = bx + row[6], by + row[7], bz + row[8]
        qx, qy, qz = ax, ay, az
        out[k] = row[0] * nx + row[1] * ny + row[2] * nz + rows[k, col + _ARM] * ddq[k]


@compiled
def chain_inertia(rows: NDArray[np.float64], col: int, q: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """The joint-space inertia ``M(q)`` of a chain into ``out`` (composite rigid bodies; the formula).

    ``M[i, j]`` (``i <= j``) is joint ``i``'s torque when joint ``j`` alone accelerates at 1 rad/s^2 from
    rest: the composite of the links beyond ``j`` (mass ``m``, centre ``c``, inertia ``I_j`` about joint
    ``j``'s point ``a_j``) turning about ``z_j`` needs the moment ``I_j z_j + (a_j - a_i) x (z_j x m (c -
    a_j))`` about ``a_i``, projected on ``z_i`` (Featherstone 2008, ch. 6, in world coordinates); the
    armature is on the diagonal. One outward pass for the frames and one inward for the composites,
    where ``n`` calls of :func:`chain_torques` would repeat the outward pass ``n`` times.

    Parameters
    ----------
    rows : ndarray, shape (n, >= col + len(CHAIN_FIELDS))
        The chain's rows from column ``col``.
    col : int
        First column of the chain's fields.
    q : ndarray, shape (n,)
        Joint angles (as ``qpos``).
    out : ndarray, shape (n, n)
        Receives ``M(q)``, kg m^2.
    """
    frames = np.empty((q.shape[0], _FRAME))
    _link_frames(rows, col, q, frames)
    _composite_inertia(rows, col, frames, out)


@inlined
def _composite_inertia(
    rows: NDArray[np.float64], col: int, frames: NDArray[np.float64], out: NDArray[np.float64]
) -> None:
    """The composite-body pass of :func:`chain_inertia` on the link frames at ``q``."""
    n = frames.shape[0]
    # the composite beyond each joint: mass, first moment (mass x centre) and inertia about the origin
    mc, h0, h1, h2 = 0.0, 0.0, 0.0, 0.0
    o00, o11, o22, o01, o02, o12 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for j in range(n - 1, -1, -1):
        fr = frames[j]
        m = rows[j, col + _MASS]
        gx, gy, gz = fr[6] + fr[3], fr[7] + fr[4], fr[8] + fr[5]  # the link's centre in the world
        g2 = gx * gx + gy * gy + gz * gz
        mc += m
        h0, h1, h2 = h0 + m * gx, h1 + m * gy, h2 + m * gz
        o00 += fr[9] + m * (g2 - gx * gx)
        o11 += fr[10] + m * (g2 - gy * gy)
        o22 += fr[11] + m * (g2 - gz * gz)
        o01 += fr[12] - m * gx * gy
        o02 += fr[13] - m * gx * gz
        o12 += fr[14] - m * gy * gz
        zx, zy, zz, ax, ay, az = fr[0], fr[1], fr[2], fr[3], fr[4], fr[5]
        # the composite's inertia about a_j from the one about the origin (h = m c, the first moment):
        # I_a = I_o + (m |a|^2 - 2 h . a) 1 + h a^T + a h^T - m a a^T
        a2 = ax * ax + ay * ay + az * az
        ha = h0 * ax + h1 * ay + h2 * az
        d = mc * a2 - 2.0 * ha
        i00 = o00 + d - mc * ax * ax + 2.0 * h0 * ax
        i11 = o11 + d - mc * ay * ay + 2.0 * h1 * ay
        i22 = o22 + d - mc * az * az + 2.0 * h2 * az
        i01 = o01 - mc * ax * ay + h0 * ay + ax * h1
        i02 = o02 - mc * ax * az + h0 * az + ax * h2
        i12 = o12 - mc * ay * az + h1 * az + ay * h2
        vx = i00 * zx + i01 * zy + i02 * zz
        vy = i01 * zx + i11 * zy + i12 * zz
        vz = i02 * zx + i12 * zy + i22 * zz
        # the force the composite needs, z_j x m (c - a_j) = z_j x (h - m a_j)
        rx, ry, rz = h0 - mc * ax, h1 - mc * ay, h2 - mc * az
        fx, fy, fz = zy * rz - zz * ry, zz * rx - zx * rz, zx * ry - zy * rx
        for i in range(j + 1):
            fi = frames[i]
            ex, ey, ez = ax - fi[3], ay - fi[4], az - fi[5]
            mx = vx + ey * fz - ez * fy
            my = vy + ez * fx - ex * fz
            mz = vz + ex * fy - ey * fx
            value = fi[0] * mx + fi[1] * my + fi[2] * mz
            out[i, j] = value
            out[j, i] = value
        out[j, j] += rows[j, col + _ARM]


@compiled
def chain_torques_many(
    rows: NDArray[np.float64],
    gravity: NDArray[np.float64],
    q: NDArray[np.float64],
    dq: NDArray[np.float64],
    ddq: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    """:func:`chain_torques` of every row of ``q``, ``dq``, ``ddq`` (shape (K, n)) into ``out`` (K, n), compiled."""
    for k in range(q.shape[0]):
        chain_torques(rows, 0, gravity, q[k], dq[k], ddq[k], out[k])


def chain_inverse_dynamics(
    rows: ArrayLike, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike, gravity: ArrayLike = (0.0, 0.0, -9.81)
) -> NDArray[np.float64]:
    """:func:`chain_torques` over arrays: joint torques, shape (..., n), N m.

    Parameters
    ----------
    rows : array_like, shape (n, len(CHAIN_FIELDS))
        The chain (:func:`chain_rows`).
    q, dq, ddq : array_like, shape (..., n)
    gravity : array_like, shape (3,)
        m/s^2 (default MuJoCo's, along -z).
    """
    table = np.ascontiguousarray(rows, dtype=np.float64)
    g = np.ascontiguousarray(gravity, dtype=np.float64)
    if table.ndim != 2 or table.shape[1] != len(CHAIN_FIELDS) or g.shape != (3,):
        raise ChainError(
            f"rows, gravity: expected shapes (n, {len(CHAIN_FIELDS)}) and (3,), got {table.shape}, {g.shape}"
        )
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (q, dq, ddq)))
    n = table.shape[0]
    if arrays[0].shape[-1:] != (n,):
        raise ChainError(f"q, dq, ddq: expected shape (..., {n}), got {arrays[0].shape}")
    flat = [np.ascontiguousarray(a.reshape(-1, n)) for a in arrays]
    out = np.empty_like(flat[0])
    chain_torques_many(table, g, flat[0], flat[1], flat[2], out)
    return out.reshape(arrays[0].shape)


#: Poses sampled in a joint range for a chain's largest gravity torques (:func:`largest_gravity`).
GRAVITY_SAMPLES: Final = 4096


def largest_gravity(
    rows: ArrayLike, ranges: ArrayLike, gravity: ArrayLike, pose: ArrayLike | None = None
) -> tuple[float, ...]:
    """A chain's largest gravity torque per joint over a joint range, N m (at least 1e-6).

    The largest ``|G_j(q)|`` over :data:`GRAVITY_SAMPLES` poses drawn uniformly in ``ranges`` (seeded:
    the same every time) and ``pose``, if given; for the planar arm this is its segments horizontal.

    Parameters
    ----------
    rows : array_like, shape (n, len(CHAIN_FIELDS))
    ranges : array_like, shape (n, 2)
        ``(lo, hi)`` per joint, rad.
    gravity : array_like, shape (3,)
    pose : array_like, shape (n,), optional
    """
    lo, hi = np.asarray(ranges, dtype=np.float64).T
    poses = np.random.default_rng(0).uniform(lo, hi, (GRAVITY_SAMPLES, lo.shape[0]))
    if pose is not None:
        poses = np.vstack([poses, np.asarray(pose, dtype=np.float64)])
    zero = np.zeros_like(poses)
    g = chain_inverse_dynamics(rows, poses, zero, zero, gravity)
    return tuple(float(x) for x in np.maximum(np.abs(g).max(axis=0), 1e-6))


def chain_rows(model: mujoco.MjModel, joints: Sequence[str]) -> NDArray[np.float64]:
    """The rows of a chain of named hinges of a compiled model (:data:`CHAIN_FIELDS`), shape (n, 18).

    Each joint moves the body it belongs to and every body below it that no later chain joint moves;
    joints after the first in a body move all of it, so the earlier ones get no mass.

    Raises
    ------
    ChainError
        On an unknown or non-hinge joint, joints not each in the body of the previous one or a body
        below it, another joint moving a body of the chain, or a chain that does not hang from a
        body with no joints above it.
    """
    names = tuple(joints)
    if not names:
        raise ChainError("joints: expected at least one joint name")
    ids = []
    for name in names:
        try:
            ids.append(int(model.joint(name).id))
        except KeyError:
            raise ChainError(f"joints: the model has no joint {name!r}") from None
    for name, j in zip(names, ids, strict=True):
        if int(model.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_HINGE):
            raise ChainError(f"joints: {name!r} is not a hinge")
    body_of = [int(model.jnt_bodyid[j]) for j in ids]

    def ancestors(b: int) -> list[int]:
        out = [b]
        while b != 0:
            b = int(model.body_parentid[b])
            out.append(b)
        return out

    for k in range(1, len(ids)):
        if body_of[k - 1] not in ancestors(body_of[k]):
            raise ChainError(f"joints: {names[k]!r} is not in the body of {names[k - 1]!r} or below it")
    for k in range(1, len(ids)):
        if body_of[k] == body_of[k - 1] and ids[k] < ids[k - 1]:
            raise ChainError(
                f"joints: {names[k]!r} acts before {names[k - 1]!r} in their body (list them in the model's order)"
            )
    if any(int(model.body_jntnum[b]) for b in ancestors(body_of[0])[1:]):
        raise ChainError(f"joints: the chain's first joint {names[0]!r} hangs from a body that a joint moves")
    chain = set(ids)
    d = mujoco.MjData(model)
    d.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, d)
    rows = np.zeros((len(ids), len(CHAIN_FIELDS)))
    last_in_body = {b: k for k, b in enumerate(body_of)}  # a body's mass goes to its last chain joint
    for k, j in enumerate(ids):
        rows[k, _AX : _AX + 3] = d.xaxis[j]
        rows[k, _PT : _PT + 3] = d.xanchor[j]
        rows[k, _Q0] = model.qpos0[model.jnt_qposadr[j]]
        rows[k, _ARM] = model.dof_armature[model.jnt_dofadr[j]]
    masses: dict[int, list[tuple[float, NDArray[np.float64], NDArray[np.float64]]]] = {}
    for b in range(1, model.nbody):
        up = ancestors(b)
        owner = next((x for x in up if x in last_in_body), None)
        if owner is None:
            continue
        moved = [x for x in up[: up.index(owner)] if model.body_jntnum[x]]
        if moved:  # the nearest body with chain joints is above a body with joints of its own
            jnt = int(model.body_jntadr[moved[0]])
            raise ChainError(f"joints: joint {model.joint(jnt).name!r} moves body {model.body(b).name!r} of the chain")
        if any(int(model.body_jntadr[owner]) + i not in chain for i in range(int(model.body_jntnum[owner]))):
            raise ChainError(f"joints: body {model.body(owner).name!r} has a joint outside the chain")
        rot = d.ximat[b].reshape(3, 3)
        inertia = rot @ np.diag(model.body_inertia[b]) @ rot.T
        masses.setdefault(last_in_body[owner], []).append((float(model.body_mass[b]), d.xipos[b].copy(), inertia))
    for k, parts in masses.items():
        m = sum(p[0] for p in parts)
        com = sum(p[0] * p[1] for p in parts) / m if m > 0 else np.zeros(3)
        total = np.zeros((3, 3))
        for mb, cb, ib in parts:
            r = cb - com
            total += ib + mb * (float(r @ r) * np.eye(3) - np.outer(r, r))  # parallel axis
        rows[k, _MASS] = m
        rows[k, _COM : _COM + 3] = com
        rows[k, _IN : _IN + 6] = total[0, 0], total[1, 1], total[2, 2], total[0, 1], total[0, 2], total[1, 2]
    return rows
