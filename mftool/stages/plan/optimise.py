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
reused across solves; the warm start keeps the limits by construction, so IPOPT starts feasible in
everything but clearance: the time steps are chosen for it per interval, and only the intervals that would
break a limit at the demo's pace (and their neighbours, as far as the accelerations ask) are slowed, so the
function's own motion keeps the demo's speed where the limits allow. Obstacles enter as linear rows on
the face each tool point is beyond (:mod:`mftool.stages.plan.collision`), re-chosen in a few rounds until
every point clears.
"""

from __future__ import annotations

import time
from dataclasses import replace
from functools import lru_cache

import casadi as ca
import numpy as np

from mftool.geometry import se3, so3
from mftool.stages.plan import symbolic
from mftool.stages.plan.collision import ClearanceRows, clearance_rows
from mftool.stages.plan.feasibility import (
    binding_constraint,
    check_keyframes,
    check_reach,
    clearance_violation,
    infeasible_message,
)
from mftool.stages.plan.problem import OptimiserConfig, PlanInfeasible, ToolTrajectory, TrajectoryProblem
from mftool.stages.plan.reference import farthest_points, free_steps, grid, held_path, time_steps, warm_start

#: What a solve may leave of a constraint: limits as a share of their squared bound, clearance in metres.
TOLERANCE = 1e-6


#: Each relaxed retry slows the trajectory by this factor (a limit bound) or scales a clearance by its inverse.
RELAX_FACTOR = 1.5


#: The solver's parameters per step before its clearance rows, per clearance row, and of time scaling.
STEP_PARAMETERS, ROW_PARAMETERS, TIMING_PARAMETERS = 17, 11, 4


@lru_cache(maxsize=8)
def build_solver(n: int, first: int, rows: int, max_iter: int) -> ca.Function:
    """The IPOPT solver for N = ``n`` steps, the trajectory cost over steps ``first``..N-1, and ``rows``
    clearance rows per step (cached: built once).

    Decision variables, in order: per step [dp (3), delta (3)] (6 N), with E^t = Exp(delta^t) (as its unit
    quaternion, :func:`.symbolic.exp_quat`), R^t = E^t Rbar^t and p^t = pbar^t + dp^t; then per interval the
    held point's displacement v_i (3 (N-1)) and the sine vector s_i of the step rotation R^{i+1} (R^i)^T
    (3 (N-1)), lifted into variables by equality constraints so that each nonlinear term is differentiated
    once and couples at most two steps. Rotations enter as quaternion products: a step's sine vector and
    1 - cos theta, and the rotation cost's versine, are a few dozen operations each (no rotation matrices, no
    matrix Log). Every product with the reference is a parameter (see :func:`_parameters`): per step the
    position error at the reference pbar - p_H (3), the quaternion of Rbar R_H^T (4), the held point's offset
    o = Rbar c (3), pbar (3), the quaternion of the reference's step Rbar^{t+1} (Rbar^t)^T (4), the clearance
    rows (11 each: n, the point c turned by Rbar, c x n, n . c, and the row's value at the reference), then
    the time scaling of interval t (of length dt_t): 1 / dt_t, the inverse speed bound 1 / (m v dt_t)^2 and
    turn bound 1 / (1 - cos theta_max,t) (theta_max,t = m w dt_t, at most a quarter turn), and 1 / gap_t, the
    time between the midpoints of the intervals either side of sample t (the last step's interval entries are
    unused); then w_R, the smoothness weight and the inverse acceleration bounds 1 / (m a)^2 and
    1 / (m alpha)^2. Accelerations are the changes of the intervals' mean velocities v_t / dt_t over gap_t,
    as ``mftool sim check`` measures them, at rest before the first and after the last interval.
    Constraints g: the lifting equalities (6 (N-1)) = 0; speeds and turns (1 - cos theta of each step, exact
    at any angle) (2 (N-1)), accelerations and angular accelerations (2 N), all <= 1;
    clearance rows (N rows) >= 0."""
    timing = STEP_PARAMETERS + ROW_PARAMETERS * rows
    x = ca.SX.sym("x", 6, n)
    V = ca.SX.sym("v", 3, n - 1)
    S = ca.SX.sym("s", 3, n - 1)
    P = ca.SX.sym("P", timing + TIMING_PARAMETERS, n)
    G = ca.SX.sym("G", 4)
    w_rot, w_smooth, inv_a2, inv_al2 = G[0], G[1], G[2], G[3]
    inv_dt, inv_v2, inv_w2 = P[timing, : n - 1], P[timing + 1, : n - 1], P[timing + 2, : n - 1]
    inv_gap = P[timing + 3, :]
    dp, delta = x[0:3, :], x[3:6, :]
    cost, clear, quats, held = 0, [], [], []
    for t in range(n):
        q_t = symbolic.exp_quat(delta[:, t])  # E^t's unit quaternion (u, w)
        quats.append(q_t)
        held.append(P[10:13, t] + dp[:, t] + symbolic.quat_rotate(q_t, P[7:10, t]))
        if t >= first:
            q = symbolic.quat_mul(q_t, P[3:7, t])  # E^t Rbar^t R_H^T
            cost += ca.sumsqr(P[0:3, t] + dp[:, t]) + w_rot * symbolic.angle_squared(2 * ca.sumsqr(q[:3]))
        u, w = q_t[:3], q_t[3]
        u2 = ca.dot(u, u)
        for r in range(rows):
            o = STEP_PARAMETERS + ROW_PARAMETERS * r
            nr, cr, m, nc, at_ref = (
                P[o : o + 3, t],
                P[o + 3 : o + 6, t],
                P[o + 6 : o + 9, t],
                P[o + 9, t],
                P[o + 10, t],
            )
            # n . E c - n . c = 2 w u . (c x n) + 2 ((n . u)(u . c) - |u|^2 n . c)
            turned = 2 * (w * ca.dot(u, m) + ca.dot(nr, u) * ca.dot(u, cr) - u2 * nc)
            clear.append(at_ref + ca.dot(nr, dp[:, t]) + turned)
    lift, turn = [], []
    for i in range(n - 1):
        # The step rotation E^{i+1} Qbar_i (E^i)^T as a unit quaternion (v, w): its sine vector is 2 w v
        # and 1 - cos(theta) = 2 |v|^2.
        inverse = ca.vertcat(-quats[i][:3], quats[i][3])
        q = symbolic.quat_mul(symbolic.quat_mul(quats[i + 1], P[13:17, i]), inverse)
        lift += [V[:, i] - (held[i + 1] - held[i]), S[:, i] - 2 * q[3] * q[:3]]
        # 1 - cos(theta), exact at any angle: the sine vector (and W from it) cannot tell theta from
        # pi - theta, and a solver bounding W alone once turned 2.98 rad in one 1.18 s step.
        turn.append(2 * ca.sumsqr(q[:3]))
    W = ca.horzcat(*[symbolic.log_from_sine(S[:, i]) for i in range(n - 1)])
    zero = ca.SX.zeros(3, 1)
    scale = ca.repmat(inv_dt, 3, 1)
    Vr, Wr = V * scale, W * scale  # (3, N-1): the intervals' mean velocities
    dV = ca.horzcat(Vr, zero) - ca.horzcat(zero, Vr)  # (3, N): at rest before the first and after the last
    dW = ca.horzcat(Wr, zero) - ca.horzcat(zero, Wr)
    gap2 = (inv_gap**2).T
    acc, ang = ca.sum1(dV**2).T * gap2 * inv_a2, ca.sum1(dW**2).T * gap2 * inv_al2
    cost += w_smooth * (ca.sum1(acc) + ca.sum1(ang))
    g = ca.vertcat(
        *lift,
        ca.sum1(V**2).T * inv_v2.T,
        ca.vertcat(*turn) * inv_w2.T,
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
            # The adaptive barrier's golden-section search for the centring parameter: IPOPT's default of 8
            # steps costs a linear solve each and, on this problem, more iterations (30 vs 12 at N = 200).
            "quality_function_max_section_steps": 3,
            # Refine a linear solve's answer only when its residual asks for it (IPOPT still refines while
            # the residual ratio is above 1e-10): the default's one unconditional refinement per solve is a
            # third of MUMPS' back-solves (28 to 19 per solve at N = 100) and changed no iterate here.
            "min_refinement_steps": 0,
        },
    }
    return ca.nlpsol("mimicfunc_trajectory", "ipopt", nlp, opts)


def _parameters(
    T_bar: np.ndarray,
    T_ref: np.ndarray,
    clear: ClearanceRows,
    problem: TrajectoryProblem,
    config: OptimiserConfig,
    dt: np.ndarray,
) -> np.ndarray:
    """The solver's parameter vector, laid out as :func:`build_solver` reads it: the reference's products
    computed here once, so the solver's graph holds only what depends on the variables."""
    n, rows = len(T_bar), clear.d.shape[1]
    Rbar, pbar = T_bar[:, :3, :3], T_bar[:, :3, 3]
    offset = Rbar @ problem.control_point  # (N, 3) o^t
    step = np.concatenate([Rbar[1:] @ np.swapaxes(Rbar[:-1], -1, -2), np.eye(3)[None]])  # last: unused
    c = np.matmul(clear.c, np.swapaxes(Rbar, -1, -2))  # (N, rows, 3) the rows' points about the reference
    nc = np.sum(clear.n * c, axis=-1)
    at_ref = np.sum(clear.n * pbar[:, None], axis=-1) + nc - clear.d  # n . (p + R c) - d at the reference
    rows_p = np.concatenate([clear.n, c, np.cross(c, clear.n), nc[..., None], at_ref[..., None]], axis=-1)
    lim = config.limits
    m = lim.margin
    dt_step = np.append(dt, dt[-1])  # the last step has no interval: its entries are unused
    gap = 0.5 * (np.concatenate([dt[:1], dt]) + np.concatenate([dt, dt[-1:]]))  # at rest either end
    P = np.concatenate(
        [
            pbar - T_ref[:, :3, 3],
            so3.to_quat(Rbar @ np.swapaxes(T_ref[:, :3, :3], -1, -2)),
            offset,
            pbar,
            so3.to_quat(step),
            rows_p.reshape(n, rows * ROW_PARAMETERS),
            np.stack(
                [
                    1 / dt_step,
                    1 / (m * lim.speed_mps * dt_step) ** 2,
                    1 / (1 - np.cos(np.minimum(m * lim.angular_speed_rps * dt_step, np.pi / 2))),
                    1 / gap,
                ],
                axis=1,
            ),
        ],
        axis=1,
    )  # (N, width)
    G = [
        config.rotation_weight,
        config.smoothness_weight,
        1 / (m * lim.accel_mps2) ** 2,
        1 / (m * lim.angular_accel_rps2) ** 2,
    ]
    return np.concatenate([P.ravel(), np.asarray(G, dtype=float)])


def _poses(x: np.ndarray, T_bar: np.ndarray) -> np.ndarray:
    """The poses (N, 4, 4) the variables ``x`` (6 N,) give about the reference ``T_bar`` (N, 4, 4)."""
    X = x.reshape(-1, 6)
    return se3.make(so3.exp(X[:, 3:]) @ T_bar[:, :3, :3], T_bar[:, :3, 3] + X[:, :3])


def _bounds(n: int, fixed: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds: the keyframe steps ``fixed`` held at their reference, rotation increments within a
    quarter turn of it about each axis (|a_i| <= tan(pi / 4), well inside the chart), the lifted rates free."""
    lb, ub = np.full((n, 6), -np.inf), np.full((n, 6), np.inf)
    lb[:, 3:], ub[:, 3:] = -np.pi / 2, np.pi / 2
    lb[list(fixed)] = ub[list(fixed)] = 0.0
    free = np.full(6 * (n - 1), np.inf)
    return np.concatenate([lb.ravel(), -free]), np.concatenate([ub.ravel(), free])


def _initial(T_bar: np.ndarray, control_point: np.ndarray) -> np.ndarray:
    """The solver's starting point: the reference itself (dp = delta = 0) and its lifted rates."""
    held = held_path(T_bar, control_point)
    R = T_bar[:, :3, :3]
    q = so3.to_quat(R[1:] @ np.swapaxes(R[:-1], -1, -2))
    v = np.diff(held[:, :3, 3], axis=0)
    return np.concatenate([np.zeros(6 * len(T_bar)), v.ravel(), (2 * q[:, 3:] * q[:, :3]).ravel()])


def optimise(problem: TrajectoryProblem, config: OptimiserConfig | None = None) -> ToolTrajectory:
    """Solve the trajectory problem (``config`` default: :class:`OptimiserConfig`'s); with ``config.retries``
    > 0 an infeasible problem is retried relaxed. Raises :class:`PlanInfeasible` naming the binding
    constraint."""
    config = config or OptimiserConfig()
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
                problem = replace(problem, slowdown=problem.slowdown * RELAX_FACTOR)
                relaxations.append(f"time step x {RELAX_FACTOR:g} ({e})")
    raise AssertionError("unreachable")


def _optimise_once(problem: TrajectoryProblem, config: OptimiserConfig) -> ToolTrajectory:
    n, t_f = len(problem.T_ref), problem.t_f
    if not 0 < t_f < n:
        raise ValueError(f"t_f = {t_f}: expected 0 < t_f < N = {n}")
    points = farthest_points(problem.tool_points, config.max_points)
    check_keyframes(problem, points)
    T_bar = warm_start(problem, config.free_share)
    held = held_path(T_bar, problem.control_point)
    if problem.dt_s is None:
        dt = time_steps(held, problem.dt0_s, config.limits, config.headroom)
    else:
        dt = np.full(n - 1, problem.dt_s)
    dt = dt * problem.slowdown
    check_reach(problem, config, dt)
    free = np.ones(n, bool)
    free[[0, t_f]] = False
    solver = build_solver(n, free_steps(n, config.free_share), config.rows, config.max_iter)
    lbx, ubx = _bounds(n, (0, t_f))
    n_lift, n_g = 6 * (n - 1), 2 * (n - 1) + 2 * n
    lbg = np.concatenate([np.zeros(n_lift), np.full(n_g, -np.inf), np.zeros(n * config.rows)])
    ubg = np.concatenate([np.zeros(n_lift), np.ones(n_g), np.full(n * config.rows, np.inf)])
    clear, iterations, solve_s = None, 0, 0.0
    for round_ in range(1, config.rounds + 1):
        clear = clearance_rows(problem.boxes, T_bar, points, free, config.rows, config.screen_m, keep=clear)
        p = _parameters(T_bar, problem.T_ref, clear, problem, config, dt)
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
            raise PlanInfeasible(key, infeasible_message(key, where, stats["return_status"], config, dt))
        T = _poses(np.asarray(sol["x"]).ravel()[: 6 * n], T_bar)
        T[0], T[t_f] = problem.T_init, problem.T_func
        short, box, step = clearance_violation(T, points, problem.boxes, free)
        T_bar = T
        if short <= 1e-4:
            return ToolTrajectory(
                t_s=grid(dt),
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
