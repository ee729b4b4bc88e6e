"""The scripted expert (`mftool sim oracle`): a plan from a scene's ground truth, the upper bound of any planner.

It reads only /gt/scene, rebuilds the tool and the target from their names and shape seeds, runs the
function's robot motion (mftool.sim.motions, ``human=False``) from the tool's pose, and holds the tool at
its grasp point: the end effector approaches along the tool's -up axis (from above, as held; a spec may
name another approach, as the sponge does: from behind), fingers closing across the handle along the tool's
side axis, origin on the handle's centre line. It grasps as a libfranka user would: the hand open
PREGRASP_CLEARANCE_M wider than the handle on the way in (less where the fingers would meet another part
of the tool), then ``Gripper::grasp`` on the handle's width with libfranka's default epsilons. The end
effector's path is then time-scaled to the Franka
Panda's Cartesian limits (``mftool.sim.retime``): the expert obeys the execution gates it is judged by.
Same scene, same plan, byte for byte.

The negative controls made from this plan live in ``mftool.sim.controls``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mftool.geometry import se3
from mftool.geometry.function_frame import function_frame
from mftool.log._generated.grasp_pb2 import GraspPose
from mftool.log._generated.sim_scene_pb2 import SimScene
from mftool.log.convert import pose, se3_trajectory, stamp
from mftool.log.reader import file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.robot import GRASP_EPSILON_M, HAND_OPENING_M
from mftool.sim import grip
from mftool.sim.assets import ObjectModel
from mftool.sim.motions import function_motion
from mftool.sim.physics import scene_layout
from mftool.sim.retime import retime
from mftool.sim.scenelog import carry, read_scene

PLAN_FPS = 50.0
#: How much wider than the handle the expert opens the hand before it comes in (m).
PREGRASP_CLEARANCE_M = 0.01


@dataclass(frozen=True)
class Plan:
    """A robot plan in the base frame: ``t_s`` (N,) s, ``T_base_from_ee`` (N, 4, 4), the rigid hold
    ``T_tool_from_ee`` (4, 4), the grasp as libfranka runs it (the hand opened to ``pregrasp_width_m``, then
    closed on ``width_m``, held when the fingers stop within (width_m - epsilon_inner_m, width_m +
    epsilon_outer_m); see ``mftool.sim.gates``), keyframe indices "t_0", "t_g", "t_f", the
    tool's function frames Pi_R^t in the target frame ``T_target_from_func`` (N, 4, 4), and the ``tool`` it
    was planned for."""

    t_s: np.ndarray
    T_base_from_ee: np.ndarray
    T_tool_from_ee: np.ndarray
    width_m: float
    pregrasp_width_m: float
    epsilon_inner_m: float
    epsilon_outer_m: float
    keyframes: dict[str, int]
    T_target_from_func: np.ndarray
    tool: ObjectModel


def grasp_hold(
    tool: ObjectModel, part_name: str | None = None, point: np.ndarray | None = None
) -> tuple[np.ndarray, float]:
    """T_tool_from_ee (4, 4) for a grasp at the tool's grasp point, and the handle width across the
    fingers (m). EE +z (approach) = the tool's ``grasp_approach`` (-z, from above as held, unless its spec
    says otherwise), EE +y (closing) = tool +y, origin on the handle's centre line nearest p_grasp.
    ``part_name`` and ``point`` (3,) in the tool frame grasp another part near another point the same way."""
    part = tool.part(tool.handle_part if part_name is None else part_name)
    T = part.T_obj_from_part
    q = se3.apply(se3.inverse(T), tool.keypoints["grasp"] if point is None else point)
    if part.shape in ("cylinder", "capsule", "tube", "ring"):
        centre = np.array(
            [0.0, 0.0, np.clip(q[2], -part.size[-2 if part.shape == "tube" else 1], part.size[1])]
        )
        half = np.array([part.size[0]] * 3)
    elif part.shape == "box":
        half = np.array(part.size[:3])
        centre = np.where(half == half.max(), q, 0.0)
    else:
        half, centre = np.full(3, part.size[0] if part.size else 0.01), np.zeros(3)
    origin = se3.apply(T, centre)
    width = 2.0 * float(np.abs(T[1, :3]) @ half)
    z = tool.grasp_approach
    R = np.stack([np.cross([0.0, 1.0, 0.0], z), [0.0, 1.0, 0.0], z], axis=-1)
    return se3.make(R, origin), width


def pregrasp_width(tool: ObjectModel, T_tool_from_ee: np.ndarray, width_m: float) -> float:
    """How far the expert opens the hand before it comes in at ``T_tool_from_ee`` (4, 4) to hold ``width_m``:
    PREGRASP_CLEARANCE_M wider (within the hand's opening), or a half, a quarter or none of that where a
    finger would otherwise pass through the tool on its way in."""
    widest = HAND_OPENING_M[1]
    for share in (1.0, 0.5, 0.25):
        opening = min(width_m + share * PREGRASP_CLEARANCE_M, widest)
        if grip.finger_depth(tool, T_tool_from_ee, opening)[0] <= grip.GRID_M / 2:
            return opening
    return min(width_m, widest)


def oracle_plan(scene: SimScene, *, fps: float = PLAN_FPS) -> Plan:
    """The expert plan for ``scene`` (a /gt/scene message in the base frame)."""
    tool, target, T_tool0, T_target = scene_layout(scene)
    motion = function_motion(
        scene.function, tool, target, T_tool0, T_target, rng=np.random.default_rng(0), fps=fps, human=False
    )
    T_tool_from_ee, width = grasp_hold(tool)
    names = ("t_0", "t_g", "t_f")
    t_s, T_ee, frames = retime(
        motion.t_s,
        motion.T_world_from_tool @ T_tool_from_ee,
        [motion.keyframes[k] for k in names],
        fps=fps,
    )
    K = tool.keypoints
    Pi = function_frame(K["function"], K["grasp"], K["center"]).T
    return Plan(
        t_s=t_s,
        T_base_from_ee=T_ee,
        T_tool_from_ee=T_tool_from_ee,
        width_m=width,
        pregrasp_width_m=pregrasp_width(tool, T_tool_from_ee, width),
        epsilon_inner_m=GRASP_EPSILON_M,
        epsilon_outer_m=GRASP_EPSILON_M,
        keyframes=dict(zip(names, frames, strict=True)),
        T_target_from_func=se3.inverse(T_target) @ T_ee @ se3.inverse(T_tool_from_ee) @ Pi,
        tool=tool,
    )


def grasp_message(plan: Plan, t_ns: int) -> GraspPose:
    """/plan/grasp: the end-effector pose at the grasp (base frame) and the rigid hold."""
    g = plan.keyframes["t_g"]
    return GraspPose(
        timestamp=stamp(t_ns),
        frame_id="base",
        ee_pose=pose(plan.T_base_from_ee[g]),
        tool_from_ee=pose(plan.T_tool_from_ee),
        width_m=plan.width_m,
        score=1.0,
        pregrasp_width_m=plan.pregrasp_width_m,
        epsilon_inner_m=plan.epsilon_inner_m,
        epsilon_outer_m=plan.epsilon_outer_m,
    )


def write_plan(
    scene_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    plan: Plan,
    t_ns: int,
    *,
    stage: str,
    params: dict,
) -> None:
    """Write ``plan`` to ``out_path`` with every channel of the scene log carried through unchanged."""
    prov = Provenance(stage=stage, params=params, inputs={Path(scene_path).name: file_sha256(scene_path)})
    with LogWriter(out_path, provenance=prov) as w:
        carry(w, scene_path, skip=lambda topic: topic.startswith("/plan/"))
        w.write("/plan/grasp", grasp_message(plan, t_ns), t_ns)
        w.write(
            "/plan/ee_trajectory",
            se3_trajectory(plan.t_s, plan.T_base_from_ee, plan.keyframes, "base", "end_effector", t_ns),
            t_ns,
        )
        w.write(
            "/plan/tool_trajectory",
            se3_trajectory(
                plan.t_s, plan.T_target_from_func, plan.keyframes, "target", "tool_function_frame", t_ns
            ),
            t_ns,
        )


def write_oracle(
    scene_path: str | os.PathLike[str], out_path: str | os.PathLike[str], *, fps: float = PLAN_FPS
) -> Plan:
    """`mftool sim oracle SCENE -o PLAN`: plan from the scene's ground truth and write the plan log."""
    scene, t_ns = read_scene(scene_path)
    plan = oracle_plan(scene, fps=fps)
    write_plan(scene_path, out_path, plan, t_ns, stage="sim.oracle", params={"fps": fps})
    return plan
