"""Stage 3, function frame-based action generation (paper section 3.4): from the demo's function frames and
the aligned keyframes to the tool's trajectory Pi_R^t, a grasp, and the end effector's path a_t.

1. The robot's plan starts where the human's hand closed on the tool (the demo's t_g): it begins holding
   the resting tool. The demo's Pi_H^t from t_g on are warped into the scene (:mod:`.warp`) and carried
   onto align's Pi_func at t_f, which align may have turned by the target's symmetry
   (:func:`.warp.symmetry_turn`) and refined for the test tool (:func:`.warp.keyframe_turn`).
2. Grasps are sampled around q_grasp on the tool and ranked (:mod:`.grasp`); the best one fixes the held
   point, the end effector's origin in the tool's function frame.
3. Obstacles: the target's bounding box (no obstacle from where the demo brings the tool to it around t_f
   to its last return there: every strike, stroke or press of the function) and the table under the
   scene's lowest point. The trajectory is optimised (:mod:`.optimise`).
4. The tool is rigid: a_t = T_base_from_target Pi_R^t (Pi_R^0)^-1 T_target_from_ee^0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mftool.geometry import se3
from mftool.stages.plan.collision import Box, tool_points_at
from mftool.stages.plan.grasp import Grasp, GraspConfig, sample_grasps
from mftool.stages.plan.optimise import optimise
from mftool.stages.plan.problem import OptimiserConfig, PlanInfeasible, ToolTrajectory, TrajectoryProblem
from mftool.stages.plan.reference import free_steps
from mftool.stages.plan.silhouette import View
from mftool.stages.plan.warp import WarpConfig, keyframe_turn, symmetry_turn, warp

#: Half the thickness of the table's obstacle box under its surface (m): thick, so that a point below the
#: surface is nearest its top face (the one the clearance rows push it back out of).
TABLE_THICKNESS_M = 0.5


@dataclass(frozen=True)
class PlanConfig:
    """The plan stage's parameters: warping, optimiser and grasp settings; ``clearance_m``: how far the tool
    keeps from the target's box outside the interaction; ``contact_m``: the tool counts as interacting with
    the target while the warped demo brings it within this of the box's clearance; ``table_clearance_m``:
    how far the tool keeps above the table."""

    warp: WarpConfig = field(default_factory=WarpConfig)
    optimiser: OptimiserConfig = field(default_factory=OptimiserConfig)
    grasp: GraspConfig = field(default_factory=GraspConfig)
    clearance_m: float = 0.01
    contact_m: float = 0.02
    table_clearance_m: float = 0.0


@dataclass(frozen=True)
class PlanInputs:
    """What the plan needs, every pose and point in the scene's target frame unless named otherwise.

    ``T_demo`` (N, 4, 4): the demo's function frames Pi_H^t at times ``t_demo_s`` (N,) s, with keyframe
    indices ``t_g`` and ``t_f``; ``T_init`` and ``T_func`` (4, 4): Pi_R^0 and Pi_func from align;
    ``q_grasp`` (3,) and ``q_func`` (3,): K_R^0's grasp and function points; ``tool_points`` (P, 3) and
    ``target_points`` (Q, 3): the scene's; ``T_base_from_target`` (4, 4); ``view``: the camera and the
    tool's mask, which bound the far side of the held section (None: without them)."""

    T_demo: np.ndarray
    t_demo_s: np.ndarray
    t_g: int
    t_f: int
    T_init: np.ndarray
    T_func: np.ndarray
    q_grasp: np.ndarray
    q_func: np.ndarray
    tool_points: np.ndarray
    target_points: np.ndarray
    T_base_from_target: np.ndarray
    view: View | None = None


@dataclass(frozen=True)
class Plan:
    """The plan: times ``t_s`` (M,) s, the tool's function frames ``T_target_from_func`` (M, 4, 4), the end
    effector ``T_base_from_ee`` (M, 4, 4), keyframe indices "t_0", "t_g", "t_f" into them, the chosen
    ``grasp`` (its pose in the target frame) with ``T_func_from_ee`` (4, 4), the hold in the function frame
    at t = 0, every ranked candidate in ``grasps``, the optimiser's ``trajectory`` and the ``boxes``."""

    t_s: np.ndarray
    T_target_from_func: np.ndarray
    T_base_from_ee: np.ndarray
    keyframes: dict[str, int]
    grasp: Grasp
    T_func_from_ee: np.ndarray
    grasps: list[Grasp] = field(repr=False)
    trajectory: ToolTrajectory = field(repr=False)
    boxes: tuple[Box, ...] = ()


def table_box(points_base: np.ndarray, T_base_from_target: np.ndarray, clearance_m: float) -> Box:
    """The table as a box in the target frame: its top face at the lowest of ``points_base`` (P, 3)."""
    top = float(points_base[:, 2].min())
    T_target_from_base = se3.inverse(T_base_from_target)
    centre = se3.apply(
        T_target_from_base, np.array([*points_base[:, :2].mean(axis=0), top - TABLE_THICKNESS_M])
    )
    return Box(
        "table",
        se3.make(T_target_from_base[:3, :3], centre),
        np.array([2.0, 2.0, TABLE_THICKNESS_M]),
        clearance_m,
    )


def interaction_steps(
    box: Box, T: np.ndarray, points: np.ndarray, t: int, within_m: float
) -> tuple[tuple[int, int], ...]:
    """The steps in which the demo has the tool (``points`` (P, 3) in its function frame, on the path ``T``
    (N, 4, 4)) at the target's ``box``: from the start of the run of steps within ``within_m`` of it that
    holds step ``t`` to the last step within it after ``t``, so that every return to the target after the
    function keyframe (a second strike of a nail, a later stroke) is part of it: ((first, last),), or ()
    when the tool is not near the box at ``t``."""
    d = box.distance(tool_points_at(T, points)).min(axis=1)
    near = d < within_m
    if not near[t]:
        return ()
    first = t
    while first > 0 and near[first - 1]:
        first -= 1
    return ((first, t + int(np.flatnonzero(near[t:])[-1])),)


def best_grasp(grasps: list[Grasp]) -> Grasp:
    """The first kept candidate of a ranked list; PlanInfeasible naming the commonest rejection if none."""
    if grasps and not grasps[0].rejected:
        return grasps[0]
    reasons: dict[str, int] = {}
    for g in grasps:
        key = g.rejected.split(" (")[0]
        reasons[key] = reasons.get(key, 0) + 1
    common = max(reasons, key=reasons.get) if reasons else "no candidates"
    raise PlanInfeasible(
        "grasp", f"no grasp: all {len(grasps)} candidates around q_grasp were rejected, most for: {common}"
    )


def plan(inputs: PlanInputs, config: PlanConfig | None = None) -> Plan:
    """Plan the robot's execution of the demo in the scene (see the module docstring; ``config`` default:
    :class:`PlanConfig`'s)."""
    config = config or PlanConfig()
    t_g, t_f = inputs.t_g, inputs.t_f
    if not 0 <= t_g < t_f < len(inputs.T_demo):
        raise ValueError(
            f"keyframes t_g = {t_g}, t_f = {t_f}: expected 0 <= t_g < t_f < N = {len(inputs.T_demo)}"
        )
    T_warp = warp(inputs.T_demo[t_g:], inputs.q_func, inputs.T_func, t_f - t_g, config.warp)
    # Align turned the demo's keyframe by the target's symmetry (and its refinement by what it resampled),
    # so the frames before and after t_f must turn with it: against the warp alone the rotation cost pulled
    # the tool up to a quarter turn off the keyframe's orientation after t_f (a hammer's later strikes
    # landed on its side). What align refined of the tool's attitude holds at every frame likewise (a
    # club hammer's later strikes came down 50 degrees off its face).
    T_ref = keyframe_turn(symmetry_turn(T_warp, inputs.T_func, t_f - t_g), inputs.T_func, t_f - t_g)
    grasps = sample_grasps(
        inputs.tool_points,
        inputs.target_points,
        inputs.q_grasp,
        inputs.T_base_from_target,
        config.grasp,
        inputs.view,
    )
    grasp = best_grasp(grasps)
    T_func_from_ee = se3.inverse(inputs.T_init) @ grasp.T_frame_from_ee
    points = se3.apply(se3.inverse(inputs.T_init), inputs.tool_points)
    scene_base = se3.apply(
        inputs.T_base_from_target, np.concatenate([inputs.tool_points, inputs.target_points])
    )
    target = Box.around("target", inputs.target_points, clearance_m=config.clearance_m)
    # Exempt where the demo brings the tool to the target (around t_f) and, when the tool rests within the
    # target's clearance, over the untracked start (appendix C's first 30 %) in which it is lifted away: its
    # first pose is fixed, so the optimiser could not move it out.
    window = interaction_steps(target, T_ref, points, t_f - t_g, config.clearance_m + config.contact_m)
    if target.distance(inputs.tool_points).min() < config.clearance_m:
        window += ((0, free_steps(len(T_ref), config.optimiser.free_share)),)
    boxes = (
        Box(target.name, target.T_frame_from_box, target.half_m, target.clearance_m, window, grounded=True),
        table_box(scene_base, inputs.T_base_from_target, config.table_clearance_m),
    )
    dt0 = float(np.median(np.diff(inputs.t_demo_s))) if len(inputs.t_demo_s) > 1 else 0.1
    problem = TrajectoryProblem(
        T_ref=T_ref,
        T_init=inputs.T_init,
        T_func=inputs.T_func,
        t_f=t_f - t_g,
        dt0_s=dt0,
        control_point=T_func_from_ee[:3, 3],
        tool_points=points,
        boxes=boxes,
    )
    trajectory = optimise(problem, config.optimiser)
    T_ee = inputs.T_base_from_target @ trajectory.T @ T_func_from_ee
    return Plan(
        t_s=trajectory.t_s,
        T_target_from_func=trajectory.T,
        T_base_from_ee=T_ee,
        keyframes={"t_0": 0, "t_g": 0, "t_f": t_f - t_g},
        grasp=grasp,
        T_func_from_ee=T_func_from_ee,
        grasps=grasps,
        trajectory=trajectory,
        boxes=boxes,
    )
