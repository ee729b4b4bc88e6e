"""The optimiser's reference: the warm start through both keyframes, the held point's path, and the time
step that keeps the robot's limits (appendix C's early-cost relaxation and velocity constraint)."""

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


def _blend(T_a: np.ndarray, T_b: np.ndarray, s: float) -> np.ndarray:
    R = T_a[:3, :3] @ so3.exp(s * so3.log(T_a[:3, :3].T @ T_b[:3, :3]))
    return se3.make(R, (1 - s) * T_a[:3, 3] + s * T_b[:3, 3])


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
    for t in range(k):
        tau = t / k
        out[t] = _blend(problem.T_init, moved[t], 10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    out[0], out[t_f] = problem.T_init, problem.T_func
    return out


def held_path(T: np.ndarray, control_point: np.ndarray) -> np.ndarray:
    """The poses (N, 4, 4) of the frame at ``control_point`` (3,) in the function frames ``T`` (N, 4, 4)."""
    return T @ se3.make(np.eye(3), control_point)


def _rates_at_rest(T_held: np.ndarray, dt: float) -> robot.EeRates:
    """The held point's rates on the grid ``dt``, one still interval padded at each end (as the gates do)."""
    T = np.concatenate([T_held[:1], T_held, T_held[-1:]])
    return robot.ee_rates(dt * np.arange(len(T)), T)


def slowest_ratio(T_held: np.ndarray, dt: float, limits: Limits) -> float:
    """How many times slower the path ``T_held`` (N, 4, 4) on the grid ``dt`` must run to keep ``margin``
    times the limits (velocities scale with 1 / k, accelerations with 1 / k^2)."""
    r = _rates_at_rest(T_held, dt)
    m = limits.margin
    return float(
        max(
            r.speed_mps.max() / (m * limits.speed_mps),
            r.turn_rps.max() / (m * limits.angular_speed_rps),
            np.sqrt(r.accel_mps2.max() / (m * limits.accel_mps2)),
            np.sqrt(r.angular_accel_rps2.max() / (m * limits.angular_accel_rps2)),
        )
    )
