"""Execution gates: the expert passes them all; each gate's negative control fails that gate, with a reason
that names what and when, and every judge control passes them all, for a representative tool of every
function; a failing plan is not simulated."""

import dataclasses
import time

import numpy as np
import pytest
from sim_scenes import PAIRS, make_scene

from mftool import robot
from mftool.geometry import se3
from mftool.log import convert
from mftool.sim import checks, controls, gates, grip, oracle
from mftool.sim.physics import scene_layout

#: The gates each control of controls.GATE_CONTROLS may break (a spun hand fails the one the tool's shape
#: decides: a long handle is too wide across, a mug's body comes between the fingers).
GATE_OF = {
    "too_fast": {"limits"},
    "late_grasp": {"planned_grasp"},
    "spun_grasp": {"handle", "opening", "fingers"},
    "off_tool": {"handle"},
    "by_function_part": {"handle"},
    "closed_hand": {"fingers"},
    "wide_open": {"fingers"},
    "misjudged": {"fingers"},
    "unsure": {"fingers"},
}


def execution(scene, plan: oracle.Plan) -> gates.Execution:
    tool, _, T_tool0, _ = scene_layout(scene)
    grasp = oracle.grasp_message(plan, 0)
    traj = convert.se3_trajectory(plan.t_s, plan.T_base_from_ee, plan.keyframes, "base", "end_effector", 0)
    return gates.Execution(tool, T_tool0, grasp, *checks.ee_samples(traj))


def metrics(report: gates.GateReport) -> dict[str, float]:
    return {m.name: m.value for m in report.metrics}


def test_every_gate_control_is_mapped_to_its_gate():
    assert set(GATE_OF) == set(controls.GATE_CONTROLS)
    assert set().union(*GATE_OF.values()) <= set(gates.GATES)


@pytest.mark.parametrize("function", sorted(PAIRS))
def test_the_expert_passes_every_gate(function):
    scene = make_scene(function)
    report = gates.run_gates(execution(scene, oracle.oracle_plan(scene)))
    assert report.ok, report.reason
    m = metrics(report)
    assert m["ee_peak_turn_rate"] <= robot.MAX_ANGULAR_SPEED_RPS
    assert m["handle_share"] >= gates.HANDLE_MIN_SHARE
    assert m["planned_grasp_offset"] < 1e-9


@pytest.mark.parametrize("function", sorted(PAIRS))
@pytest.mark.parametrize("kind", sorted(GATE_OF))
def test_each_gate_control_fails_its_gate(function, kind):
    scene = make_scene(function)
    report = gates.run_gates(execution(scene, controls.control(oracle.oracle_plan(scene), kind)))
    assert not report.ok and report.gate in GATE_OF[kind], report.reason


@pytest.mark.parametrize("function", sorted(PAIRS))
def test_every_judge_control_passes_the_gates(function):
    """A judge control breaks one condition of the judge only: the gates pass it, so its failure in
    `sim check` is the judge's verdict, not "Not executable"."""
    scene = make_scene(function)
    plan = oracle.oracle_plan(scene)
    judged = [
        k for k in controls.CONTROLS if k not in controls.GATE_CONTROLS and controls.applies(k, function)
    ]
    assert {"shift", "untilted", "short"} <= set(judged)
    for kind in judged:
        report = gates.run_gates(execution(scene, controls.control(plan, kind)))
        assert report.ok, f"{kind}: {report.reason}"


def test_a_fast_plan_is_told_what_and_when():
    scene = make_scene("pour")
    report = gates.run_gates(execution(scene, controls.control(oracle.oracle_plan(scene), "too_fast")))
    assert "the end effector moves at" in report.reason or "turns at" in report.reason
    assert " at t = " in report.reason and "above the Panda's" in report.reason


def test_a_plan_that_starts_moving_accelerates_from_rest():
    """A path already moving at 0.5 m/s at its first sample: at 50 fps, 25 m/s^2 from rest."""
    scene = make_scene("cut")
    plan = oracle.oracle_plan(scene)
    moving = plan.T_base_from_ee.copy()
    t, end = plan.t_s, plan.t_s[-1]
    moving[:, 0, 3] += 0.5 * (t - t**2 / (2 * end))  # a drift from 0.5 m/s at the start to rest at the end
    x = execution(scene, dataclasses.replace(plan, T_base_from_ee=moving))
    reason, m = gates.limits(x)
    assert "accelerates at" in reason and "t = 0.00 s" in reason
    assert m[2].name == "ee_peak_accel" and m[2].value == pytest.approx(25.0, rel=0.01)


def test_fingers_across_a_long_handle_need_more_than_the_hand_opens():
    scene = make_scene("cut")
    report = gates.run_gates(execution(scene, controls.control(oracle.oracle_plan(scene), "spun_grasp")))
    assert report.gate == "opening" and "wider than the Franka Hand's 8 cm" in report.reason


def test_fingers_beside_the_tool_close_on_nothing():
    scene = make_scene("brush")
    report = gates.run_gates(execution(scene, controls.control(oracle.oracle_plan(scene), "off_tool")))
    assert report.gate == "handle" and "the fingers close on nothing" in report.reason


def test_a_plan_that_fails_a_gate_is_not_simulated():
    scene = make_scene("scoop")  # the slowest physics
    plan = controls.control(oracle.oracle_plan(scene), "by_function_part")
    grasp = oracle.grasp_message(plan, 0)
    traj = convert.se3_trajectory(plan.t_s, plan.T_base_from_ee, plan.keyframes, "base", "end_effector", 0)
    t0 = time.perf_counter()
    report = checks.check("scoop", scene, grasp, traj)
    assert time.perf_counter() - t0 < 2.0
    assert not report.success and report.reason.startswith("Not executable (handle): at t = 0.00 s")
    assert "by its bowl, not its handle" in report.reason
    assert {"ee_peak_speed", "planned_grasp_offset", "handle_share"} <= {m.name for m in report.metrics}


def test_the_expert_opens_wider_before_it_comes_in_and_its_window_holds_the_section():
    scene = make_scene("cut")
    report = gates.run_gates(execution(scene, oracle.oracle_plan(scene)))
    m = metrics(report)
    assert m["pregrasp_opening"] > m["held_section"]
    assert m["planned_opening"] - m["epsilon_inner"] < m["held_section"]
    assert m["held_section"] < m["planned_opening"] + m["epsilon_outer"]


def test_a_grasp_on_a_misjudged_section_is_reported_failed_as_libfranka_would():
    scene = make_scene("brush")
    plan = controls.control(oracle.oracle_plan(scene), "misjudged")
    report = gates.run_gates(execution(scene, plan))
    assert report.gate == "fingers" and "libfranka reports the grasp failed" in report.reason


def test_a_window_wider_than_libfrankas_default_is_refused():
    scene = make_scene("scoop")
    plan = oracle.oracle_plan(scene)
    ok = dataclasses.replace(plan, epsilon_inner_m=gates.EPSILON_MAX_M, epsilon_outer_m=gates.EPSILON_MAX_M)
    assert gates.run_gates(execution(scene, ok)).ok
    report = gates.run_gates(execution(scene, controls.control(plan, "unsure")))
    assert report.gate == "fingers" and "epsilon_inner_m 20.0 mm is outside 0-5 mm" in report.reason


def test_a_hand_opened_narrower_than_the_section_comes_down_on_the_tool():
    scene = make_scene("pour")
    plan = oracle.oracle_plan(scene)
    narrow = dataclasses.replace(plan, pregrasp_width_m=plan.width_m - 0.004)
    report = gates.run_gates(execution(scene, narrow))
    assert report.gate == "fingers" and "before the grasp" in report.reason and "inside the" in report.reason


def test_a_grasp_off_the_handles_middle_holds_it_centred_when_the_hand_opens_wide_enough():
    scene = make_scene("pound")
    plan = oracle.oracle_plan(scene)
    T = plan.T_base_from_ee @ se3.make(np.eye(3), np.array([0.0, 0.003, 0.0]))
    off = dataclasses.replace(plan, T_base_from_ee=T, pregrasp_width_m=plan.width_m + 0.01)
    x = execution(scene, off)
    report = gates.run_gates(x)
    assert report.ok, report.reason
    m = metrics(report)
    assert m["held_section"] > m["held_width"] + 0.004  # the farther side is 3 mm further out
    # Held where the fingers centre it: the handle's middle on the end effector's centre plane.
    centred = grip.held_section(x.tool, se3.inverse(x.T_base_from_held_tool) @ T[0])
    assert abs(centred.centre_m) <= grip.GRID_Y_M
