"""Physics checks: the oracle succeeds, and every negative control of its function (the plan shifted,
untilted, stopped short, and each judge's own: a touch, a plunge, a tap, a push, a dab, a stroke in the
air, ...) fails, for a representative tool per function; a run is exactly repeatable and its verdicts hold
across the accepted time steps. Scenes are written here as plain SimScene messages."""

import dataclasses

import numpy as np
import pytest
from sim_scenes import PAIRS, make_scene

from mftool.log import convert
from mftool.log._generated.sim_scene_pb2 import SimScene
from mftool.sim import checks, controls, motions, oracle
from mftool.sim.judges import brush, cut, pound, pour, scoop
from mftool.sim.physics import PhysicsConfig

#: The coarsest time step the check accepts: the quickest to simulate.
FAST = PhysicsConfig(dt_s=checks.DT_RANGE_S[1])


def run(function: str, plan: oracle.Plan, scene: SimScene, config: PhysicsConfig = FAST):
    grasp = oracle.grasp_message(plan, 0)
    traj = convert.se3_trajectory(plan.t_s, plan.T_base_from_ee, plan.keyframes, "base", "end_effector", 0)
    return checks.check(function, scene, grasp, traj, config=config)


def metrics(report) -> dict[str, float]:
    return {m.name: m.value for m in report.metrics}


def _marks(function: str, kind: str) -> list:
    marks = [pytest.mark.slow] if function == "scoop" else []
    return marks


CASES = [
    pytest.param(f, kind, marks=_marks(f, kind), id=f"{f}-{kind}")
    for f in PAIRS
    for kind in ("oracle", *controls.CONTROLS)
    if kind == "oracle" or controls.applies(kind, f)
]


@pytest.mark.parametrize(("function", "kind"), CASES)
def test_oracle_succeeds_and_negative_controls_fail(function, kind):
    scene = make_scene(function)
    plan = oracle.oracle_plan(scene)
    # Negative controls of scoop fail with a smaller heap as well; it keeps the suite fast.
    config = dataclasses.replace(FAST, particles=100) if function == "scoop" and kind != "oracle" else FAST
    report = run(function, plan if kind == "oracle" else controls.control(plan, kind), scene, config)
    assert report.function == function and report.tool == PAIRS[function][0]
    assert report.reason.endswith(".")
    assert report.success is (kind == "oracle"), report.reason


@pytest.mark.slow
def test_a_ladle_scoops_the_same_way_as_the_spoon():
    scene = make_scene("scoop", tool="ladle")
    report = run("scoop", oracle.oracle_plan(scene), scene)
    assert report.success, report.reason
    assert metrics(report)["held"] >= scoop.SCOOP_MIN_PARTICLES


def test_pour_judges_what_left_the_tool_by_where_it_landed():
    scene = make_scene("pour")
    plan = oracle.oracle_plan(scene)
    config = dataclasses.replace(FAST, particles=30)
    m = metrics(run("pour", plan, scene, config))
    assert m["transferred_fraction"] >= 2 * pour.POUR_MIN_FRACTION and m["transferred"] <= 30
    assert m["spilled_share"] <= pour.POUR_MAX_SPILL / 2
    shifted = metrics(run("pour", controls.control(plan, "shift"), scene, config))  # poured beside the bowl
    assert shifted["spilled_share"] > pour.POUR_MAX_SPILL


def test_pound_judges_each_strike_on_its_own():
    scene = make_scene("pound")
    plan = oracle.oracle_plan(scene)
    m = metrics(run("pound", plan, scene))
    assert m["slowest_driving_strike"] >= 2 * pound.POUND_MIN_SPEED_MPS  # every strike, not the fastest
    assert m["min_strike_drive"] >= 2 * pound.POUND_MIN_DRIVE_M
    # The robot strikes POUND_STRIKES["robot"] times, each driving the nail: twice the strikes the judge needs.
    assert m["driving_strikes"] == motions.POUND_STRIKES["robot"] >= 2 * pound.POUND_MIN_STRIKES
    # A slow push as deep as the strikes reach, then a light tap: the nail does not move at all.
    push = metrics(run("pound", controls.control(plan, "push_tap"), scene))
    assert push["nail_displacement"] == pytest.approx(0.0, abs=1e-4) and push["driving_strikes"] == 0
    single = metrics(run("pound", controls.control(plan, "single"), scene))  # one strike drives, not enough
    assert single["driving_strikes"] == 1 and single["nail_displacement"] >= pound.POUND_MIN_DRIVE_M


def test_cut_needs_depth_and_a_stroke_with_the_edge_leading():
    scene = make_scene("cut")
    plan = oracle.oracle_plan(scene)
    m = metrics(run("cut", plan, scene))
    assert m["cut_depth"] >= 2 * cut.CUT_MIN_DEPTH_M and m["stroke_length"] >= 2 * cut.CUT_MIN_STROKE_M
    plunge = metrics(run("cut", controls.control(plan, "plunge"), scene))  # deep enough, no stroke
    assert plunge["cut_depth"] >= cut.CUT_MIN_DEPTH_M and plunge["stroke_length"] < 0.01
    flat = metrics(run("cut", controls.control(plan, "flat"), scene))  # strokes across the blade
    assert flat["cut_depth"] >= cut.CUT_MIN_DEPTH_M and flat["stroke_length"] < 0.01
    shallow = metrics(run("cut", controls.control(plan, "shallow"), scene))  # strokes, not deep enough
    assert shallow["stroke_length"] >= cut.CUT_MIN_STROKE_M and shallow["cut_depth"] < cut.CUT_MIN_DEPTH_M


def test_brush_credits_crumbs_moved_by_the_sliding_face():
    scene = make_scene("brush")
    plan = oracle.oracle_plan(scene)
    m = metrics(run("brush", plan, scene))
    assert (
        m["slide_length"] >= 2 * brush.BRUSH_MIN_SLIDE_M and m["moved_fraction"] >= 2 * brush.BRUSH_MIN_MOVED
    )
    dab = metrics(run("brush", controls.control(plan, "dab"), scene))  # pressed onto the crumbs, no slide
    assert dab["slide_length"] < 0.01 and dab["moved_fraction"] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("function", ["cut", "pound", "brush"])
@pytest.mark.parametrize("dt_s", checks.DT_RANGE_S)
def test_verdicts_hold_across_the_accepted_time_steps(function, dt_s):
    scene = make_scene(function)
    plan = oracle.oracle_plan(scene)
    config = PhysicsConfig(dt_s=dt_s)
    assert run(function, plan, scene, config).success
    for kind in controls.JUDGE_CONTROLS:
        if controls.applies(kind, function):
            assert not run(function, controls.control(plan, kind), scene, config).success, kind


@pytest.mark.slow
@pytest.mark.parametrize("dt_s", checks.DT_RANGE_S)
def test_a_long_handled_brush_slides_with_twice_the_margin_at_every_accepted_time_step(dt_s):
    """Held 16 cm from its face, the long brush tips in the hand under the surface's push: set 1 mm in, its
    face slid 8 cm (1.6x the bar) at dt 1-2 ms and under the bar at 3-4 ms. The robot sets it 3 mm in
    (motions.BRUSH_PRESS_M), and the accepted range stops at 2 ms."""
    scene = make_scene("brush", tool="long_brush")
    m = metrics(run("brush", oracle.oracle_plan(scene), scene, PhysicsConfig(dt_s=dt_s)))
    assert m["slide_length"] >= 2 * brush.BRUSH_MIN_SLIDE_M
    assert m["moved_fraction"] >= 2 * brush.BRUSH_MIN_MOVED


def test_check_is_exactly_repeatable():
    scene = make_scene("brush")
    plan = oracle.oracle_plan(scene)
    a, b = run("brush", plan, scene), run("brush", plan, scene)
    assert a.SerializeToString(deterministic=True) == b.SerializeToString(deterministic=True)


def test_a_plan_that_does_not_start_at_the_tool_fails_without_simulating():
    scene = make_scene("cut")
    plan = oracle.oracle_plan(scene)
    moved = plan.T_base_from_ee.copy()
    moved[:, 0, 3] += 0.1
    report = run("cut", dataclasses.replace(plan, T_base_from_ee=moved), scene)
    assert not report.success and report.reason.startswith("Not executable (handle)"), report.reason


def test_the_tool_is_held_where_the_fingers_close_not_where_the_plan_says():
    """/plan/grasp's tool_from_ee is the planner's record: a planner that knows the tool only by its points
    (mftool plan) writes it in its own frame, and the check executes the same hold either way."""
    scene = make_scene("pour")
    plan = oracle.oracle_plan(scene)
    config = dataclasses.replace(FAST, particles=30)
    expert = run("pour", plan, scene, config)
    other = run("pour", dataclasses.replace(plan, T_tool_from_ee=np.eye(4)), scene, config)
    assert expert.success, expert.reason
    assert other.SerializeToString(deterministic=True) == expert.SerializeToString(deterministic=True)
