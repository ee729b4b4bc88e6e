"""SO(3) in CasADi expressions, for the trajectory optimiser (no Euler angles, no wrap-around).

The optimiser's rotation increments are Exp(w) about a reference, taken as unit quaternions
(:func:`exp_quat`, with the series of its coefficients near the identity, a branch the solver's derivatives
pass through smoothly, so an increment of exactly zero, where every solve starts, has exact first and second
derivatives). Turning a vector (:func:`quat_rotate`), composing step rotations (:func:`quat_mul`) and the
angle of a rotation (:func:`angle_squared`, from the versine 1 - cos theta = 2 |v|^2 of a unit quaternion
(v, w)) cost a few dozen operations each, where rotation matrices and their Log cost hundreds. :func:`log`
(Log of a rotation matrix, with the same care near the identity) serves formulations on rotation matrices.
Quaternions are [x, y, z, w], as :mod:`mftool.geometry.so3` orders them; the numpy versions the rest of mftool
uses are there.
"""

from __future__ import annotations

import casadi as ca

#: Below this squared angle (rad^2), or versine, the coefficients come from their Taylor series.
SERIES_BELOW = 1e-6


def exp_quat(w: ca.SX) -> ca.SX:
    """The unit quaternion (4,) [x, y, z, w] of Exp(``w``), ``w`` (3,) axis-angle in radians:
    (sin(theta / 2) w / theta, cos(theta / 2)), with the series of both coefficients in theta^2 near zero."""
    t2 = ca.dot(w, w)
    small = t2 < SERIES_BELOW
    # The closed forms are evaluated (and differentiated) away from 0 only.
    t = ca.sqrt(ca.if_else(small, 1.0, t2))
    s = ca.if_else(small, 0.5 - t2 / 48 + t2**2 / 3840, ca.sin(t / 2) / t)
    c = ca.if_else(small, 1 - t2 / 8 + t2**2 / 384, ca.cos(t / 2))
    return ca.vertcat(s * w, c)


def quat_rotate(q: ca.SX, v: ca.SX) -> ca.SX:
    """R(q) v (3,): the vector ``v`` (3,) turned by the unit quaternion ``q`` (4,) [x, y, z, w],
    v + 2 w (u x v) + 2 u x (u x v)."""
    uv = ca.cross(q[:3], v)
    return v + 2 * (q[3] * uv + ca.cross(q[:3], uv))


def quat_mul(p: ca.SX, q: ca.SX) -> ca.SX:
    """The Hamilton product p q (4,) of quaternions ``p``, ``q`` (4,) [x, y, z, w]: R(p q) = R(p) R(q)."""
    pv, pw, qv, qw = p[:3], p[3], q[:3], q[3]
    return ca.vertcat(pw * qv + qw * pv + ca.cross(pv, qv), pw * qw - ca.dot(pv, qv))


def angle_squared(u: ca.SX) -> ca.SX:
    """theta^2 = |Log(R)|^2 of a rotation from its versine ``u`` = 1 - cos(theta) (for a unit quaternion
    (v, w), 2 |v|^2, accurate near the identity): acos(1 - u)^2, by its series
    2 u + u^2 / 3 + 4 u^3 / 45 below SERIES_BELOW, where acos' derivative is singular but theta^2's is not.
    Exact away from the half turn (u = 2), like :func:`log`."""
    small = u < SERIES_BELOW
    return ca.if_else(small, 2 * u + u**2 / 3 + 4 * u**3 / 45, ca.acos(1 - ca.if_else(small, 0.0, u)) ** 2)


def log(R: ca.SX) -> ca.SX:
    """Log map: rotation matrix ``R`` (3, 3) -> axis-angle (3,), angle in [0, pi).

    Exact away from the cut locus (angles within about 1e-4 rad of pi, where the axis would have to come
    from R's symmetric part); the optimiser's rotations stay far from it."""
    s = sine_vector(R)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1)
    s2 = ca.dot(s, s)
    small = ca.logic_and(s2 < SERIES_BELOW, c > 0)
    # theta / sin(theta), with sin(theta) = |s| and theta = atan2(|s|, c).
    n = ca.sqrt(ca.if_else(small, 1.0, s2))
    k = ca.if_else(small, 1 + s2 / 6 + 3 * s2**2 / 40, ca.atan2(n, c) / n)
    return k * s


def sine_vector(R: ca.SX) -> ca.SX:
    """vee((R - R^T) / 2) (3,) of a rotation matrix ``R`` (3, 3): sin(theta) times the unit axis, linear in R."""
    return 0.5 * ca.vertcat(R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])


def log_from_sine(s: ca.SX) -> ca.SX:
    """Log of a rotation of less than a quarter turn from its sine vector ``s`` (3,) (:func:`sine_vector`), by
    the series of theta / sin(theta) in sin^2(theta): a polynomial, within 1e-6 of the exact Log up to 0.3 rad
    and 1e-4 up to 0.6 rad, 18 % short at a quarter turn (the most the turn rows let one step turn). The
    angular acceleration rows difference it; the turn rows bound each step's exact angle instead."""
    s2 = ca.dot(s, s)
    return (1 + s2 / 6 + 3 * s2**2 / 40 + 5 * s2**3 / 112) * s
