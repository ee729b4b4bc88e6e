"""The optimiser's reference: the warm start through both keyframes, the held point's path, and the time
steps, one per interval, that keep the robot's limits (appendix C's early-cost relaxation and velocity
constraint)."""

from __future__ import annotations

import numpy as np

from mftool import robot
from mftool.geometry import se3, so3
from mftool.stages.plan.problem import Limits, TrajectoryProblem


def farthest_points(points: np.ndarray, k: int) -> np.ndarray:
    """At most ``k`` of ``points`` (P, 3), by farthest-point sampling from the one nearest their centroid."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(points) <= k:
        return points
    chosen = [int(np.argmin(np.linalg.norm(points - points.mean(axis=0), axis=1)))]
    d = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(k - 1):
        chosen.append(int(np.argmax(d)))
        d = np.minimum(d, np.linalg.norm(points - points[chosen[-1]], axis=1))
    return points[chosen]


def _blend(T_a: np.ndarray, T_b: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The poses (K, 4, 4) the shares ``s`` (K,) of the way from ``T_a`` (4, 4) to each of ``T_b``
    (K, 4, 4): along the geodesic in rotation, straight in position."""
    R = T_a[:3, :3] @ so3.exp(s[:, None] * so3.log(T_a[:3, :3].T @ T_b[:, :3, :3]))
    return se3.make(R, (1 - s[:, None]) * T_a[:3, 3] + s[:, None] * T_b[:, :3, 3])


def free_steps(n: int, share: float) -> int:
    """How many of ``n`` steps, from the first, carry no trajectory cost."""
    return int(np.ceil(share * n))


def warm_start(problem: TrajectoryProblem, free_share: float) -> np.ndarray:
    """A trajectory (N, 4, 4) through both keyframes: the reference moved rigidly onto Pi_func at t_f, into
    which the tool blends from Pi_init over the cost-free steps (a minimum-jerk share along the geodesic)."""
    T_ref, t_f = problem.T_ref, problem.t_f
    moved = problem.T_func @ se3.inverse(T_ref[t_f]) @ T_ref
    k = max(1, min(free_steps(len(T_ref), free_share), t_f))
    out = moved.copy()
    tau = np.arange(k) / k
    out[:k] = _blend(problem.T_init, moved[:k], 10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    out[0], out[t_f] = problem.T_init, problem.T_func
    return out


def held_path(T: np.ndarray, control_point: np.ndarray) -> np.ndarray:
    """The poses (N, 4, 4) of the frame at ``control_point`` (3,) in the function frames ``T`` (N, 4, 4)."""
    return T @ se3.make(np.eye(3), control_point)


def grid(dt_s: np.ndarray) -> np.ndarray:
    """The sample times (N,) s, from 0, of the intervals ``dt_s`` (N-1,) s."""
    return np.concatenate([[0.0], np.cumsum(dt_s)])


def rates_at_rest(T_held: np.ndarray, dt_s: np.ndarray) -> robot.EeRates:
    """The held point's rates on the intervals ``dt_s`` (N-1,) s, with one still interval as long as its
    neighbour before the first sample and after the last, as ``mftool sim check``'s limits gate pads them:
    ``speed_mps`` and ``turn_rps`` (N+1,) hold the still interval first and last, ``accel_mps2`` and
    ``angular_accel_rps2`` (N,) are stamped at every sample of ``T_held`` (N, 4, 4)."""
    dt_s = np.asarray(dt_s, dtype=float)
    t = np.concatenate([[-dt_s[0]], grid(dt_s), [dt_s.sum() + dt_s[-1]]])
    return robot.ee_rates(t, np.concatenate([T_held[:1], T_held, T_held[-1:]]))


#: Most passes of :func:`time_steps`' per-interval slowing before it slows the whole grid instead.
TIME_STEP_PASSES = 100


def time_steps(T_held: np.ndarray, dt0_s: float, limits: Limits, headroom: float = 1.0) -> np.ndarray:
    """Per-interval time steps (N-1,) s for the path ``T_held`` (N, 4, 4): each the demo's ``dt0_s``, but
    those intervals that would break the limits slowed, until the path keeps at most 1 / ``headroom`` of
    each (``margin``) velocity limit and 1 / headroom^2 of each acceleration limit, measured as the limits
    gate measures them (:func:`rates_at_rest`).

    An interval's speed or turn rate falls as 1 / k when it is slowed k times; an acceleration, at a sample
    between two intervals, falls as 1 / k^2 when both are: each pass slows every interval by the most its
    own velocities and its two samples' accelerations ask. Slowing one interval changes its neighbours'
    accelerations, so passes repeat until none is over; after TIME_STEP_PASSES the whole grid is slowed
    by its worst ratio (the rates scale exactly so then)."""
    m = limits.margin
    v_max = (m * limits.speed_mps / headroom, m * limits.angular_speed_rps / headroom)
    a_max = (m * limits.accel_mps2 / headroom**2, m * limits.angular_accel_rps2 / headroom**2)
    dt = np.full(len(T_held) - 1, float(dt0_s))
    for _ in range(TIME_STEP_PASSES):
        r = rates_at_rest(T_held, dt)
        over_v = np.maximum(r.speed_mps / v_max[0], r.turn_rps / v_max[1])[1:-1]
        over_a = np.sqrt(np.maximum(r.accel_mps2 / a_max[0], r.angular_accel_rps2 / a_max[1]))
        k = np.maximum.reduce([np.ones_like(dt), over_v, over_a[:-1], over_a[1:]])
        if k.max() <= 1.0 + 1e-9:
            return dt
        dt = dt * k
    r = rates_at_rest(T_held, dt)
    worst = max(
        (r.speed_mps / v_max[0]).max(),
        (r.turn_rps / v_max[1]).max(),
        np.sqrt((r.accel_mps2 / a_max[0]).max()),
        np.sqrt((r.angular_accel_rps2 / a_max[1]).max()),
    )
    return dt * max(1.0, float(worst))
