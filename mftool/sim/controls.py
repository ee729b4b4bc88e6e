"""Negative controls: plans made by editing the expert's plan so that each violates one condition.

Every judge condition and every execution gate of ``mftool sim check`` has a control here that breaks only
that condition and must fail; tests and ``bench/sim.py --sweep`` run them beside the expert. A control is a
function ``(plan) -> plan`` registered in ``CONTROLS`` under its name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from mftool.errors import InputError
from mftool.sim.motions import min_jerk
from mftool.sim.oracle import Plan

SHIFT_M = 0.05
SHORT_M = 0.05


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
    """Stops and holds where the function point first comes within 5 cm of its t_f position."""
    T = plan.T_base_from_ee.copy()
    t_g, t_f = plan.keyframes["t_g"], plan.keyframes["t_f"]
    p_f = plan.T_target_from_func[:, :3, 3]  # distances do not depend on the frame
    near = np.flatnonzero(np.linalg.norm(p_f - p_f[t_f], axis=1) <= SHORT_M)
    stop = int(near[near > t_g][0])
    T[stop:] = T[stop]
    return replace(plan, T_base_from_ee=T)


#: Every control by name, in the order the sweep prints them.
CONTROLS: dict[str, Callable[[Plan], Plan]] = {"shift": shift, "untilted": untilted, "short": short}


def control(plan: Plan, kind: str) -> Plan:
    """The negative control ``kind`` (a key of ``CONTROLS``) made from ``plan``."""
    if kind not in CONTROLS:
        raise InputError(f"unknown negative control {kind!r}; known: {', '.join(CONTROLS)}")
    return CONTROLS[kind](plan)
