"""Negative controls: plans made by editing the expert's plan so that each violates one condition.

Every judge condition and every execution gate of ``mftool sim check`` has a control here that breaks only
that condition and must fail; tests and ``bench/sim.py --sweep`` run them beside the expert. A control is a
function ``(plan) -> plan`` registered in ``CONTROLS`` under its name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from mftool.errors import InputError
from mftool.geometry import se3, so3
from mftool.sim.motions import min_jerk
from mftool.sim.oracle import Plan, grasp_hold

SHIFT_M = 0.05
SHORT_M = 0.05
STOP_S = 0.2


def shift(plan: Plan) -> Plan:
    """The tool moved 5 cm sideways (horizontally across its long axis at t_f, ramped in after the grasp)."""
    T = plan.T_base_from_ee.copy()
    n, t_g, t_f = len(T), plan.keyframes["t_g"], plan.keyframes["t_f"]
    R_tool = T[t_f, :3, :3] @ plan.T_tool_from_ee[:3, :3].T
    side = np.array([R_tool[0, 1], R_tool[1, 1], 0.0])
    side /= np.linalg.norm(side)
    ramp = min_jerk((np.arange(n) - t_g) / max(1, (t_f - t_g) // 2))
    T[:, :3, 3] += SHIFT_M * ramp[:, None] * side
    return replace(plan, T_base_from_ee=T)


def untilted(plan: Plan) -> Plan:
    """The end effector keeps its starting orientation throughout."""
    T = plan.T_base_from_ee.copy()
    T[:, :3, :3] = T[0, :3, :3]
    return replace(plan, T_base_from_ee=T)


def short(plan: Plan) -> Plan:
    """Stops and holds where the function point first comes within 5 cm of its t_f position, slowing evenly
    to that stop over STOP_S before it (so the arm keeps within its limits, see mftool.sim.gates)."""
    t_g, t_f = plan.keyframes["t_g"], plan.keyframes["t_f"]
    p_f = plan.T_target_from_func[:, :3, 3]  # distances do not depend on the frame
    near = np.flatnonzero(np.linalg.norm(p_f - p_f[t_f], axis=1) <= SHORT_M)
    return _stop_at(plan, int(near[near > t_g][0]))


def _stop_at(plan: Plan, stop: int) -> Plan:
    """The plan's path to frame ``stop``, its speed falling linearly to 0 there over STOP_S (the last STOP_S
    of the path before ``stop`` then takes twice as long), then held at frame ``stop``'s pose."""
    T, n = plan.T_base_from_ee, len(plan.t_s)
    dt = float(plan.t_s[1] - plan.t_s[0])
    a = max(0, stop - round(STOP_S / dt))
    tau = np.arange(1, 2 * (stop - a) + 1) / (2 * (stop - a)) if stop > a else np.zeros(0)
    u = a + (stop - a) * (2 * tau - tau**2)  # fractional frames: slope 1 at a, 0 at the stop
    frames = np.arange(n)
    slowed = se3.make(
        Slerp(frames, Rotation.from_matrix(T[:, :3, :3]))(u).as_matrix().reshape(-1, 3, 3),
        np.stack([np.interp(u, frames, T[:, i, 3]) for i in range(3)], axis=-1),
    )
    held = np.repeat(T[stop : stop + 1], max(0, n - a - 1 - len(u)), axis=0)
    T_new = np.concatenate([T[: a + 1], slowed, held])
    return replace(plan, t_s=plan.t_s[0] + dt * np.arange(len(T_new)), T_base_from_ee=T_new)


# --- Execution gates (mftool.sim.gates): each control breaks one gate and fails before any physics. ---------

#: How much faster ``too_fast`` plays the plan; how far along its path ``late_grasp`` takes /plan/grasp
#: from, and how far ``off_tool`` moves the whole path (m); how far ``spun_hold`` turns the hold (degrees).
TOO_FAST = 4.0
LATE_GRASP_M = 0.03
OFF_TOOL_M = 0.03
SPUN_DEG = 90.0
#: The opening ``wide_open`` plans, beyond the Franka Hand's 80 mm (m).
WIDE_OPEN_M = 0.1


def too_fast(plan: Plan) -> Plan:
    """The same path played TOO_FAST times faster (gate: limits)."""
    return replace(plan, t_s=plan.t_s / TOO_FAST)


def late_grasp(plan: Plan) -> Plan:
    """/plan/grasp taken from the first pose LATE_GRASP_M along the path, not from where it starts (gate:
    planned_grasp): the grasp keyframe moves there, the path is unchanged."""
    p = plan.T_base_from_ee[:, :3, 3]
    moved = np.flatnonzero(np.linalg.norm(p - p[0], axis=1) >= LATE_GRASP_M)
    return replace(plan, keyframes={**plan.keyframes, "t_g": int(moved[0])})


def spun_hold(plan: Plan) -> Plan:
    """The hold (tool_from_ee) turned SPUN_DEG about the approach while the end effector's path stays as
    planned: the tool would jump at the start (gate: hold)."""
    T_spin = se3.make(so3.exp(np.array([0.0, 0.0, np.radians(SPUN_DEG)])), np.zeros(3))
    return replace(plan, T_tool_from_ee=plan.T_tool_from_ee @ T_spin)


def off_tool(plan: Plan) -> Plan:
    """The whole path moved OFF_TOOL_M along the end effector's first x axis, the hold unchanged: it grasps
    beside the tool (gate: hold)."""
    T = plan.T_base_from_ee.copy()
    T[:, :3, 3] += OFF_TOOL_M * T[0, :3, 0]
    return replace(plan, T_base_from_ee=T)


def by_function_part(plan: Plan) -> Plan:
    """The same tool motion held by the tool's function part (the interaction part, nearest p_func) instead
    of its handle, at that part's width (gate: handle)."""
    tool = plan.tool
    T_hold, width = grasp_hold(tool, tool.interaction_part, tool.keypoints["function"])
    T = plan.T_base_from_ee @ se3.inverse(plan.T_tool_from_ee) @ T_hold
    return replace(plan, T_base_from_ee=T, T_tool_from_ee=T_hold, width_m=width)


def closed_hand(plan: Plan) -> Plan:
    """The hand planned fully closed (0 mm) on the handle: its fingers inside the tool (gate: fingers)."""
    return replace(plan, width_m=0.0)


def wide_open(plan: Plan) -> Plan:
    """The hand planned open WIDE_OPEN_M, beyond its range (gate: fingers)."""
    return replace(plan, width_m=WIDE_OPEN_M)


GATE_CONTROLS: dict[str, Callable[[Plan], Plan]] = {
    "too_fast": too_fast,
    "late_grasp": late_grasp,
    "spun_hold": spun_hold,
    "off_tool": off_tool,
    "by_function_part": by_function_part,
    "closed_hand": closed_hand,
    "wide_open": wide_open,
}

#: Every control by name, in the order the sweep prints them.
CONTROLS: dict[str, Callable[[Plan], Plan]] = {
    "shift": shift,
    "untilted": untilted,
    "short": short,
    **GATE_CONTROLS,
}


def control(plan: Plan, kind: str) -> Plan:
    """The negative control ``kind`` (a key of ``CONTROLS``) made from ``plan``."""
    if kind not in CONTROLS:
        raise InputError(f"unknown negative control {kind!r}; known: {', '.join(CONTROLS)}")
    return CONTROLS[kind](plan)
