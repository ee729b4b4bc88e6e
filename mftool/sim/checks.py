"""Physics checks (`mftool sim check`): execute a plan's end-effector trajectory in MuJoCo and judge the
function by its outcome, as a person would call it success (appendix A of the paper, made measurable).
Before any physics, the execution gates (``mftool.sim.gates``: the Panda's limits, the grasp) must pass.

The tool is held rigidly where the fingers close on it at the trajectory's first pose (it is welded to the
hand as it lies, moved along the closing direction as far as the fingers centre it between them; the
grasp's ``tool_from_ee`` is the planner's record, not executed) and follows the trajectory; the world is
``mftool.sim.physics``'s (a block that yields along a blade, a nail that slides only under impacts, crumbs,
beads or a heap). Each function's judge (``mftool.sim.judges``; the thresholds are named in its module)
watches the run step by step:

- pour: >= POUR_MIN_FRACTION of the particles end in the target container, and at most POUR_MAX_SPILL of
  those that left the tool land beside it (they start in the tool's vessel, whose only way out is its
  function part);
- cut: the edge goes >= CUT_MIN_DEPTH_M into the block edge first and strokes >= CUT_MIN_STROKE_M along
  itself while in it (a touch, a plunge without a stroke, a stroke in the air or a blade moved flat fail);
- scoop: after lifting, >= SCOOP_MIN_PARTICLES particles rest on the tool's function part above the rim;
- brush: the bristle face slides >= BRUSH_MIN_SLIDE_M along the surface in contact, and >= BRUSH_MIN_MOVED
  of the crumbs are moved >= BRUSH_MOVED_M by that sliding (not flung, not touched by another part);
- pound: >= POUND_MIN_STRIKES strikes, each from above with the striking face at >= POUND_MIN_SPEED_MPS,
  each driving the nail >= POUND_MIN_DRIVE_M on its own (a slow push does not move it).

Verdicts hold for every time step in DT_RANGE_S. The run is deterministic, so the same scene and plan give
the same report.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import mujoco
import numpy as np

from mftool.errors import ConfigError, LogError
from mftool.geometry import se3
from mftool.log._generated.grasp_pb2 import GraspPose
from mftool.log._generated.sim_scene_pb2 import SimScene
from mftool.log._generated.success_pb2 import SuccessReport
from mftool.log._generated.trajectory_pb2 import SE3Trajectory
from mftool.log.convert import stamp_ns
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.sim import gates
from mftool.sim.judges import JUDGES
from mftool.sim.judges.trace import Step
from mftool.sim.physics import PhysicsConfig, build_world, scene_layout
from mftool.sim.scenelog import carry, read_scene
from mftool.sim.trajectory import ee_path, ee_samples

#: The physics time steps (s) the verdicts are stable for; the CLI accepts these. Above 2 ms the weld that
#: holds the tool softens with the step (its time constant is at least 2 dt, ``mftool.sim.physics``), and a
#: brush held far from its face tips off the surface: the expert's long_brush slid 13 cm at 1-2 ms and 7 cm
#: at 4 ms (the same 7 cm at 2 ms with the 4 ms weld).
DT_RANGE_S = (0.001, 0.002)
SETTLE_S = 0.5


def check(
    function: str,
    scene: SimScene,
    grasp: GraspPose,
    ee_traj: SE3Trajectory,
    *,
    config: PhysicsConfig | None = None,
) -> SuccessReport:
    """Execute ``ee_traj`` (end-effector poses in the scene's base frame) with the tool welded to the hand
    as it lies where the first pose closes the fingers (centred between them), on the layout of ``scene``, and judge ``function``;
    a plan that fails an execution gate (``mftool.sim.gates``) fails without physics. Deterministic."""
    if function not in JUDGES:
        raise ConfigError(f"/gt/scene: unknown function {function!r}; known: {', '.join(JUDGES)}")
    config = config or PhysicsConfig()
    tool, target, T_tool0, T_target = scene_layout(scene)
    t_s, T_ee = ee_samples(ee_traj)
    report = SuccessReport(timestamp=scene.timestamp, function=function, tool=tool.name, target=target.name)
    report.checker = f"mftool.sim.checks (MuJoCo {mujoco.__version__}, dt {config.dt_s} s)"
    execution = gates.Execution(tool, T_tool0, grasp, t_s, T_ee)
    gate = gates.run_gates(execution)
    report.metrics.extend(gate.metrics)
    if not gate.ok:
        report.reason = f"Not executable ({gate.gate}): {gate.reason}."
        return report
    world = build_world(function, tool, target, execution.T_base_from_held_tool, T_target, T_ee[0], config)
    judge = JUDGES[function](world)
    f = tool.keypoints["function"]
    dt = world.model.opt.timestep
    steps = int(np.ceil((t_s[-1] - t_s[0] + SETTLE_S) / dt))
    p_prev, v_prev = se3.apply(world.tool_pose(), f), np.zeros(3)
    pos, quat = ee_path(t_s, T_ee, t_s[0] + dt * np.arange(1, steps + 1))
    for k in range(steps):
        world.data.mocap_pos[world.mocap], world.data.mocap_quat[world.mocap] = pos[k], quat[k]
        world.step()
        T_tool = world.tool_pose()
        p_func = se3.apply(T_tool, f)
        judge.observe(Step((k + 1) * dt, dt, T_tool, p_func, p_func - p_prev, v_prev))
        p_prev, v_prev = p_func, (p_func - p_prev) / dt
    ok, reason, metrics = judge.verdict()
    report.success = ok
    report.reason = reason[0].upper() + reason[1:] + "."
    report.metrics.extend(metrics)
    return report


def report_dict(report: SuccessReport) -> dict:
    """A SuccessReport as a plain dict (for --json): success is a boolean; metrics by name."""
    return {
        "function": report.function,
        "tool": report.tool,
        "target": report.target,
        "success": bool(report.success),
        "reason": report.reason,
        "metrics": {m.name: {"value": m.value, "unit": m.unit} for m in report.metrics},
        "checker": report.checker,
        "t_ns": stamp_ns(report.timestamp),
    }


def check_logs(
    scene_path: str | os.PathLike[str],
    plan_path: str | os.PathLike[str],
    *,
    out_path: str | os.PathLike[str] | None = None,
    config: PhysicsConfig | None = None,
) -> SuccessReport:
    """`mftool sim check SCENE PLAN [-o REPORT]`: run the check for the scene's function on the plan's
    /plan/grasp and /plan/ee_trajectory; with ``out_path``, write scene + plan + /sim/success."""
    scene, t_ns = read_scene(scene_path)
    with LogReader(plan_path) as r:
        grasp = r.read("/plan/grasp")[0].proto
        traj = r.read("/plan/ee_trajectory")[0].proto
    if traj.frame_id != "base":
        raise LogError(
            plan_path, f"trajectory in frame {traj.frame_id!r}, expected base", channel="/plan/ee_trajectory"
        )
    report = check(scene.function, scene, grasp, traj, config=config)
    if out_path is not None:
        config = config or PhysicsConfig()
        inputs = {Path(p).name: file_sha256(p) for p in (scene_path, plan_path)}
        prov = Provenance(stage="sim.check", params=dataclasses.asdict(config), inputs=inputs)
        with LogWriter(out_path, provenance=prov) as w:
            seen = carry(w, scene_path, skip=lambda topic: topic == "/sim/success")
            carry(w, plan_path, skip=lambda topic: topic in seen or topic == "/sim/success")
            w.write("/sim/success", report, t_ns)
    return report
