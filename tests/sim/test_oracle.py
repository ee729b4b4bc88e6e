"""The oracle plan and the `sim oracle` / `sim check` commands on a scene log written here."""

import json

import numpy as np
import pytest
from sim_scenes import PAIRS, make_scene

from mftool import robot
from mftool.cli.main import main
from mftool.errors import InputError
from mftool.geometry import se3
from mftool.log.convert import from_pose
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter
from mftool.sim import assets, controls, oracle
from mftool.sim.cavity import cavity
from mftool.sim.motions import CUT_PRESS_M


def write_scene_log(path, function: str):
    with LogWriter(path) as w:
        w.write("/gt/scene", make_scene(function), 1_000)
    return path


def test_grasp_holds_the_handle_from_above_fingers_across():
    tool = assets.build("knife", 0)
    T_tool_from_ee, width = oracle.grasp_hold(tool)
    np.testing.assert_allclose(T_tool_from_ee[:3, 2], [0, 0, -1])  # approach: down the tool's up axis
    np.testing.assert_allclose(T_tool_from_ee[:3, 1], [0, 1, 0])  # fingers close across the handle
    handle = tool.part(tool.handle_part)
    assert np.linalg.norm(T_tool_from_ee[:3, 3] - tool.keypoints["grasp"]) < 0.02
    assert 0.0 < width <= 2 * max(handle.size) + 1e-9


def test_sponge_is_taken_from_behind_level_both_lying_turned_over_and_in_use():
    sponge = assets.build("sponge", 0)
    T_tool_from_ee, width = oracle.grasp_hold(sponge)
    np.testing.assert_allclose(T_tool_from_ee[:3, 2], [1, 0, 0])  # from its back end
    assert sponge.T_rest[2, 2] == pytest.approx(-1.0)  # it lies scouring side up
    for R_tool in (sponge.T_rest[:3, :3], np.eye(3)):  # lying, and held face down
        assert abs((R_tool @ T_tool_from_ee[:3, 2])[2]) < 1e-9  # a horizontal approach
    assert width == pytest.approx(2 * sponge.params["sy"])


def test_plan_keeps_the_tool_at_the_grasp_and_reaches_the_target():
    scene = make_scene("cut")
    plan = oracle.oracle_plan(scene)
    T_tool0 = from_pose(scene.objects[0].pose)
    np.testing.assert_allclose(plan.T_base_from_ee[0] @ se3.inverse(plan.T_tool_from_ee), T_tool0, atol=1e-9)
    # At t_f the function frame's origin (p_func) is on the block's top, in the target frame.
    origin = plan.T_target_from_func[plan.keyframes["t_f"], :3, 3]
    block_top = assets.build("cutting_board", 0).keypoints["interaction"]
    assert np.linalg.norm(origin - block_top) < CUT_PRESS_M + 0.002  # the edge pressed into the block


@pytest.mark.parametrize("function", sorted(PAIRS))
def test_the_expert_moves_within_the_pandas_cartesian_limits(function):
    plan = oracle.oracle_plan(make_scene(function))
    r = robot.ee_rates(plan.t_s, plan.T_base_from_ee)
    assert r.speed_mps.max() <= robot.MAX_SPEED_MPS
    assert r.turn_rps.max() <= robot.MAX_ANGULAR_SPEED_RPS
    assert r.accel_mps2.max() <= robot.MAX_ACCEL_MPS2
    assert r.angular_accel_rps2.max() <= robot.MAX_ANGULAR_ACCEL_RPS2
    np.testing.assert_allclose(np.diff(plan.t_s), 1 / oracle.PLAN_FPS)
    assert 0 == plan.keyframes["t_0"] < plan.keyframes["t_g"] < plan.keyframes["t_f"] < len(plan.t_s) - 1


@pytest.mark.parametrize("kind", [k for k in controls.CONTROLS if k not in controls.GATE_CONTROLS])
def test_controls_change_the_plan_after_the_grasp_only(kind):
    plan = oracle.oracle_plan(make_scene(controls.APPLIES.get(kind, ("brush",))[0]))
    bad = controls.control(plan, kind)
    np.testing.assert_allclose(bad.T_base_from_ee[0], plan.T_base_from_ee[0], atol=1e-12)
    assert bad.T_base_from_ee.shape != plan.T_base_from_ee.shape or not np.allclose(
        bad.T_base_from_ee, plan.T_base_from_ee
    )
    if kind == "shift":
        d = (
            bad.T_base_from_ee[plan.keyframes["t_f"], :3, 3]
            - plan.T_base_from_ee[plan.keyframes["t_f"], :3, 3]
        )
        assert np.linalg.norm(d) == pytest.approx(controls.SHIFT_M) and abs(d[2]) < 1e-12


def test_pour_shift_is_sideways_across_the_stream_and_off_the_bowl():
    scene = make_scene("pour")
    plan = oracle.oracle_plan(scene)
    t_f = plan.keyframes["t_f"]
    d = controls.control(plan, "shift").T_base_from_ee[t_f, :3, 3] - plan.T_base_from_ee[t_f, :3, 3]
    R_tool = plan.T_base_from_ee[t_f, :3, :3] @ plan.T_tool_from_ee[:3, :3].T
    pour = np.array([R_tool[0, 0], R_tool[1, 0], 0.0])  # the lip leads along the tool's +x
    assert abs(d @ pour) < 1e-9 * np.linalg.norm(pour) and abs(d[2]) < 1e-12
    _, r_in, _, _ = cavity(assets.build("bowl", scene.objects[1].shape_seed))
    assert controls.SHIFT_M > 0.9 * r_in  # the stream lands on or beyond the rim, not inside


def test_unknown_control_is_refused():
    with pytest.raises(InputError, match="unknown negative control"):
        controls.control(oracle.oracle_plan(make_scene("cut")), "sideways")


def test_oracle_command_writes_a_self_contained_deterministic_plan(tmp_path):
    scene = write_scene_log(tmp_path / "scene.mcap", "cut")
    assert main(["sim", "oracle", str(scene), "-o", str(tmp_path / "a.mcap")]) == 0
    assert main(["sim", "oracle", str(scene), "-o", str(tmp_path / "b.mcap")]) == 0
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    with LogReader(tmp_path / "a.mcap") as r:
        assert {"/gt/scene", "/plan/grasp", "/plan/ee_trajectory", "/plan/tool_trajectory"} <= set(r.topics())
        traj = r.read("/plan/ee_trajectory")[0].proto
        assert traj.frame_id == "base" and traj.body == "end_effector" and len(traj.keyframes) == 3
        assert r.read("/plan/tool_trajectory")[0].proto.frame_id == "target"
        assert "scene.mcap" in r.provenance()["inputs"]


def test_check_command_json_and_report_log(tmp_path, capsys):
    scene = write_scene_log(tmp_path / "scene.mcap", "cut")
    main(["sim", "oracle", str(scene), "-o", str(tmp_path / "plan.mcap")])
    capsys.readouterr()
    out = tmp_path / "report.mcap"
    assert (
        main(
            [
                "sim",
                "check",
                str(scene),
                str(tmp_path / "plan.mcap"),
                "--json",
                "--dt",
                "0.002",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    assert result["success"] is True and result["metrics"]["cut_depth"]["unit"] == "m"
    with LogReader(out) as r:
        assert r.read("/sim/success")[0].proto.success
        assert {"/gt/scene", "/plan/ee_trajectory"} <= set(r.topics())


def test_check_exits_zero_on_a_failed_task_and_nonzero_on_bad_input(tmp_path, capsys):
    scene = write_scene_log(tmp_path / "scene.mcap", "cut")
    assert main(["sim", "check", str(scene), str(scene), "--dt", "0.002"]) == 2  # no plan channels
    assert "mftool: error:" in capsys.readouterr().err
    # A time step outside the range the verdicts are stable for is refused.
    assert main(["sim", "check", str(scene), str(scene), "--dt", "0.01"]) == 2
    assert "--dt 0.01: expected a time step in [0.001, 0.002]" in capsys.readouterr().err
    empty = tmp_path / "empty.mcap"
    with LogWriter(empty) as w:
        w.write("/plan/grasp", oracle.grasp_message(oracle.oracle_plan(make_scene("cut")), 0), 0)
    assert main(["sim", "oracle", str(empty), "-o", str(tmp_path / "p.mcap")]) == 2
    assert "/gt/scene" in capsys.readouterr().err
