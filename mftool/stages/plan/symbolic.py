"""SO(3) Exp and Log as CasADi expressions, for the trajectory optimiser (no Euler angles, no wrap-around).

Both are written with the series of their singular coefficients near the identity (a branch the solver's
derivatives pass through smoothly), so a rotation increment of exactly zero, where every solve starts, has
exact first and second derivatives. The numpy versions the rest of mftool uses are :mod:`mftool.geometry.so3`.
"""

from __future__ import annotations

import casadi as ca

#: Below this squared angle (rad^2) the coefficients come from their Taylor series.
SERIES_BELOW = 1e-6


def hat(w: ca.SX) -> ca.SX:
    """The skew matrix (3, 3) of ``w`` (3,): hat(w) @ x = w x x."""
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]),
        ca.horzcat(w[2], 0, -w[0]),
        ca.horzcat(-w[1], w[0], 0),
    )


def exp(w: ca.SX) -> ca.SX:
    """Exp map: axis-angle ``w`` (3,) in radians -> rotation matrix (3, 3), by Rodrigues' formula."""
    t2 = ca.dot(w, w)
    small = t2 < SERIES_BELOW
    safe = ca.if_else(small, 1.0, t2)  # the closed forms are evaluated (and differentiated) away from 0 only
    t = ca.sqrt(safe)
    a = ca.if_else(small, 1 - t2 / 6 + t2**2 / 120, ca.sin(t) / t)
    b = ca.if_else(small, 0.5 - t2 / 24 + t2**2 / 720, (1 - ca.cos(t)) / safe)
    K = hat(w)
    return ca.DM.eye(3) + a * K + b * (K @ K)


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
