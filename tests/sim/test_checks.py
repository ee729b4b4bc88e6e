"""Physics checks: the oracle succeeds, and the same plan shifted, untilted or stopped short fails, for every
function; a run is exactly repeatable. Scenes are written here as plain SimScene messages."""

import dataclasses

import pytest
from sim_scenes import PAIRS, make_scene

from mftool.log._generated.sim_scene_pb2 import SimScene
from mftool.sim import checks, controls, oracle
from mftool.sim.physics import PhysicsConfig

FAST = PhysicsConfig(dt_s=0.004)


def run(function: str, plan: oracle.Plan, scene: SimScene, config: PhysicsConfig = FAST):
    grasp = oracle.grasp_message(plan, 0)
    traj = oracle.trajectory_message(plan.t_s, plan.T_base_from_ee, plan.keyframes, "base", "end_effector", 0)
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
]


@pytest.mark.parametrize(("function", "kind"), CASES)
def test_oracle_succeeds_and_negative_controls_fail(function, kind):
    scene = make_scene(function)
    plan = oracle.oracle_plan(scene)
    # Negative controls of scoop fail with a smaller heap as well; it keeps the suite fast.
    config = PhysicsConfig(dt_s=0.004, particles=100) if function == "scoop" and kind != "oracle" else FAST
    report = run(function, plan if kind == "oracle" else controls.control(plan, kind), scene, config)
    assert report.function == function and report.tool == PAIRS[function][0]
    assert report.reason.endswith(".")
    assert report.success is (kind == "oracle"), report.reason


@pytest.mark.slow
def test_a_ladle_scoops_the_same_way_as_the_spoon():
    scene = make_scene("scoop", tool="ladle")
    report = run("scoop", oracle.oracle_plan(scene), scene)
    assert report.success, report.reason
    assert metrics(report)["held"] >= checks.SCOOP_MIN_PARTICLES


def test_pour_reports_the_transferred_fraction():
    scene = make_scene("pour")
    m = metrics(run("pour", oracle.oracle_plan(scene), scene, PhysicsConfig(dt_s=0.004, particles=30)))
    assert m["transferred_fraction"] >= checks.POUR_MIN_FRACTION and m["transferred"] <= 30


def test_pound_reports_impact_speed_and_nail_displacement():
    scene = make_scene("pound")
    report = run("pound", oracle.oracle_plan(scene), scene)
    m = metrics(report)
    assert m["impact_speed"] >= checks.POUND_MIN_SPEED_MPS
    assert m["nail_displacement"] >= checks.POUND_MIN_DEPTH_M
    assert m["strikes"] == 3  # the motion strikes three times; each contact onset counts once
    short = metrics(run("pound", controls.control(oracle.oracle_plan(scene), "short"), scene))
    assert short["nail_displacement"] == pytest.approx(0.0, abs=1e-4)  # a miss leaves the nail where it is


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
    assert not report.success and "from where it lies" in report.reason
