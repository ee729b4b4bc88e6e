"""Physics checks: execute a plan's end-effector trajectory in MuJoCo and judge the function's outcome.

The success conditions of the paper (appendix A), made measurable:

- pour: the particles in the tool end up in the target container (fraction >= POUR_MIN_FRACTION);
- cut: the blade touches the target's interaction part from above (contact normal near vertical, edge down);
- scoop: after lifting, particles rest on the tool above the container's rim (>= SCOOP_MIN_PARTICLES);
- pound: the bottom of the tool head strikes the nail head (contact onset with the head's face down, at
  >= POUND_MIN_SPEED_MPS) and drives the nail in (>= POUND_MIN_DEPTH_M);
- brush: the bristles slide along the target's surface and displace the crumbs (>= BRUSH_MIN_MOVED of them
  by more than BRUSH_MOVED_M, and less than BRUSH_FLUNG_M: a crumb thrown across the room was not brushed).

The tool is held rigidly at the plan's grasp (``tool_from_ee``); the run is deterministic, so the same scene
and plan give the same report.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from mftool.errors import ConfigError, InputError, LogError
from mftool.geometry import se3, so3
from mftool.log._generated.grasp_pb2 import GraspPose
from mftool.log._generated.sim_scene_pb2 import SimScene
from mftool.log._generated.success_pb2 import Metric, SuccessReport
from mftool.log._generated.trajectory_pb2 import SE3Trajectory
from mftool.log.convert import from_pose, stamp_ns
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter, Provenance
from mftool.sim import assets, gates
from mftool.sim.motions import cavity
from mftool.sim.oracle import carry, read_scene
from mftool.sim.physics import PhysicsConfig, World, build_world, scene_layout

POUR_MIN_FRACTION = 0.5
#: A spoonful: at least this many 7 mm cubes held in the tool after lifting (a scoop 5 cm off the heap grazes
#: up to 3 of them; the expert holds 6 to 32 over all scoop tools and layouts).
SCOOP_MIN_PARTICLES = 5
POUND_MIN_SPEED_MPS = 0.3
POUND_MIN_DEPTH_M = 0.002
BRUSH_MIN_MOVED = 0.5
BRUSH_MOVED_M = 0.01
#: A crumb that ends further away than this was flung (squeezed under a face pressed onto it), not brushed.
BRUSH_FLUNG_M = 0.5
BRUSH_MIN_CONTACT_S = 0.2
MAX_TILT_DEG = 35.0
SETTLE_S = 0.5
STRIKE_GAP_S = 0.05


@dataclass
class _Trace:
    """What the run observed, step by step, for the judges."""

    contact_s: float = 0.0
    first_tilt_deg: float = float("nan")
    from_above: bool = False
    impacts: list[float] = field(default_factory=list)
    apart_s: float = float("inf")
    onset_speed: float | None = None


def ee_samples(traj: SE3Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """An SE3Trajectory -> times (N,) s and poses (N, 4, 4)."""
    if not traj.points:
        raise InputError("end-effector trajectory has no points")
    t = np.array([p.t_s for p in traj.points])
    if np.any(np.diff(t) <= 0):
        raise InputError("end-effector trajectory times must increase strictly")
    return t, np.array([from_pose(p.pose) for p in traj.points])


def ee_path(t_s: np.ndarray, T: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples (times (N,), poses (N, 4, 4)) interpolated at ``times`` (M,): positions linearly,
    rotations by slerp, held before the first and after the last sample. Returns positions (M, 3) and
    MuJoCo quaternions [w, x, y, z] (M, 4)."""
    tq = np.clip(times, t_s[0], t_s[-1])
    pos = np.stack([np.interp(tq, t_s, T[:, i, 3]) for i in range(3)], axis=-1)
    xyzw = (
        Slerp(t_s, Rotation.from_matrix(T[:, :3, :3]))(tq).as_quat()
        if len(t_s) > 1
        else so3.to_quat(T[:1, :3, :3])
    )
    return pos, np.roll(np.broadcast_to(xyzw, (len(tq), 4)), 1, axis=-1)


def _tilt_deg(T_base_from_tool: np.ndarray) -> float:
    """Angle between the tool's up axis (+z) and the world's up, in degrees."""
    return float(np.degrees(np.arccos(np.clip(T_base_from_tool[2, 2], -1.0, 1.0))))


def _observe(world: World, function: str, tr: _Trace, v_func: np.ndarray) -> None:
    """Record this step's contacts between the tool's and the target's interaction parts."""
    d = world.data
    n = d.ncon
    if function in ("pour", "scoop"):
        return
    if n == 0:
        tr.apart_s += world.model.opt.timestep
        return
    tool_part = world.geoms_of("tool", world.tool_model.interaction_part)
    tgt = world.geoms_of("target", world.target_model.interaction_part)
    g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
    hit = (np.isin(g1, tool_part) & np.isin(g2, tgt)) | (np.isin(g2, tool_part) & np.isin(g1, tgt))
    touching = bool(hit.any())
    if touching:
        tr.contact_s += world.model.opt.timestep
        normal_z = np.abs(d.contact.frame[:n, 2][hit])
        vertical = bool(np.any(normal_z >= np.cos(np.radians(MAX_TILT_DEG))))
        tilt = _tilt_deg(world.tool_pose())
        if np.isnan(tr.first_tilt_deg):
            tr.first_tilt_deg = tilt
        if function == "pound" and tr.apart_s >= STRIKE_GAP_S:
            tr.onset_speed = float(-v_func[2])  # a new strike: the speed just before contact
        if vertical and tilt <= MAX_TILT_DEG:
            tr.from_above = True
            if tr.onset_speed is not None:
                tr.impacts.append(tr.onset_speed)
                tr.onset_speed = None
    tr.apart_s = 0.0 if touching else tr.apart_s + world.model.opt.timestep


def _metric(name: str, value: float, unit: str) -> Metric:
    return Metric(name=name, value=float(value), unit=unit)


Verdict = tuple[bool, str, list[Metric]]


def _in_cavity(
    model: assets.ObjectModel, T_base_from_obj: np.ndarray, p: np.ndarray, widen_m: float, above_rim_m: float
) -> np.ndarray:
    """(P,) True for points (P, 3) inside ``model``'s cavity, its radius widened by ``widen_m`` and up to
    ``above_rim_m`` above its rim; all False for a model without one."""
    cav = cavity(model)
    if cav is None:
        return np.zeros(len(p), bool)
    T, r_in, z0, z1 = cav
    q = se3.apply(se3.inverse(T_base_from_obj @ T), p)
    return (
        (np.hypot(q[:, 0], q[:, 1]) < r_in + widen_m) & (q[:, 2] > z0 - 0.005) & (q[:, 2] < z1 + above_rim_m)
    )


def _judge_pour(world: World, tr: _Trace, p0: np.ndarray) -> Verdict:
    p = world.particle_positions()
    if cavity(world.target_model) is None or len(p) == 0:
        return False, "the target has no container to pour into", []
    inside = _in_cavity(world.target_model, world.T_base_from_target, p, 0.0, 0.01)
    inside &= ~_in_cavity(world.tool_model, world.tool_pose(), p, 0.002, 0.005)  # still in the tool
    frac = float(inside.mean())
    reason = f"{inside.sum()} of {len(p)} particles ({frac:.0%}) ended in the {world.target_model.name}"
    return (
        frac >= POUR_MIN_FRACTION,
        reason,
        [_metric("transferred_fraction", frac, "1"), _metric("transferred", inside.sum(), "count")],
    )


def _judge_scoop(world: World, tr: _Trace, p0: np.ndarray) -> Verdict:
    p = world.particle_positions()
    cav = cavity(world.target_model)
    rim = (
        world.target_model.keypoints["interaction"] if cav is None else se3.apply(cav[0], [0.0, 0.0, cav[3]])
    )
    rim_z = float(se3.apply(world.T_base_from_target, rim)[2])
    on_tool = assets.surface_distance(world.tool_model, se3.apply(se3.inverse(world.tool_pose()), p)) < 0.012
    held = on_tool & (p[:, 2] > rim_z + 0.01)
    reason = f"the tool holds {held.sum()} particles above the container after lifting"
    metrics = [_metric("held", held.sum(), "count"), _metric("held_fraction", held.mean(), "1")]
    return int(held.sum()) >= SCOOP_MIN_PARTICLES, reason, metrics


def _judge_brush(world: World, tr: _Trace, p0: np.ndarray) -> Verdict:
    moved_m = np.hypot(*(world.particle_positions() - p0)[:, :2].T)
    frac = float(((moved_m > BRUSH_MOVED_M) & (moved_m < BRUSH_FLUNG_M)).mean())
    ok = frac >= BRUSH_MIN_MOVED and tr.contact_s >= BRUSH_MIN_CONTACT_S and tr.from_above
    reason = (
        f"the bristles touched the surface for {tr.contact_s:.2f} s and moved {frac:.0%} of the crumbs"
        f" {BRUSH_MOVED_M * 100:.0f} to {BRUSH_FLUNG_M * 100:.0f} cm"
    )
    metrics = [
        _metric("moved_fraction", frac, "1"),
        _metric("median_displacement", float(np.median(moved_m)), "m"),
        _metric("surface_contact", tr.contact_s, "s"),
    ]
    return ok, reason, metrics


def _judge_cut(world: World, tr: _Trace, p0: np.ndarray) -> Verdict:
    if tr.from_above:
        reason = "the blade touched the target from above, edge down"
    elif tr.contact_s == 0:
        reason = "the blade never touched the target"
    else:
        reason = "the blade touched the target but not edge-down from above"
    metrics = [
        _metric("blade_contact", tr.contact_s, "s"),
        _metric("tilt_at_contact", tr.first_tilt_deg, "deg"),
    ]
    return tr.from_above, reason, metrics


def _judge_pound(world: World, tr: _Trace, p0: np.ndarray) -> Verdict:
    depth = world.nail_depth_m()
    speed = max(tr.impacts, default=0.0)
    ok = speed >= POUND_MIN_SPEED_MPS and depth >= POUND_MIN_DEPTH_M
    reason = (
        f"{len(tr.impacts)} strikes on the nail head with the head's face (fastest {speed:.2f} m/s)"
        f" drove it {depth * 1000:.1f} mm"
    )
    metrics = [
        _metric("strikes", len(tr.impacts), "count"),
        _metric("impact_speed", speed, "m/s"),
        _metric("nail_displacement", depth, "m"),
    ]
    return ok, reason, metrics


JUDGES = {
    "pour": _judge_pour,
    "cut": _judge_cut,
    "scoop": _judge_scoop,
    "brush": _judge_brush,
    "pound": _judge_pound,
}


def check(
    function: str,
    scene: SimScene,
    grasp: GraspPose,
    ee_traj: SE3Trajectory,
    *,
    config: PhysicsConfig | None = None,
) -> SuccessReport:
    """Execute ``ee_traj`` (end-effector poses in the scene's base frame) with the tool welded at
    ``grasp.tool_from_ee`` on the layout of ``scene``, and judge ``function``; a plan that fails an execution
    gate (``mftool.sim.gates``) fails without physics. Deterministic."""
    if function not in JUDGES:
        raise ConfigError(f"/gt/scene: unknown function {function!r}; known: {', '.join(JUDGES)}")
    config = config or PhysicsConfig()
    tool, target, T_tool0, T_target = scene_layout(scene)
    t_s, T_ee = ee_samples(ee_traj)
    T_held0 = T_ee[0] @ se3.inverse(from_pose(grasp.tool_from_ee))
    report = SuccessReport(timestamp=scene.timestamp, function=function, tool=tool.name, target=target.name)
    report.checker = f"mftool.sim.checks (MuJoCo {mujoco.__version__}, dt {config.dt_s} s)"
    gate = gates.run_gates(gates.Execution(tool, T_tool0, grasp, t_s, T_ee))
    report.metrics.extend(gate.metrics)
    if not gate.ok:
        report.reason = f"Not executable ({gate.gate}): {gate.reason}."
        return report
    world = build_world(function, tool, target, T_held0, T_target, T_ee[0], config)
    p0 = world.particle_positions()
    f = tool.keypoints["function"]
    tr = _Trace()
    dt = world.model.opt.timestep
    steps = int(np.ceil((t_s[-1] - t_s[0] + SETTLE_S) / dt))
    p_prev, v_prev = se3.apply(world.tool_pose(), f), np.zeros(3)
    pos, quat = ee_path(t_s, T_ee, t_s[0] + dt * np.arange(1, steps + 1))
    for k in range(steps):
        world.data.mocap_pos[world.mocap], world.data.mocap_quat[world.mocap] = pos[k], quat[k]
        world.step()
        _observe(world, function, tr, v_prev)  # the speed before this step: pre-impact
        p_func = se3.apply(world.tool_pose(), f)
        p_prev, v_prev = p_func, (p_func - p_prev) / dt
    ok, reason, metrics = JUDGES[function](world, tr, p0)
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
