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
from mftool.sim.motions import BRUSH_PRESS_M, CUT_PRESS_M, POUND_STRIKE, min_jerk, min_jerk_move
from mftool.sim.oracle import Plan, grasp_hold, pregrasp_width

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
#: from, and how far along the closing direction ``off_tool`` moves the whole path (m: more than half the
#: widest section a hand holds plus half its widest opening); how far ``spun_grasp`` turns the hand about its
#: approach (degrees).
TOO_FAST = 4.0
LATE_GRASP_M = 0.03
OFF_TOOL_M = 0.1
SPUN_DEG = 90.0
#: The opening ``wide_open`` plans, beyond the Franka Hand's 80 mm (m).
WIDE_OPEN_M = 0.1
#: How much narrower than the handle ``misjudged`` commands the grasp (m: more than libfranka's default
#: epsilon_inner of 5 mm), and the epsilons ``unsure`` commands (m: the section known to within 4 cm).
MISJUDGED_M = 0.01
UNSURE_M = 0.02


def too_fast(plan: Plan) -> Plan:
    """The same path played TOO_FAST times faster (gate: limits)."""
    return replace(plan, t_s=plan.t_s / TOO_FAST)


def late_grasp(plan: Plan) -> Plan:
    """/plan/grasp taken from the first pose LATE_GRASP_M along the path, not from where it starts (gate:
    planned_grasp): the grasp keyframe moves there, the path is unchanged."""
    p = plan.T_base_from_ee[:, :3, 3]
    moved = np.flatnonzero(np.linalg.norm(p - p[0], axis=1) >= LATE_GRASP_M)
    return replace(plan, keyframes={**plan.keyframes, "t_g": int(moved[0])})


def spun_grasp(plan: Plan) -> Plan:
    """The hand turned SPUN_DEG about its approach at the grasp, the tool's motion unchanged: the fingers close
    along the handle instead of across it (gates: handle, opening or fingers, by the tool's shape). Where the
    held section is round (a bottle's body, a stone) the spun hand holds it as well: a valid plan there."""
    T_spin = se3.make(so3.exp(np.array([0.0, 0.0, np.radians(SPUN_DEG)])), np.zeros(3))
    return replace(
        plan, T_base_from_ee=plan.T_base_from_ee @ T_spin, T_tool_from_ee=plan.T_tool_from_ee @ T_spin
    )


def off_tool(plan: Plan) -> Plan:
    """The whole path moved OFF_TOOL_M along the first pose's closing direction: the fingers close on the air
    beside the tool (gate: handle)."""
    T = plan.T_base_from_ee.copy()
    T[:, :3, 3] += OFF_TOOL_M * T[0, :3, 1]
    return replace(plan, T_base_from_ee=T)


def by_function_part(plan: Plan) -> Plan:
    """The same tool motion held by the tool's function part (the interaction part, nearest p_func) instead
    of its handle, at that part's width (gate: handle)."""
    tool = plan.tool
    T_hold, width = grasp_hold(tool, tool.interaction_part, tool.keypoints["function"])
    T = plan.T_base_from_ee @ se3.inverse(plan.T_tool_from_ee) @ T_hold
    return replace(
        plan,
        T_base_from_ee=T,
        T_tool_from_ee=T_hold,
        width_m=width,
        pregrasp_width_m=pregrasp_width(tool, T_hold, width),
    )


def closed_hand(plan: Plan) -> Plan:
    """The hand fully closed (0 mm) before it comes in and on the handle: its fingers come down through the
    tool (gate: fingers)."""
    return replace(plan, width_m=0.0, pregrasp_width_m=0.0)


def wide_open(plan: Plan) -> Plan:
    """The hand opened WIDE_OPEN_M before it comes in, beyond its range (gate: fingers)."""
    return replace(plan, pregrasp_width_m=WIDE_OPEN_M)


def misjudged(plan: Plan) -> Plan:
    """The grasp commanded on a section MISJUDGED_M narrower than the handle, with libfranka's default
    epsilons: the fingers stop on the handle outside the window, and libfranka reports the grasp failed
    (gate: fingers)."""
    return replace(plan, width_m=max(0.0, plan.width_m - MISJUDGED_M))


def unsure(plan: Plan) -> Plan:
    """The expert's grasp with epsilons of UNSURE_M either way: a window that would accept nearly anything
    between the fingers (gate: fingers)."""
    return replace(plan, epsilon_inner_m=UNSURE_M, epsilon_outer_m=UNSURE_M)


GATE_CONTROLS: dict[str, Callable[[Plan], Plan]] = {
    "too_fast": too_fast,
    "late_grasp": late_grasp,
    "spun_grasp": spun_grasp,
    "off_tool": off_tool,
    "by_function_part": by_function_part,
    "closed_hand": closed_hand,
    "wide_open": wide_open,
    "misjudged": misjudged,
    "unsure": unsure,
}

# --- judge controls: each breaks one condition of a function's judge (mftool.sim.judges) ------------------

#: How slowly a push moves (m/s), how fast a light tap lands at most (m/s), how far above the block a stroke in
#: the air passes (m), how deep a shallow cut saws (m) and how far a touch goes into the block (m).
PUSH_MPS = 0.02
TAP_MPS = 0.04
AIR_M = 0.02
SHALLOW_M = 0.004
TOUCH_M = 0.0005
#: Slower than this (m/s) the end effector is at rest.
REST_MPS = 0.01
#: How far below the nail's head the expert's first strike aims (m): its t_f pose is that far below the head.
AIM_M = POUND_STRIKE["robot"][1]
#: Where a dab sets the brush down: this far ahead of where the expert sets it down (m), over the crumbs.
DAB_AHEAD_M = 0.08


def _moves(T0: np.ndarray, keys: list[tuple[np.ndarray, float]], dt_s: float) -> np.ndarray:
    """End-effector poses (M, 4, 4) every ``dt_s`` after ``T0`` (4, 4) through ``keys`` [(pose (4, 4),
    duration s)], each a minimum-jerk move from rest to rest (:func:`mftool.sim.motions.min_jerk_move`)."""
    out, T_prev = [], T0
    for T_key, dur_s in keys:
        n = max(1, round(dur_s / dt_s))
        Rs, ps = min_jerk_move(
            T_prev[:3, :3], T_prev[:3, 3], T_key[:3, :3], T_key[:3, 3], np.arange(1, n + 1) / n
        )
        out.extend(se3.make(R, p) for R, p in zip(Rs, ps, strict=True))
        T_prev = T_key
    return np.array(out)


def _then(plan: Plan, head: int, keys: list[tuple[np.ndarray, float]]) -> Plan:
    """The plan up to frame ``head`` (where it is at rest), then the moves ``keys`` (see :func:`_moves`). The
    function frames past ``head`` repeat the one at it: a control edits the end effector's path only."""
    dt_s = float(plan.t_s[1] - plan.t_s[0])
    tail = _moves(plan.T_base_from_ee[head], keys, dt_s)
    T = np.concatenate([plan.T_base_from_ee[: head + 1], tail])
    n = len(T)
    func = np.concatenate(
        [
            plan.T_target_from_func[: head + 1],
            np.repeat(plan.T_target_from_func[head : head + 1], len(tail), 0),
        ]
    )
    keyframes = {k: min(v, n - 1) for k, v in plan.keyframes.items()}
    return replace(
        plan,
        t_s=plan.t_s[0] + dt_s * np.arange(n),
        T_base_from_ee=T,
        T_target_from_func=func,
        keyframes=keyframes,
    )


def _raised(T: np.ndarray, dz_m: float) -> np.ndarray:
    """``T`` (4, 4) moved up by ``dz_m``."""
    out = T.copy()
    out[2, 3] += dz_m
    return out


def _last_above(plan: Plan, dz_m: float) -> int:
    """The last frame before t_f at which the end effector rests (moving under REST_MPS) ``dz_m`` or more above
    its t_f height with its t_f orientation: where the expert's approach to the function keyframe pauses."""
    T, t_f = plan.T_base_from_ee, plan.keyframes["t_f"]
    dt_s = float(plan.t_s[1] - plan.t_s[0])
    same = np.linalg.norm(T[:t_f, :3, :3] - T[t_f, :3, :3], axis=(1, 2)) < 1e-3
    still = np.linalg.norm(T[1 : t_f + 1, :3, 3] - T[:t_f, :3, 3], axis=1) < REST_MPS * dt_s
    return int(np.flatnonzero(same & still & (T[:t_f, 2, 3] >= T[t_f, 2, 3] + dz_m - 1e-4))[-1])


def _clamped(plan: Plan, start: int, z_min: float) -> Plan:
    """The end effector kept at or above height ``z_min`` from frame ``start`` on."""
    T = plan.T_base_from_ee.copy()
    T[start:, 2, 3] = np.maximum(T[start:, 2, 3], z_min)
    return replace(plan, T_base_from_ee=T)


def touch(plan: Plan) -> Plan:
    """Cut: the edge comes down 0.5 mm into the block at 1 cm/s and lifts straight off (no stroke)."""
    i0, T_f = _last_above(plan, CUT_PRESS_M + 0.01), plan.T_base_from_ee[plan.keyframes["t_f"]]
    T_touch = _raised(T_f, CUT_PRESS_M - TOUCH_M)
    return _then(plan, i0, [(T_touch, (0.01 + TOUCH_M) / 0.01 * 1.875), (_raised(T_f, 0.1), 0.7)])


def plunge(plan: Plan) -> Plan:
    """Cut: the edge presses in as the expert's does and lifts straight out (no stroke)."""
    t_f = plan.keyframes["t_f"]
    return _then(plan, t_f, [(_raised(plan.T_base_from_ee[t_f], 0.1), 0.7)])


def shallow(plan: Plan) -> Plan:
    """Cut: the expert's stroke, but only SHALLOW_M into the block."""
    t_f = plan.keyframes["t_f"]
    z = plan.T_base_from_ee[t_f, 2, 3] + CUT_PRESS_M - SHALLOW_M
    return _clamped(plan, _last_above(plan, CUT_PRESS_M + 0.01), z)


def _air(deep_m: float) -> Callable[[Plan], Plan]:
    def air(plan: Plan) -> Plan:
        t_f = plan.keyframes["t_f"]
        z_f = plan.T_base_from_ee[t_f, 2, 3]
        return _clamped(plan, _last_above(plan, deep_m + AIR_M), z_f + deep_m + AIR_M)

    return air


air_cut = _air(CUT_PRESS_M)
air_cut.__doc__ = """Cut: the expert's saw strokes, AIR_M above the block."""
air_brush = _air(BRUSH_PRESS_M["robot"])
air_brush.__doc__ = """Brush: the expert's strokes, AIR_M above the plate."""


def flat(plan: Plan) -> Plan:
    """Cut: the saw strokes turned 90 degrees about the vertical, so the blade moves flat-first through the
    block: the edge does not lead."""
    t_f = plan.keyframes["t_f"]
    T = plan.T_base_from_ee.copy()
    d = T[t_f:, :2, 3] - T[t_f, :2, 3]
    T[t_f:, :2, 3] = T[t_f, :2, 3] + np.c_[-d[:, 1], d[:, 0]]
    return replace(plan, T_base_from_ee=T)


def _strike_start(plan: Plan) -> int:
    """Pound: the frame where the expert comes to rest above the nail, before its first strike."""
    return _last_above(plan, 0.08)


def push_tap(plan: Plan) -> Plan:
    """Pound: the face pushed slowly (PUSH_MPS) onto the nail head and down 12 mm below the expert's first
    strike's aim (as far as its third strike aims), then one light tap (landing at TAP_MPS)."""
    T_f = plan.T_base_from_ee[plan.keyframes["t_f"]]  # the first strike's aim, AIM_M below the head
    above, deep = _raised(T_f, AIM_M + 0.005), _raised(T_f, -0.012)
    tap_s = 0.02 / TAP_MPS * 1.875  # a minimum-jerk move peaks at 1.875 times its mean speed, mid-way
    keys = [
        (above, 1.0),
        (deep, (AIM_M + 0.017) / PUSH_MPS),
        (_raised(above, 0.005), 1.0),
        (_raised(T_f, AIM_M - 0.01), tap_s),
        (_raised(T_f, 0.1), 0.8),
    ]
    return _then(plan, _strike_start(plan), keys)


def tap(plan: Plan) -> Plan:
    """Pound: three light taps on the nail head (landing at TAP_MPS) instead of strikes."""
    T_f = plan.T_base_from_ee[plan.keyframes["t_f"]]
    above, below = _raised(T_f, AIM_M + 0.01), _raised(T_f, AIM_M - 0.01)
    tap_s = 0.02 / TAP_MPS * 1.875
    keys = [(above, 1.0)] + [(below, tap_s), (above, 0.5)] * 3 + [(_raised(T_f, 0.1), 0.8)]
    return _then(plan, _strike_start(plan), keys)


def single(plan: Plan) -> Plan:
    """Pound: the expert's first strike only, then away."""
    t_f = plan.keyframes["t_f"]
    T = plan.T_base_from_ee
    rest = t_f + int(np.argmax(np.linalg.norm(np.diff(T[t_f:, :3, 3], axis=0), axis=1) > 1e-9))
    return _then(plan, rest, [(_raised(T[t_f], 0.1), 0.8)])


def dab(plan: Plan) -> Plan:
    """Brush: the face set down on the crumbs and lifted, without sliding."""
    t_f = plan.keyframes["t_f"]
    T = plan.T_base_from_ee
    ahead = T[t_f + 1 :, :2, 3] - T[t_f, :2, 3]
    h = ahead[np.argmax(np.linalg.norm(ahead, axis=1))]
    h = np.r_[h / np.linalg.norm(h), 0.0]
    on = T[t_f].copy()
    on[:3, 3] += h * DAB_AHEAD_M
    return _then(
        plan,
        t_f,
        [
            (_raised(T[t_f], 0.02), 0.4),
            (_raised(on, 0.02), 0.8),
            (on, 0.5),
            (on, 0.3),
            (_raised(on, 0.08), 0.6),
        ],
    )


#: The judge controls by name.
JUDGE_CONTROLS: dict[str, Callable[[Plan], Plan]] = {
    "touch": touch,
    "plunge": plunge,
    "shallow": shallow,
    "air_cut": air_cut,
    "flat": flat,
    "tap": tap,
    "push_tap": push_tap,
    "single": single,
    "dab": dab,
    "air_brush": air_brush,
}

#: The functions a control applies to (a control not named here applies to all).
APPLIES: dict[str, tuple[str, ...]] = {
    "touch": ("cut",),
    "plunge": ("cut",),
    "shallow": ("cut",),
    "air_cut": ("cut",),
    "flat": ("cut",),
    "tap": ("pound",),
    "push_tap": ("pound",),
    "single": ("pound",),
    "dab": ("brush",),
    "air_brush": ("brush",),
}


def applies(kind: str, function: str) -> bool:
    """Whether the control ``kind`` is a test of ``function``'s judge."""
    return function in APPLIES.get(kind, (function,))


#: Every control by name, in the order the sweep prints them.
CONTROLS: dict[str, Callable[[Plan], Plan]] = {
    "shift": shift,
    "untilted": untilted,
    "short": short,
    **GATE_CONTROLS,
    **JUDGE_CONTROLS,
}


def control(plan: Plan, kind: str) -> Plan:
    """The negative control ``kind`` (a key of ``CONTROLS``) made from ``plan``."""
    if kind not in CONTROLS:
        raise InputError(f"unknown negative control {kind!r}; known: {', '.join(CONTROLS)}")
    return CONTROLS[kind](plan)
