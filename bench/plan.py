"""Plan stage benchmark (issue 10): the trajectory optimiser's solve time against a straightforward formulation.

For N = 50, 100 and 200 steps, a pour-like problem (the demo's function point moves 30 cm over and 15 cm up,
then tilts 100 degrees; Pi_init 25 cm away and turned; Pi_func off the demo's keyframe; a 200-point tool; a
bowl's box and the table as obstacles) is solved

1. by ``mftool.stages.plan.optimise``: SO(3) increments about a reference, lifted rates, one expanded SX
   graph built once per (N, rows) and reused, the time steps chosen per interval so its warm start keeps
   the limits;
2. by a straightforward CasADi Opti formulation of the same problem: pose = position + ZYX Euler angles per
   step, the same objective (Log in the rotation cost), keyframes as equality constraints on the Euler
   angles, the same velocity, acceleration and clearance constraints written directly on the poses (no
   lifting, MX graph, not expanded), the same time steps, starting from the same warm start.

Each is solved ``--repeat`` times after one untimed solve (which builds it); printed: median wall and CPU time
per solve, IPOPT iterations, the objective, and the ratio of the medians (targets: <= 50 ms at N = 100,
>= 5x). The machine is shared: CPU time is the steadier figure.

    PYTHONPATH=$PWD .venv/bin/python bench/plan.py [--sizes 50 100 200] [--repeat 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import casadi as ca
import numpy as np

from mftool.geometry import se3, so3
from mftool.stages.plan import Box, OptimiserConfig, TrajectoryProblem, optimise, symbolic
from mftool.stages.plan.collision import clearance_rows
from mftool.stages.plan.reference import farthest_points, free_steps, warm_start


def problem(n: int) -> TrajectoryProblem:
    s = np.linspace(0, 1, n)
    ramp = np.clip(s / 0.7, 0, 1)
    ramp = 10 * ramp**3 - 15 * ramp**4 + 6 * ramp**5
    p = np.stack([0.35 - 0.3 * ramp, 0.1 * np.sin(np.pi * ramp), 0.05 + 0.15 * ramp], axis=1)
    tilt = np.clip((s - 0.7) / 0.2, 0, 1) * np.radians(100)
    T_ref = se3.make(so3.exp(np.stack([tilt, 0 * tilt, 0.3 * ramp], axis=1)), p)
    t_f = int(0.9 * (n - 1))
    rng = np.random.default_rng(0)
    boxes = (
        Box("bowl", np.eye(4), np.array([0.08, 0.08, 0.05]), clearance_m=0.01),
        Box("table", se3.make(np.eye(3), [0, 0, -0.8]), np.array([2.0, 2.0, 0.5]), clearance_m=0.0),
    )
    return TrajectoryProblem(
        T_ref=T_ref,
        T_init=se3.make(so3.exp([0, 0, 0.5]), [0.4, -0.15, 0.05]),
        T_func=T_ref[t_f] @ se3.make(so3.exp([0.05, 0, 0]), [0.01, 0.0, 0.01]),
        t_f=t_f,
        dt0_s=10.0 / n,
        control_point=np.array([0.0, 0.02, -0.12]),
        tool_points=rng.normal(size=(200, 3)) * [0.03, 0.03, 0.06] + [0, 0, -0.06],
        boxes=boxes,
    )


def _euler_R(e: ca.MX) -> ca.MX:
    """R = Rz(e[2]) Ry(e[1]) Rx(e[0])."""
    cx, sx, cy, sy, cz, sz = (
        ca.cos(e[0]),
        ca.sin(e[0]),
        ca.cos(e[1]),
        ca.sin(e[1]),
        ca.cos(e[2]),
        ca.sin(e[2]),
    )
    Rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, cx, -sx), ca.horzcat(0, sx, cx))
    Ry = ca.vertcat(ca.horzcat(cy, 0, sy), ca.horzcat(0, 1, 0), ca.horzcat(-sy, 0, cy))
    Rz = ca.vertcat(ca.horzcat(cz, -sz, 0), ca.horzcat(sz, cz, 0), ca.horzcat(0, 0, 1))
    return Rz @ Ry @ Rx


def _euler(R: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (..., 3) [x, y, z] of rotations (..., 3, 3), unwrapped along the first axis."""
    from scipy.spatial.transform import Rotation

    e = Rotation.from_matrix(R).as_euler("ZYX")[..., ::-1]
    return np.unwrap(e, axis=0)


class Straightforward:
    """The same problem as a CasADi Opti with Euler angles, built once for N steps and re-solved."""

    def __init__(self, pr: TrajectoryProblem, config: OptimiserConfig, dt: np.ndarray) -> None:
        n, lim, m = len(pr.T_ref), config.limits, config.limits.margin
        opti = ca.Opti()
        X = opti.variable(6, n)
        self.opti, self.X = opti, X
        self.P_ref = opti.parameter(3, n)
        self.R_ref = [opti.parameter(3, 3) for _ in range(n)]
        self.rows = [
            (opti.parameter(3, config.rows), opti.parameter(3, config.rows), opti.parameter(1, config.rows))
            for _ in range(n)
        ]
        c = ca.DM(pr.control_point)
        Rs = [_euler_R(X[3:, t]) for t in range(n)]
        held = [X[:3, t] + Rs[t] @ c for t in range(n)]
        w = np.zeros(n)
        w[free_steps(n, config.free_share) :] = 1.0
        cost = 0
        for t in range(n):
            if w[t]:
                cost += ca.sumsqr(X[:3, t] - self.P_ref[:, t]) + config.rotation_weight * ca.sumsqr(
                    symbolic.log(Rs[t] @ self.R_ref[t].T)
                )
        # Displacements per interval and changes of the mean velocities over the midpoints' spacing g, as
        # `mftool sim check` measures them, each bounded in metres (radians) as the structured solver scales
        # them: |dp| <= m v dt, |dv| g <= m a g^2 (IPOPT fails to converge on the same rows in m/s).
        dp = [held[i + 1] - held[i] for i in range(n - 1)]
        dw = [symbolic.log(Rs[i + 1] @ Rs[i].T) for i in range(n - 1)]
        gap = 0.5 * (np.concatenate([dt[:1], dt]) + np.concatenate([dt, dt[-1:]]))
        z = ca.MX.zeros(3)

        def changes(d: list) -> list:
            v = [x / h for x, h in zip(d, dt, strict=True)]
            return [(y - x) * g for x, y, g in zip([z, *v], [*v, z], gap, strict=True)]

        ddp, ddw = changes(dp), changes(dw)
        cost += config.smoothness_weight * (
            sum(ca.sumsqr(a) / (m * lim.accel_mps2 * g**2) ** 2 for a, g in zip(ddp, gap, strict=True))
            + sum(
                ca.sumsqr(a) / (m * lim.angular_accel_rps2 * g**2) ** 2 for a, g in zip(ddw, gap, strict=True)
            )
        )
        opti.minimize(cost)
        for v, h in zip(dp, dt, strict=True):
            opti.subject_to(ca.sumsqr(v) <= (m * lim.speed_mps * h) ** 2)
        for v, h in zip(dw, dt, strict=True):
            opti.subject_to(ca.sumsqr(v) <= (m * lim.angular_speed_rps * h) ** 2)
        for a, g in zip(ddp, gap, strict=True):
            opti.subject_to(ca.sumsqr(a) <= (m * lim.accel_mps2 * g**2) ** 2)
        for a, g in zip(ddw, gap, strict=True):
            opti.subject_to(ca.sumsqr(a) <= (m * lim.angular_accel_rps2 * g**2) ** 2)
        for t in range(n):
            C, Nn, D = self.rows[t]
            for r in range(config.rows):
                opti.subject_to(ca.dot(Nn[:, r], X[:3, t] + Rs[t] @ C[:, r]) >= D[r])
        self.e_init, self.e_func = opti.parameter(6), opti.parameter(6)
        opti.subject_to(X[:, 0] == self.e_init)
        opti.subject_to(X[:, pr.t_f] == self.e_func)
        opti.solver(
            "ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-6, "max_iter": 500}
        )
        self.pr, self.config = pr, config

    def solve(self, T_bar: np.ndarray, clear) -> tuple[float, int]:
        opti, pr = self.opti, self.pr
        e = _euler(T_bar[:, :3, :3])
        opti.set_initial(self.X, np.concatenate([T_bar[:, :3, 3], e], axis=1).T)
        opti.set_value(self.P_ref, pr.T_ref[:, :3, 3].T)
        for t, R in enumerate(pr.T_ref[:, :3, :3]):
            opti.set_value(self.R_ref[t], R)
            C, Nn, D = self.rows[t]
            opti.set_value(C, clear.c[t].T)
            opti.set_value(Nn, clear.n[t].T)
            opti.set_value(D, np.where(clear.box[t] >= 0, clear.d[t], -1.0)[None])
        opti.set_value(self.e_init, np.concatenate([pr.T_init[:3, 3], e[0]]))
        opti.set_value(self.e_func, np.concatenate([pr.T_func[:3, 3], e[pr.t_f]]))
        sol = opti.solve()
        return float(sol.value(opti.f)), int(sol.stats()["iter_count"])


def _timed(fn, repeat: int) -> tuple[float, float, object]:
    fn()  # builds (and caches) the solver
    wall, cpu, out = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu)), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    config = OptimiserConfig()
    rows = []
    for n in args.sizes:
        pr = problem(n)
        t0 = time.perf_counter()
        optimise(pr, config)
        build_s = time.perf_counter() - t0
        wall, cpu, res = _timed(lambda pr=pr: optimise(pr, config), args.repeat)
        T_bar = warm_start(pr, config.free_share)
        free = np.ones(n, bool)
        free[[0, pr.t_f]] = False
        clear = clearance_rows(
            pr.boxes,
            T_bar,
            farthest_points(pr.tool_points, config.max_points),
            free,
            config.rows,
            config.screen_m,
        )
        naive = Straightforward(pr, config, res.dt_s)
        n_wall, n_cpu, (n_cost, n_iter) = _timed(
            lambda naive=naive, T_bar=T_bar, clear=clear: naive.solve(T_bar, clear), args.repeat
        )
        rows.append(
            {
                "N": n,
                "structured_ms": 1000 * wall,
                "structured_cpu_ms": 1000 * cpu,
                "structured_iterations": res.iterations,
                "structured_rounds": res.rounds,
                "structured_cost": res.cost,
                "first_solve_s": build_s,
                "straightforward_ms": 1000 * n_wall,
                "straightforward_cpu_ms": 1000 * n_cpu,
                "straightforward_iterations": n_iter,
                "straightforward_cost": n_cost,
                "ratio_wall": n_wall / wall,
                "ratio_cpu": n_cpu / cpu,
            }
        )
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(
        f"{'N':>4} | {'structured ms (cpu)':>20} {'it':>4} {'cost':>8} | {'Opti+Euler ms (cpu)':>20} {'it':>4} {'cost':>8} | ratio (cpu)"
    )
    for r in rows:
        print(
            f"{r['N']:>4} | {r['structured_ms']:>9.0f} ({r['structured_cpu_ms']:>6.0f} cpu) {r['structured_iterations']:>4}"
            f" {r['structured_cost']:>8.4f} | {r['straightforward_ms']:>9.0f} ({r['straightforward_cpu_ms']:>6.0f} cpu)"
            f" {r['straightforward_iterations']:>4} {r['straightforward_cost']:>8.4f} | {r['ratio_wall']:.1f}x"
            f" ({r['ratio_cpu']:.1f}x)"
        )
    print(
        "first structured solve (builds the solver):",
        ", ".join(f"N={r['N']}: {r['first_solve_s']:.1f} s" for r in rows),
    )


if __name__ == "__main__":
    main()
