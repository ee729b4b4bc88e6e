"""Which constraint makes a trajectory problem infeasible: checks before any solve (a keyframe inside an
obstacle, keyframes too far apart for the limits) and the binding constraint of a failed solve."""

from __future__ import annotations

import numpy as np

from mftool.geometry import so3
from mftool.stages.plan.collision import Box, ClearanceRows, tool_points_at
from mftool.stages.plan.problem import Limits, OptimiserConfig, PlanInfeasible, TrajectoryProblem
from mftool.stages.plan.reference import held_path


def limit_names(lim: Limits) -> list[tuple[str, str, float]]:
    return [
        ("speed", f"the speed limit ({lim.speed_mps:g} m/s)", lim.speed_mps),
        ("turn rate", f"the turn-rate limit ({lim.angular_speed_rps:g} rad/s)", lim.angular_speed_rps),
        ("acceleration", f"the acceleration limit ({lim.accel_mps2:g} m/s^2)", lim.accel_mps2),
        (
            "angular acceleration",
            f"the angular-acceleration limit ({lim.angular_accel_rps2:g} rad/s^2)",
            lim.angular_accel_rps2,
        ),
    ]


def binding_constraint(
    g: np.ndarray, n: int, rows: int, clear: ClearanceRows, boxes: tuple[Box, ...]
) -> tuple[str, str]:
    """The constraint most violated by the constraint values ``g`` (as :func:`build_solver` lays them out):
    its key ("speed", "turn rate", "acceleration", "angular acceleration" or "clearance:BOX") and where."""
    sizes = [n - 1, n - 1, n, n]
    groups, start = [], 0
    for (key, _, _), size in zip(limit_names(Limits()), sizes, strict=True):
        part = g[start : start + size]
        i = int(np.argmax(part))
        groups.append((float(np.sqrt(max(part[i], 0.0))) - 1.0, key, i))
        start += size
    cl = g[start:].reshape(n, rows)
    cl = np.where(clear.box >= 0, cl, np.inf)
    if np.isfinite(cl).any():
        t, r = np.unravel_index(int(np.argmin(cl)), cl.shape)
        groups.append(
            (
                -float(cl[t, r]) / max(boxes[clear.box[t, r]].clearance_m, 1e-3),
                f"clearance:{boxes[clear.box[t, r]].name}",
                int(t),
            )
        )
    worst = max(groups)
    return worst[1], f"step {worst[2]}"


def clearance_violation(
    T: np.ndarray, points: np.ndarray, boxes: tuple[Box, ...], free: np.ndarray
) -> tuple[float, str, int]:
    """The deepest clearance shortfall (m; <= 0 when every point clears), its box and step."""
    worst = (0.0, "", -1)
    if not len(points):
        return worst
    x = tool_points_at(T, points)
    steps = np.arange(len(T))
    for box in boxes:
        on = free & box.active(steps)
        if not on.any():
            continue
        short = box.clearance_m - box.distance(x[on]).min(axis=1)
        i = int(np.argmax(short))
        if short[i] > worst[0]:
            worst = (float(short[i]), box.name, int(steps[on][i]))
    return worst


def check_keyframes(problem: TrajectoryProblem, points: np.ndarray) -> None:
    """A keyframe inside an obstacle's clearance makes the problem infeasible before any solve."""
    for name, t, T in (("Pi_init", 0, problem.T_init), ("Pi_func", problem.t_f, problem.T_func)):
        for box in problem.boxes:
            if not len(points) or not box.active(np.array([t]))[0]:
                continue
            d = float(box.distance(tool_points_at(T[None], points)[0]).min())
            if d < box.clearance_m - 1e-9:
                raise PlanInfeasible(
                    f"clearance:{box.name}",
                    f"infeasible trajectory: the keyframe {name} (step {t}) puts the tool {d * 1000:.1f} mm from"
                    f" obstacle {box.name!r}, inside its {box.clearance_m * 1000:g} mm clearance",
                )


def reach(dt: np.ndarray, speed: float, accel: float) -> float:
    """How far a point at rest can move over the intervals ``dt`` (K,) s with at most ``speed`` and
    ``accel``, accelerations measured between intervals' midpoints as the limits gate does (the same bound
    holds for angles with the angular limits)."""
    gap = 0.5 * (np.concatenate([dt[:1], dt[:-1]]) + dt)  # at rest in an interval as long as the first
    v, far = 0.0, 0.0
    for step, g in zip(dt, gap, strict=True):
        v = min(v + accel * g, speed)
        far += v * step
    return far


def check_reach(problem: TrajectoryProblem, config: OptimiserConfig, dt: np.ndarray) -> None:
    """The keyframes too far apart for the limits in t_f steps make the problem infeasible before any solve."""
    lim, m, k = config.limits, config.limits.margin, problem.t_f
    dt = dt[:k]
    H0, Hf = held_path(np.stack([problem.T_init, problem.T_func]), problem.control_point)
    gaps = (
        (
            "speed",
            "acceleration",
            float(np.linalg.norm(Hf[:3, 3] - H0[:3, 3])),
            lim.speed_mps,
            lim.accel_mps2,
            "m",
        ),
        (
            "turn rate",
            "angular acceleration",
            float(so3.angle(Hf[:3, :3], H0[:3, :3])),
            lim.angular_speed_rps,
            lim.angular_accel_rps2,
            "rad",
        ),
    )
    for v_key, a_key, gap, v, a, unit in gaps:
        if gap > reach(dt, m * v, m * a):
            key = v_key if gap > m * v * dt.sum() else a_key
            what = {name: text for name, text, _ in limit_names(lim)}[key]
            raise PlanInfeasible(
                key,
                f"infeasible trajectory: {what} binds: Pi_init to Pi_func is {gap:.3f} {unit} for the held point"
                f" in {k} steps ({steps_ms(dt)}), more than it reaches from rest"
                f" ({reach(dt, m * v, m * a):.3f} {unit}); pass retries to relax it",
            )


def steps_ms(dt: np.ndarray) -> str:
    """The time steps ``dt`` (K,) s in words: "of 66.7 ms" or "of 66.7-140.2 ms"."""
    lo, hi = float(dt.min()) * 1000, float(dt.max()) * 1000
    return f"of {lo:.1f} ms" if hi - lo < 0.05 else f"of {lo:.1f}-{hi:.1f} ms"


def infeasible_message(key: str, where: str, status: str, config: OptimiserConfig, dt: np.ndarray) -> str:
    names = {k: what for k, what, _ in limit_names(config.limits)}
    what = names.get(key, f"the clearance from obstacle {key.split(':', 1)[-1]!r}")
    return (
        f"infeasible trajectory ({status}): {what} binds at {where}, with time steps {steps_ms(dt)}"
        f" (at {config.limits.margin:.0%} of each limit); pass retries to relax it"
    )
