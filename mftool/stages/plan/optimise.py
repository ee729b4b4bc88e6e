"""The function frame trajectory optimiser (paper section 3.4 and appendix C), in CasADi, solved by IPOPT.

    min  sum_{t >= 0.3 N}  |q_func^t - p_func^t|^2 + w_R |Log(R_R^t (R_H^t)^T)|^2   (+ a small smoothness term)
    s.t. Pi_R^0 = Pi_init,  Pi_R^{t_f} = Pi_func,
         velocity and acceleration of the held point within the robot's limits, at rest before and after,
         every tool point at least its clearance from every obstacle box (outside the box's exempt steps).

The held point is the end effector's origin, fixed in the tool's function frame (``control_point``): the
limits bind what the robot moves, measured as ``mftool sim check`` measures them (:func:`mftool.robot.ee_rates`
on a fixed time grid). Rotations stay on SO(3): pose t is R^t = Exp(delta^t) Rbar^t, p^t = pbar^t + dp^t
about a reference (Rbar, pbar) that satisfies both keyframes exactly (the warm start), so the keyframe poses
are fixed variables (delta = dp = 0), exact to the bit.

Structure the solver exploits: each constraint touches at most three consecutive poses (a banded, sparse
KKT system); the NLP is one SX graph (``expand``) with every datum a parameter, built once per (N, rows) and
reused across solves; the warm start keeps the limits by construction (the time step is chosen for it), so
IPOPT starts feasible in everything but clearance. Obstacles enter as linear rows on the face each tool point
is beyond (:mod:`mftool.stages.plan.collision`), re-chosen in a few rounds until every point clears.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import lru_cache

import casadi as ca
import numpy as np

from mftool import robot
from mftool.errors import MftoolError
from mftool.geometry import se3, so3
from mftool.stages.plan import symbolic
from mftool.stages.plan.collision import Box, ClearanceRows, clearance_rows, tool_points_at

#: What a solve may leave of a constraint: limits as a share of their squared bound, clearance in metres.
TOLERANCE = 1e-6
#: Each relaxed retry slows the trajectory by this factor (a limit bound) or scales a clearance by its inverse.
RELAX_FACTOR = 1.5


class PlanInfeasible(MftoolError):
    """The trajectory problem has no solution; ``constraint`` names the one that binds."""

    def __init__(self, constraint: str, message: str) -> None:
        super().__init__(message)
        self.constraint = constraint


@dataclass(frozen=True)
class Limits:
    """The Cartesian limits of the held point (defaults: the Franka Panda's, :mod:`mftool.robot`) and the
    share ``margin`` of each that a plan may use."""

    speed_mps: float = robot.MAX_SPEED_MPS
    angular_speed_rps: float = robot.MAX_ANGULAR_SPEED_RPS
    accel_mps2: float = robot.MAX_ACCEL_MPS2
    angular_accel_rps2: float = robot.MAX_ANGULAR_ACCEL_RPS2
    margin: float = 0.95


@dataclass(frozen=True)
class TrajectoryProblem:
    """One problem: the reference ``T_ref`` (N, 4, 4), the (warped) demo's function frames Pi_H^t, whose
    origins are p_func^t; the keyframes ``T_init`` = Pi_init and ``T_func`` = Pi_func (4, 4) at step ``t_f``;
    the demo's time step ``dt0_s``, or a fixed ``dt_s``; the held point ``control_point`` (3,) and the tool's
    points ``tool_points`` (P, 3), both in the tool's function frame; and the obstacle ``boxes``."""

    T_ref: np.ndarray
    T_init: np.ndarray
    T_func: np.ndarray
    t_f: int
    dt0_s: float
    control_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tool_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    boxes: tuple[Box, ...] = ()
    dt_s: float | None = None


@dataclass(frozen=True)
class OptimiserConfig:
    """How the trajectory is optimised.

    ``free_share``: the first share of the steps carries no trajectory cost (appendix C); ``rotation_weight``
    w_R (m^2 per rad^2); ``smoothness_weight``: weight of the held point's accelerations as shares of their
    limits, squared; ``rows``: clearance rows per step; ``max_points``: tool points checked (farthest-point
    subsample); ``screen_m``: pairs farther than this from their inflated box get no row; ``rounds``: most
    solves to reach full clearance; ``headroom``: without a fixed ``dt_s`` the time step is chosen so that the
    warm start moves at most 1 / headroom of each (margin) velocity limit and 1 / headroom^2 of each
    acceleration limit, strictly inside them, which the interior-point solver needs to start well; ``retries``: relaxed retries of an infeasible problem (0: none, the
    default): each slows the trajectory by RELAX_FACTOR when a limit binds, or divides the binding box's
    clearance by it; ``max_iter``: IPOPT's iteration budget."""

    limits: Limits = Limits()
    free_share: float = 0.3
    rotation_weight: float = 1.0
    smoothness_weight: float = 1e-2
    headroom: float = 1.2
    rows: int = 8
    max_points: int = 48
    screen_m: float = 0.08
    rounds: int = 4
    retries: int = 0
    max_iter: int = 300


@dataclass(frozen=True)
class ToolTrajectory:
    """The optimised Pi_R^t: times ``t_s`` (N,) s and poses ``T`` (N, 4, 4); the objective ``cost``; IPOPT
    ``iterations`` and wall time ``solve_s`` summed over ``rounds`` solves; the time step ``dt_s``; and the
    ``relaxations`` a relaxed retry applied (empty when none)."""

    t_s: np.ndarray
    T: np.ndarray
    cost: float
    iterations: int
    solve_s: float
    rounds: int
    dt_s: float
    relaxations: tuple[str, ...] = ()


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


@lru_cache(maxsize=8)
def build_solver(n: int, rows: int, max_iter: int) -> ca.Function:
    """The IPOPT solver for N = ``n`` steps and ``rows`` clearance rows per step (cached: built once).

    Decision variables, in order: per step [dp (3), delta (3)] (6 N), then per interval the held point's
    displacement v_i (3 (N-1)) and the step rotation w_i = Log(R^{i+1} (R^i)^T) (3 (N-1)), lifted into
    variables by equality constraints so that each nonlinear term is differentiated once and couples at most
    two steps. Parameters (see :func:`_parameters`): per step the reference pose (pbar, Rbar), the tracked
    pose (p_H, R_H), the cost weight and the clearance rows; then the held point, w_R, the smoothness weight
    and the four inverse squared bounds. Constraints g: the lifting equalities (6 (N-1)) = 0; speeds and turn
    rates (2 (N-1)), accelerations and angular accelerations (2 N), all <= 1; clearance rows (N rows) >= 0."""
    step_w = 3 + 9 + 3 + 9 + 1 + rows * 7
    x = ca.SX.sym("x", 6, n)
    V = ca.SX.sym("v", 3, n - 1)
    S = ca.SX.sym("s", 3, n - 1)
    P = ca.SX.sym("P", step_w, n)
    G = ca.SX.sym("G", 3 + 2 + 4)
    c, w_rot, w_smooth = G[0:3], G[3], G[4]
    inv_v2, inv_w2, inv_a2, inv_al2 = G[5], G[6], G[7], G[8]
    held, Rs, cost, clear = [], [], 0, []
    for t in range(n):
        pbar, Rbar = P[0:3, t], ca.reshape(P[3:12, t], 3, 3)
        pH, RH = P[12:15, t], ca.reshape(P[15:24, t], 3, 3)
        R = symbolic.exp(x[3:6, t]) @ Rbar
        p = pbar + x[0:3, t]
        cost += P[24, t] * (ca.sumsqr(p - pH) + w_rot * ca.sumsqr(symbolic.log(R @ RH.T)))
        held.append(p + R @ c)
        Rs.append(R)
        for r in range(rows):
            o = 25 + 7 * r
            clear.append(ca.dot(P[o + 3 : o + 6, t], p + R @ P[o : o + 3, t]) - P[o + 6, t])
    lift = []
    for i in range(n - 1):
        lift += [V[:, i] - (held[i + 1] - held[i]), S[:, i] - symbolic.sine_vector(Rs[i + 1] @ Rs[i].T)]
    W = ca.horzcat(*[symbolic.log_from_sine(S[:, i]) for i in range(n - 1)])
    zero = ca.SX.zeros(3, 1)
    dV = ca.horzcat(V, zero) - ca.horzcat(zero, V)  # (3, N): at rest before the first and after the last
    dW = ca.horzcat(W, zero) - ca.horzcat(zero, W)
    acc, ang = ca.sum1(dV**2).T * inv_a2, ca.sum1(dW**2).T * inv_al2
    cost += w_smooth * (ca.sum1(acc) + ca.sum1(ang))
    g = ca.vertcat(
        *lift,
        ca.sum1(V**2).T * inv_v2,
        ca.sum1(W**2).T * inv_w2,
        acc,
        ang,
        *clear,
    )
    nlp = {"x": ca.vertcat(ca.vec(x), ca.vec(V), ca.vec(S)), "p": ca.vertcat(ca.vec(P), G), "f": cost, "g": g}
    opts = {
        "expand": True,
        "print_time": False,
        "ipopt": {
            "print_level": 0,
            "sb": "yes",
            "max_iter": max_iter,
            "tol": 1e-6,
            "constr_viol_tol": TOLERANCE,
            "bound_relax_factor": 0.0,  # fixed keyframes and bounds exactly as given
            "mu_strategy": "adaptive",
        },
    }
    return ca.nlpsol("mimicfunc_trajectory", "ipopt", nlp, opts)


def _parameters(
    T_bar: np.ndarray,
    T_ref: np.ndarray,
    weights: np.ndarray,
    clear: ClearanceRows,
    problem: TrajectoryProblem,
    config: OptimiserConfig,
    dt: float,
) -> np.ndarray:
    """The solver's parameter vector, laid out as :func:`build_solver` reads it."""
    n, rows = len(T_bar), clear.d.shape[1]
    per = [
        T_bar[:, :3, 3],
        T_bar[:, :3, :3].transpose(0, 2, 1).reshape(n, 9),  # column-major, as casadi reshapes
        T_ref[:, :3, 3],
        T_ref[:, :3, :3].transpose(0, 2, 1).reshape(n, 9),
        weights[:, None],
        np.concatenate([clear.c, clear.n, clear.d[..., None]], axis=-1).reshape(n, rows * 7),
    ]
    P = np.concatenate(per, axis=1).T  # (step_w, n)
    lim = config.limits
    m = lim.margin
    G = [
        *problem.control_point,
        config.rotation_weight,
        config.smoothness_weight,
        1 / (m * lim.speed_mps * dt) ** 2,
        1 / (m * lim.angular_speed_rps * dt) ** 2,
        1 / (m * lim.accel_mps2 * dt**2) ** 2,
        1 / (m * lim.angular_accel_rps2 * dt**2) ** 2,
    ]
    return np.concatenate([P.reshape(-1, order="F"), np.asarray(G, dtype=float)])


def _poses(x: np.ndarray, T_bar: np.ndarray) -> np.ndarray:
    """The poses (N, 4, 4) the variables ``x`` (6 N,) give about the reference ``T_bar`` (N, 4, 4)."""
    X = x.reshape(-1, 6)
    return se3.make(so3.exp(X[:, 3:]) @ T_bar[:, :3, :3], T_bar[:, :3, 3] + X[:, :3])


def _bounds(n: int, fixed: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds: the keyframe steps ``fixed`` held at their reference, rotation increments within a
    quarter turn of it (well inside the chart's injective ball), the lifted rates free."""
    lb, ub = np.full((n, 6), -np.inf), np.full((n, 6), np.inf)
    lb[:, 3:], ub[:, 3:] = -np.pi / 2, np.pi / 2
    lb[list(fixed)] = ub[list(fixed)] = 0.0
    free = np.full(6 * (n - 1), np.inf)
    return np.concatenate([lb.ravel(), -free]), np.concatenate([ub.ravel(), free])


def _initial(T_bar: np.ndarray, control_point: np.ndarray) -> np.ndarray:
    """The solver's starting point: the reference itself (dp = delta = 0) and its lifted rates."""
    held = held_path(T_bar, control_point)
    R = T_bar[:, :3, :3]
    v = np.diff(held[:, :3, 3], axis=0)
    M = R[1:] @ np.swapaxes(R[:-1], -1, -2)
    s = 0.5 * np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]], axis=-1)
    return np.concatenate([np.zeros(6 * len(T_bar)), v.ravel(), s.ravel()])


def _limit_names(lim: Limits) -> list[tuple[str, str, float]]:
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
    for (key, _, _), size in zip(_limit_names(Limits()), sizes, strict=True):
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


def _clearance_violation(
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


def _check_keyframes(problem: TrajectoryProblem, points: np.ndarray) -> None:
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


def reach(steps: int, dt: float, speed: float, accel: float) -> float:
    """How far a point at rest can move in ``steps`` steps of ``dt`` with at most ``speed`` and ``accel``
    (the same bound holds for angles with the angular limits)."""
    i = np.arange(1, steps + 1)
    return float(np.minimum(i * accel * dt**2, speed * dt).sum())


def _check_reach(problem: TrajectoryProblem, config: OptimiserConfig, dt: float) -> None:
    """The keyframes too far apart for the limits in t_f steps make the problem infeasible before any solve."""
    lim, m, k = config.limits, config.limits.margin, problem.t_f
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
        if gap > reach(k, dt, m * v, m * a):
            key = v_key if gap > k * m * v * dt else a_key
            what = {name: text for name, text, _ in _limit_names(lim)}[key]
            raise PlanInfeasible(
                key,
                f"infeasible trajectory: {what} binds: Pi_init to Pi_func is {gap:.3f} {unit} for the held point"
                f" in {k} steps of {dt * 1000:.1f} ms, more than it reaches from rest"
                f" ({reach(k, dt, m * v, m * a):.3f} {unit}); pass retries to relax it",
            )


def optimise(problem: TrajectoryProblem, config: OptimiserConfig = OptimiserConfig()) -> ToolTrajectory:
    """Solve the trajectory problem; with ``config.retries`` > 0 an infeasible problem is retried relaxed (see
    :class:`OptimiserConfig`). Raises :class:`PlanInfeasible` naming the binding constraint."""
    relaxations: list[str] = []
    for attempt in range(config.retries + 1):
        try:
            result = _optimise_once(problem, config)
            return replace(result, relaxations=tuple(relaxations))
        except PlanInfeasible as e:
            if attempt == config.retries:
                raise
            if e.constraint.startswith("clearance:"):
                name = e.constraint.split(":", 1)[1]
                boxes = tuple(
                    replace(b, clearance_m=b.clearance_m / RELAX_FACTOR) if b.name == name else b
                    for b in problem.boxes
                )
                problem = replace(problem, boxes=boxes)
                relaxations.append(f"clearance to {name} / {RELAX_FACTOR:g} ({e})")
            else:
                dt = problem.dt_s if problem.dt_s is not None else problem.dt0_s
                problem = replace(problem, dt_s=dt * RELAX_FACTOR)
                relaxations.append(f"time step x {RELAX_FACTOR:g} ({e})")
    raise AssertionError("unreachable")


def _optimise_once(problem: TrajectoryProblem, config: OptimiserConfig) -> ToolTrajectory:
    n, t_f = len(problem.T_ref), problem.t_f
    if not 0 < t_f < n:
        raise ValueError(f"t_f = {t_f}: expected 0 < t_f < N = {n}")
    points = farthest_points(problem.tool_points, config.max_points)
    _check_keyframes(problem, points)
    T_bar = warm_start(problem, config.free_share)
    held = held_path(T_bar, problem.control_point)
    dt = problem.dt_s
    if dt is None:
        dt = problem.dt0_s * max(1.0, slowest_ratio(held, problem.dt0_s, config.limits) * config.headroom)
    _check_reach(problem, config, dt)
    weights = np.zeros(n)
    weights[free_steps(n, config.free_share) :] = 1.0
    free = np.ones(n, bool)
    free[[0, t_f]] = False
    solver = build_solver(n, config.rows, config.max_iter)
    lbx, ubx = _bounds(n, (0, t_f))
    n_lift, n_g = 6 * (n - 1), 2 * (n - 1) + 2 * n
    lbg = np.concatenate([np.zeros(n_lift), np.full(n_g, -np.inf), np.zeros(n * config.rows)])
    ubg = np.concatenate([np.zeros(n_lift), np.ones(n_g), np.full(n * config.rows, np.inf)])
    clear, iterations, solve_s = None, 0, 0.0
    for round_ in range(1, config.rounds + 1):
        clear = clearance_rows(problem.boxes, T_bar, points, free, config.rows, config.screen_m, keep=clear)
        p = _parameters(T_bar, problem.T_ref, weights, clear, problem, config, dt)
        # Unused rows get no bounds at all, so IPOPT drops them from the KKT system.
        lbg[n_lift + n_g :] = np.where(clear.box.ravel() >= 0, 0.0, -np.inf)
        t0 = time.perf_counter()
        sol = solver(x0=_initial(T_bar, problem.control_point), p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        solve_s += time.perf_counter() - t0
        stats = solver.stats()
        iterations += int(stats["iter_count"])
        g = np.asarray(sol["g"]).ravel()[n_lift:]
        if not stats["success"]:
            key, where = binding_constraint(g, n, config.rows, clear, problem.boxes)
            raise PlanInfeasible(key, _infeasible_message(key, where, stats["return_status"], config, dt))
        T = _poses(np.asarray(sol["x"]).ravel()[: 6 * n], T_bar)
        T[0], T[t_f] = problem.T_init, problem.T_func
        short, box, step = _clearance_violation(T, points, problem.boxes, free)
        T_bar = T
        if short <= 1e-4:
            return ToolTrajectory(
                t_s=dt * np.arange(n),
                T=T,
                cost=float(sol["f"]),
                iterations=iterations,
                solve_s=solve_s,
                rounds=round_,
                dt_s=dt,
            )
    raise PlanInfeasible(
        f"clearance:{box}",
        f"infeasible trajectory: after {config.rounds} rounds the tool still comes {short * 1000:.1f} mm inside"
        f" its clearance from obstacle {box!r} at step {step}",
    )


def _infeasible_message(key: str, where: str, status: str, config: OptimiserConfig, dt: float) -> str:
    names = {k: what for k, what, _ in _limit_names(config.limits)}
    what = names.get(key, f"the clearance from obstacle {key.split(':', 1)[-1]!r}")
    return (
        f"infeasible trajectory ({status}): {what} binds at {where}, with a time step of {dt * 1000:.1f} ms"
        f" (at {config.limits.margin:.0%} of each limit); pass retries to relax it"
    )
