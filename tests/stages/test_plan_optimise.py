"""The trajectory optimiser of the plan stage: SO(3) in CasADi, keyframes, limits, clearance, infeasibility."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from mftool import robot
from mftool.geometry import se3, so3
from mftool.stages.plan import (
    Box,
    Limits,
    OptimiserConfig,
    PlanInfeasible,
    TrajectoryProblem,
    optimise,
    symbolic,
)
from mftool.stages.plan.collision import clearance_rows, tool_points_at
from mftool.stages.plan.reference import farthest_points, held_path

N = 40


def _problem(n: int = N, *, boxes: tuple[Box, ...] = (), dt_s: float | None = None) -> TrajectoryProblem:
    """A pour-like demo: the function point moves 30 cm over and 15 cm up, then tilts 100 degrees."""
    s = np.linspace(0, 1, n)
    ramp = np.clip(s / 0.7, 0, 1)
    ramp = 10 * ramp**3 - 15 * ramp**4 + 6 * ramp**5
    p = np.stack([0.35 - 0.3 * ramp, 0.1 * np.sin(np.pi * ramp), 0.05 + 0.15 * ramp], axis=1)
    tilt = np.clip((s - 0.7) / 0.2, 0, 1) * np.radians(100)
    T_ref = se3.make(so3.exp(np.stack([tilt, 0 * tilt, 0.3 * ramp], axis=1)), p)
    t_f = int(0.9 * (n - 1))
    rng = np.random.default_rng(0)
    return TrajectoryProblem(
        T_ref=T_ref,
        T_init=se3.make(so3.exp([0, 0, 0.5]), [0.4, -0.15, 0.05]),
        T_func=T_ref[t_f] @ se3.make(so3.exp([0.05, 0, 0]), [0.01, 0.0, 0.01]),
        t_f=t_f,
        dt0_s=1 / 15,
        control_point=np.array([0.0, 0.02, -0.12]),
        tool_points=rng.normal(size=(200, 3)) * [0.02, 0.02, 0.05] + [0, 0, -0.06],
        boxes=boxes,
        dt_s=dt_s,
    )


BOWL = Box("bowl", np.eye(4), np.array([0.08, 0.08, 0.05]), clearance_m=0.01)


def _rates(problem: TrajectoryProblem, result) -> robot.EeRates:
    """The held point's rates as `mftool sim check` measures them (at rest before and after, for as long as
    the first and last intervals)."""
    H = held_path(result.T, problem.control_point)
    T = np.concatenate([H[:1], H, H[-1:]])
    t = np.concatenate([[-result.dt_s[0]], result.t_s, [result.t_s[-1] + result.dt_s[-1]]])
    return robot.ee_rates(t, T)


def test_symbolic_quaternions_match_numpy():
    """The optimiser's rotations: Exp as a unit quaternion turns a vector as so3.exp does, quaternion products
    compose as rotation matrices do, and theta^2 from the versine is |Log|^2 at every angle short of the half
    turn."""
    w, v, p, q = ca.SX.sym("w", 3), ca.SX.sym("v", 3), ca.SX.sym("p", 4), ca.SX.sym("q", 4)
    exp_quat = ca.Function("exp_quat", [w], [symbolic.exp_quat(w)])
    rotate = ca.Function("rotate", [w, v], [symbolic.quat_rotate(symbolic.exp_quat(w), v)])
    mul = ca.Function("mul", [p, q], [symbolic.quat_mul(p, q)])
    rng = np.random.default_rng(1)
    angles = [np.zeros(3), np.array([1e-5, 0, 0]), *rng.normal(size=(5, 3))]
    for g, x in zip(angles, rng.normal(size=(7, 3)), strict=True):
        np.testing.assert_allclose(np.linalg.norm(np.array(exp_quat(g))), 1.0, atol=1e-12)
        np.testing.assert_allclose(np.array(rotate(g, x)).ravel(), so3.exp(g) @ x, atol=1e-12)
    P, Q = rng.normal(size=(2, 4))
    np.testing.assert_allclose(
        so3.from_quat(np.array(mul(P, Q)).ravel()), so3.from_quat(P) @ so3.from_quat(Q), atol=1e-12
    )
    u = ca.SX.sym("u")
    angle_squared = ca.Function("angle_squared", [u], [symbolic.angle_squared(u)])
    for theta in (0.0, 1e-5, 1.4e-3, 1.5e-3, 0.3, 2.0, 3.1):  # both sides of the series' switch
        np.testing.assert_allclose(float(angle_squared(1 - np.cos(theta))), theta**2, rtol=1e-9, atol=1e-15)
    # At the identity, where every solve starts, |Log Exp(w)|^2 = |w|^2 has the exact Hessian 2 I, not NaN.
    theta2 = symbolic.angle_squared(2 * ca.sumsqr(symbolic.exp_quat(w)[:3]))
    hessian = ca.Function("hessian", [w], [ca.hessian(theta2, w)[0]])
    np.testing.assert_allclose(np.array(hessian(np.zeros(3))), 2 * np.eye(3), atol=1e-12)


def test_symbolic_log_matches_numpy():
    R = ca.SX.sym("R", 3, 3)
    log = ca.Function("log", [R], [symbolic.log(R)])
    rng = np.random.default_rng(1)
    for w in [np.zeros(3), np.array([1e-5, 0, 0]), *rng.normal(size=(5, 3)), np.array([0.0, 0.0, 3.1])]:
        w = w if np.linalg.norm(w) < np.pi else w / np.linalg.norm(w) * 3.0
        np.testing.assert_allclose(np.array(log(so3.exp(w))).ravel(), w, atol=1e-9)


def test_log_from_sine_is_the_log_of_small_rotations():
    s = ca.SX.sym("s", 3)
    f = ca.Function("f", [s], [symbolic.log_from_sine(s)])
    for angle in (0.05, 0.3):
        w = angle * np.array([0.6, -0.48, 0.64])
        R = so3.exp(w)
        sine = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        np.testing.assert_allclose(np.array(f(sine)).ravel(), w, atol=1e-6)


def test_keyframes_are_exact_and_limits_hold():
    problem = _problem(boxes=(BOWL,))
    result = optimise(problem)
    np.testing.assert_array_equal(result.T[0], problem.T_init)
    np.testing.assert_array_equal(result.T[problem.t_f], problem.T_func)
    R = result.T[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    r = _rates(problem, result)
    assert r.speed_mps.max() <= robot.MAX_SPEED_MPS
    assert r.turn_rps.max() <= robot.MAX_ANGULAR_SPEED_RPS
    assert r.accel_mps2.max() <= robot.MAX_ACCEL_MPS2
    assert r.angular_accel_rps2.max() <= robot.MAX_ANGULAR_ACCEL_RPS2
    # The time step was chosen for the limits: the demo's own 15 fps would break them.
    assert result.dt_s.max() > problem.dt0_s


def test_a_half_turn_in_the_reference_is_spread_within_the_turn_limit():
    """A demo frame that flips 170 degrees in one step (a sine vector of sin 170 = 0.17: a small turn, read
    from it alone) is turned no faster than the limit, though at this time step one step may turn 1.4 rad."""
    problem = _problem()
    k = N // 2
    flip = se3.make(so3.exp([0, 0, np.radians(170)]), np.zeros(3))
    T_ref = problem.T_ref.copy()
    T_ref[k:] = T_ref[k:] @ flip
    problem = dataclasses.replace(
        problem, T_ref=T_ref, T_func=problem.T_func @ flip, dt_s=0.6, control_point=np.zeros(3)
    )
    result = optimise(problem)
    assert _rates(problem, result).turn_rps.max() <= robot.MAX_ANGULAR_SPEED_RPS + 1e-6


def test_a_fast_turning_step_slows_only_its_own_intervals():
    """A reference at a pace the limits allow (5 fps), but with one frame turned 0.6 rad off its neighbours
    (a noisy turn-rate step, 3 rad/s at the demo's pace): the intervals into and out of it slow down, every
    other interval keeps the demo's time step, and the limits hold as `mftool sim check` measures them."""
    problem = dataclasses.replace(_problem(), dt0_s=0.2)
    k = 26
    T_ref = problem.T_ref.copy()
    T_ref[k] = T_ref[k] @ se3.make(so3.exp([0.6, 0, 0]), np.zeros(3))
    result = optimise(dataclasses.replace(problem, T_ref=T_ref))
    slowed = np.flatnonzero(result.dt_s > problem.dt0_s)
    assert {k - 1, k} <= set(slowed) <= {k - 2, k - 1, k, k + 1}
    np.testing.assert_array_equal(np.delete(result.dt_s, slowed), problem.dt0_s)
    np.testing.assert_allclose(np.diff(result.t_s), result.dt_s)
    r = _rates(problem, result)
    assert r.speed_mps.max() <= robot.MAX_SPEED_MPS
    assert r.turn_rps.max() <= robot.MAX_ANGULAR_SPEED_RPS
    assert r.accel_mps2.max() <= robot.MAX_ACCEL_MPS2
    assert r.angular_accel_rps2.max() <= robot.MAX_ANGULAR_ACCEL_RPS2
    # Without the spike the same reference keeps the demo's pace throughout.
    np.testing.assert_array_equal(optimise(problem).dt_s, problem.dt0_s)


def test_tighter_limits_are_held_too():
    limits = Limits(speed_mps=0.3, angular_speed_rps=0.8, accel_mps2=2.0, angular_accel_rps2=5.0)
    problem = _problem()
    result = optimise(problem, OptimiserConfig(limits=limits))
    r = _rates(problem, result)
    assert r.speed_mps.max() <= 0.3 and r.turn_rps.max() <= 0.8
    assert r.accel_mps2.max() <= 2.0 and r.angular_accel_rps2.max() <= 5.0


def test_clearance_holds_where_the_unconstrained_path_collides():
    problem = _problem(boxes=(BOWL,))
    free = optimise(dataclasses.replace(problem, boxes=()))
    pts = problem.tool_points
    steps = np.arange(1, N)
    assert BOWL.distance(tool_points_at(free.T[steps], pts)).min() < BOWL.clearance_m  # the box is in the way
    result = optimise(problem)
    free_steps = steps[steps != problem.t_f]
    checked = farthest_points(pts, OptimiserConfig().max_points)
    assert BOWL.distance(tool_points_at(result.T[free_steps], checked)).min() >= BOWL.clearance_m - 1e-4
    # The distance to a box is 1-Lipschitz: every other point keeps it less the subsample's spacing.
    spacing = np.linalg.norm(pts[:, None] - checked[None], axis=-1).min(axis=1).max()
    assert BOWL.distance(tool_points_at(result.T[free_steps], pts)).min() >= BOWL.clearance_m - spacing
    assert result.cost >= free.cost


def test_exempt_steps_let_the_tool_touch_the_box():
    window = (N // 2, N - 1)
    exempt = dataclasses.replace(BOWL, exempt=(window,))
    steps = np.arange(window[0], window[1] + 1)
    assert not exempt.active(steps).any() and exempt.active(np.arange(window[0])).all()
    result = optimise(_problem(boxes=(exempt,)))
    assert np.isfinite(result.cost)


def test_a_grounded_box_is_never_passed_beneath():
    """A point inside a board that stands on the table, nearest its underside, is pushed out over the top
    (or a side), never below it: the table is there."""
    board = Box("board", np.eye(4), np.array([0.15, 0.10, 0.01]), clearance_m=0.01)
    T = se3.make(np.eye(3), [0.0, 0.0, -0.008])[None]  # one step, the point 2 mm above the underside
    point = np.zeros((1, 3))

    def normal(box: Box) -> np.ndarray:
        return clearance_rows((box,), T, point, np.ones(1, bool), rows=1, screen_m=0.05).n[0, 0]

    np.testing.assert_allclose(normal(board), [0, 0, -1])  # the nearest face: under the board
    assert normal(dataclasses.replace(board, grounded=True))[2] >= 0


def test_too_short_a_time_step_names_the_binding_limit():
    with pytest.raises(PlanInfeasible, match=r"limit .* binds") as e:
        optimise(_problem(dt_s=0.005))
    assert e.value.constraint in {"speed", "turn rate", "acceleration", "angular acceleration"}


def test_relaxed_retries_slow_the_plan_until_it_is_feasible():
    result = optimise(_problem(dt_s=0.02), OptimiserConfig(retries=6))
    assert result.relaxations and all("time step" in r for r in result.relaxations)
    np.testing.assert_allclose(result.dt_s, 0.02 * 1.5 ** len(result.relaxations))


def test_a_keyframe_inside_an_obstacle_names_it():
    problem = _problem()
    blocker = Box("shelf", se3.make(np.eye(3), problem.T_func[:3, 3]), np.full(3, 0.05), clearance_m=0.01)
    with pytest.raises(PlanInfeasible, match=r"keyframe Pi_func .* obstacle 'shelf'") as e:
        optimise(dataclasses.replace(problem, boxes=(blocker,)))
    assert e.value.constraint == "clearance:shelf"


def test_same_problem_same_trajectory():
    a, b = optimise(_problem(boxes=(BOWL,))), optimise(_problem(boxes=(BOWL,)))
    np.testing.assert_array_equal(a.T, b.T)
