"""Execution gates: what a Franka Panda with the Franka Hand must be able to do before a plan is simulated.

``mftool sim check`` runs them in order before any physics; the first that fails decides the report, with a
reason that names what and when. A plan passes when:

1. **limits**: its end-effector path keeps within the Panda's Cartesian limits (``mftool.robot``),
   measured from the trajectory's own samples by finite differences (:func:`mftool.robot.ee_rates`):
   each interval's speed and turn rate, and the change of those velocities between neighbouring intervals.
   The arm is at rest before the first sample and after the last (the check holds the pose there), so the
   samples are padded with one still interval at each end: a path that starts or stops moving accelerates.
2. **planned grasp**: /plan/grasp's end-effector pose is the trajectory's first pose (within
   PLAN_GRASP_TOLERANCE_M and PLAN_GRASP_TOLERANCE_DEG);
3. **handle**: the fingers close on the tool, and at least HANDLE_MIN_SHARE of what lies between their pads
   is the tool's handle part (the spec's ground truth);
4. **opening**: the hand can open wide enough to pass what lies between its pads (HAND_OPENING_M);
5. **fingers**: the grasp runs as libfranka runs it. The hand opens to ``pregrasp_width_m``
   (``Gripper::move``), within HAND_OPENING_M and at least the held section's opening, and comes in along
   the approach with neither finger passing through the tool (by more than FINGER_TOLERANCE_M); then
   ``Gripper::grasp(width_m, ..., epsilon_inner_m, epsilon_outer_m)`` closes the fingers until they stop on
   the section: the first to touch pushes the tool toward the other (the fingers move symmetrically), so
   they stop as far apart as the section is wide across them, wherever its middle was. libfranka counts the
   tool grasped only when they stop within (width_m - epsilon_inner_m, width_m + epsilon_outer_m). Each epsilon is at most EPSILON_MAX_M, libfranka's default: the window is
   then at most 1 cm wide, so a plan that does not know the section to within a centimetre fails, and a
   window so wide that it would take a finger stopping on some other part for the handle (the handles here
   are 10-30 mm across) is refused.

Gates 3-5 place the hand model of ``mftool.sim.grip`` where the trajectory's first pose puts it on the
resting tool. That is also where the check holds the tool (it welds the tool to the hand there, as it lies,
moved only along the closing direction by as much as the fingers centre the section,
:attr:`Execution.T_base_from_held_tool`): a plan cannot make the tool jump at the start, and the grasp's
``tool_from_ee`` is the planner's own record (in whatever tool frame it knows), never executed.
Deterministic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from mftool import robot
from mftool.geometry import se3
from mftool.log._generated.grasp_pb2 import GraspPose
from mftool.log._generated.success_pb2 import Metric
from mftool.log.convert import from_pose, metric
from mftool.sim import grip
from mftool.sim.assets import ObjectModel

PLAN_GRASP_TOLERANCE_M = 0.001
PLAN_GRASP_TOLERANCE_DEG = 1.0
HANDLE_MIN_SHARE = 0.75
FINGER_TOLERANCE_M = 0.0015
#: The widest ``epsilon_inner_m`` or ``epsilon_outer_m`` a plan may command (m): libfranka's default.
EPSILON_MAX_M = robot.GRASP_EPSILON_M


@dataclass(frozen=True)
class Execution:
    """What the gates judge: the tool (``tool``, resting at ``T_base_from_tool`` (4, 4)), the plan's grasp
    and its end-effector samples ``t_s`` (N,) s and ``T_base_from_ee`` (N, 4, 4)."""

    tool: ObjectModel
    T_base_from_tool: np.ndarray
    grasp: GraspPose
    t_s: np.ndarray
    T_base_from_ee: np.ndarray

    @property
    def T_tool_from_ee0(self) -> np.ndarray:
        """Where the hand is on the resting tool at t = 0 (4, 4)."""
        return se3.inverse(self.T_base_from_tool) @ self.T_base_from_ee[0]

    @cached_property
    def section(self) -> grip.HeldSection:
        """What the finger pads close on at t = 0."""
        return grip.held_section(self.tool, self.T_tool_from_ee0)

    @property
    def T_base_from_held_tool(self) -> np.ndarray:
        """The tool as the closed fingers hold it at t = 0 (4, 4): where it rests, moved along the closing
        direction (the end effector's +y) until the section's middle is midway between the fingers."""
        T_ee = self.T_base_from_ee[0]
        shift = se3.make(np.eye(3), np.array([0.0, -self.section.centre_m, 0.0]))
        return T_ee @ shift @ se3.inverse(T_ee) @ self.T_base_from_tool


@dataclass
class GateReport:
    """The gates' verdict: ``ok``, the first failing gate's ``gate`` name and ``reason`` (empty when all
    pass), and the measurements of every gate that ran."""

    ok: bool = True
    gate: str = ""
    reason: str = ""
    metrics: list[Metric] = field(default_factory=list)


Verdict = tuple[str | None, list[Metric]]


def _at_rest_at_both_ends(t_s: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples with one still interval before the first and after the last, as long as its neighbour."""
    if len(t_s) < 2:
        return t_s, T
    t = np.concatenate([[2 * t_s[0] - t_s[1]], t_s, [2 * t_s[-1] - t_s[-2]]])
    return t, np.concatenate([T[:1], T, T[-1:]])


def limits(x: Execution) -> Verdict:
    """Gate 1: the end effector's peak speed, turn rate and accelerations within the Panda's limits."""
    t, T = _at_rest_at_both_ends(x.t_s, x.T_base_from_ee)
    r = robot.ee_rates(t, T)
    checks = (
        ("ee_peak_speed", "moves at {:.2f} m/s", r.speed_mps, r.t_mid_s, robot.MAX_SPEED_MPS, "m/s"),
        (
            "ee_peak_turn_rate",
            "turns at {:.2f} rad/s",
            r.turn_rps,
            r.t_mid_s,
            robot.MAX_ANGULAR_SPEED_RPS,
            "rad/s",
        ),
        (
            "ee_peak_accel",
            "accelerates at {:.1f} m/s^2",
            r.accel_mps2,
            r.t_inner_s,
            robot.MAX_ACCEL_MPS2,
            "m/s^2",
        ),
        (
            "ee_peak_angular_accel",
            "turns with an angular acceleration of {:.1f} rad/s^2",
            r.angular_accel_rps2,
            r.t_inner_s,
            robot.MAX_ANGULAR_ACCEL_RPS2,
            "rad/s^2",
        ),
    )
    metrics, reason = [], None
    for name, what, values, times, limit, unit in checks:
        i = int(np.argmax(values)) if len(values) else -1
        peak = float(values[i]) if i >= 0 else 0.0
        metrics.append(metric(name, peak, unit))
        if reason is None and peak > limit:
            when = min(max(float(times[i]), float(x.t_s[0])), float(x.t_s[-1]))
            reason = (
                f"the end effector {what.format(peak)} at t = {when:.2f} s, above the Panda's"
                f" {limit:g} {unit}"
            )
    return reason, metrics


def planned_grasp(x: Execution) -> Verdict:
    """Gate 2: /plan/grasp's end-effector pose is the trajectory's first pose."""
    d, a = se3.gap(from_pose(x.grasp.ee_pose), x.T_base_from_ee[0])
    metrics = [metric("planned_grasp_offset", d, "m"), metric("planned_grasp_rotation", a, "deg")]
    if d > PLAN_GRASP_TOLERANCE_M or a > PLAN_GRASP_TOLERANCE_DEG:
        return (
            f"the planned grasp (/plan/grasp) is {d * 100:.1f} cm and {a:.0f} degrees from the trajectory's"
            f" first pose at t = {x.t_s[0]:.2f} s",
            metrics,
        )
    return None, metrics


def handle(x: Execution) -> Verdict:
    """Gate 3: the fingers close on the tool's handle part."""
    names = [p.name for p in x.tool.parts]
    section = x.section
    share = section.share(names.index(x.tool.handle_part))
    metrics = [metric("handle_share", share, "1")]
    if not len(section.parts):
        return (
            f"at t = {x.t_s[0]:.2f} s the fingers close on nothing: no part of the {x.tool.name} lies between them",
            metrics,
        )
    if share < HANDLE_MIN_SHARE:
        held = max(range(len(names)), key=section.share)
        return (
            f"at t = {x.t_s[0]:.2f} s the fingers hold the {x.tool.name} by its {names[held]}, not its handle"
            f" ({x.tool.handle_part}: {share:.0%} of what lies between them, at least {HANDLE_MIN_SHARE:.0%})",
            metrics,
        )
    return None, metrics


def opening(x: Execution) -> Verdict:
    """Gate 4: the hand opens wide enough for the section it closes on."""
    section = x.section
    widest = robot.HAND_OPENING_M[1]
    metrics = [metric("held_section", section.opening_m, "m")]
    if section.opening_m > widest:
        at_least = "at least " if section.reaches_edge else ""
        return (
            f"at t = {x.t_s[0]:.2f} s the fingers close across {at_least}{section.opening_m * 100:.1f} cm of the"
            f" {x.tool.name}, wider than the Franka Hand's {widest * 100:g} cm opening",
            metrics,
        )
    return None, metrics


def fingers(x: Execution) -> Verdict:
    """Gate 5: the hand opens to its pre-grasp width, comes in clear of the tool and closes on the held
    section within libfranka's window (see the module docstring)."""
    lo, hi = robot.HAND_OPENING_M
    g, section = x.grasp, x.section.opening_m
    stop = x.section.width_m
    pregrasp, width = g.pregrasp_width_m, g.width_m
    metrics = [
        metric("held_width", stop, "m"),
        metric("held_offset", x.section.centre_m, "m"),
        metric("pregrasp_opening", pregrasp, "m"),
        metric("planned_opening", width, "m"),
        metric("epsilon_inner", g.epsilon_inner_m, "m"),
        metric("epsilon_outer", g.epsilon_outer_m, "m"),
    ]
    for name, value in (("pregrasp_width_m", pregrasp), ("width_m", width)):
        if not lo <= value <= hi:
            return (
                f"the planned opening (/plan/grasp {name}) {value * 1000:.0f} mm is outside the Franka Hand's"
                f" {lo * 1000:g}-{hi * 1000:g} mm",
                metrics,
            )
    for name, eps in (("epsilon_inner_m", g.epsilon_inner_m), ("epsilon_outer_m", g.epsilon_outer_m)):
        if not 0.0 <= eps <= EPSILON_MAX_M:
            return (
                f"/plan/grasp {name} {eps * 1000:.1f} mm is outside 0-{EPSILON_MAX_M * 1000:g} mm: a grasp"
                f" that does not know the section to within {2 * EPSILON_MAX_M * 1000:g} mm",
                metrics,
            )
    depth, side = grip.finger_depth(x.tool, x.T_tool_from_ee0, pregrasp)
    metrics.append(metric("finger_depth", depth, "m"))
    if section > pregrasp or depth > FINGER_TOLERANCE_M:
        finger = "+y" if side > 0 else "-y"
        return (
            f"at t = {x.t_s[0]:.2f} s, opened {pregrasp * 1000:.0f} mm before the grasp, the {finger} finger is"
            f" (or passes on its way in) {depth * 1000:.1f} mm inside the {x.tool.name}, whose section there"
            f" is {section * 1000:.0f} mm (at most {FINGER_TOLERANCE_M * 1000:g} mm)",
            metrics,
        )
    inner, outer = width - g.epsilon_inner_m, width + g.epsilon_outer_m
    if not inner < stop < outer:
        return (
            f"at t = {x.t_s[0]:.2f} s the fingers stop {stop * 1000:.0f} mm apart on the {x.tool.name}, outside"
            f" the {inner * 1000:.0f}-{outer * 1000:.0f} mm the grasp accepts"
            f" (width_m {width * 1000:.0f} mm, epsilon_inner_m {g.epsilon_inner_m * 1000:.1f} mm, epsilon_outer_m"
            f" {g.epsilon_outer_m * 1000:.1f} mm): libfranka reports the grasp failed",
            metrics,
        )
    return None, metrics


#: Every gate by name, in the order they run.
GATES: dict[str, Callable[[Execution], Verdict]] = {
    "limits": limits,
    "planned_grasp": planned_grasp,
    "handle": handle,
    "opening": opening,
    "fingers": fingers,
}


def run_gates(x: Execution) -> GateReport:
    """Run GATES in order until one fails; the report holds the metrics of every gate that ran."""
    report = GateReport()
    for name, gate in GATES.items():
        reason, metrics = gate(x)
        report.metrics.extend(metrics)
        if reason is not None:
            report.ok, report.gate, report.reason = False, name, reason
            break
    return report
