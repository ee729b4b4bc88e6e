"""The trajectory problem of the plan stage and its answer: what the optimiser (:mod:`.optimise`) is given,
how it is configured, what it returns, and the error of a problem without a solution."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mftool import robot
from mftool.errors import MftoolError
from mftool.stages.plan.collision import Box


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
    the demo's time step ``dt0_s``, from which each interval is slowed as far as the limits ask, or a fixed
    uniform ``dt_s``; every interval then ``slowdown`` times slower (the relaxed retries raise it); the held point ``control_point`` (3,) and the tool's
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
    slowdown: float = 1.0


@dataclass(frozen=True)
class OptimiserConfig:
    """How the trajectory is optimised.

    ``free_share``: the first share of the steps carries no trajectory cost (appendix C); ``rotation_weight``
    w_R (m^2 per rad^2); ``smoothness_weight``: weight of the held point's accelerations as shares of their
    limits, squared; ``rows``: clearance rows per step; ``max_points``: tool points checked (farthest-point
    subsample); ``screen_m``: pairs farther than this from their inflated box get no row; ``rounds``: most
    solves to reach full clearance; ``headroom``: without a fixed ``dt_s`` each interval's time step is
    chosen so that the warm start moves at most 1 / headroom of each (margin) velocity limit and
    1 / headroom^2 of each acceleration limit, strictly inside them, which the interior-point solver needs
    to start well (:func:`mftool.stages.plan.reference.time_steps`); ``retries``: relaxed retries of an
    infeasible problem (0: none, the default): each slows the trajectory by RELAX_FACTOR when a limit binds,
    or divides the binding box's clearance by it; ``max_iter``: IPOPT's iteration budget."""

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
    ``iterations`` and wall time ``solve_s`` summed over ``rounds`` solves; the time steps ``dt_s`` (N-1,) s
    of the intervals (``t_s``'s differences, held exactly by the limits); and the
    ``relaxations`` a relaxed retry applied (empty when none)."""

    t_s: np.ndarray
    T: np.ndarray
    cost: float
    iterations: int
    solve_s: float
    rounds: int
    dt_s: np.ndarray
    relaxations: tuple[str, ...] = ()
