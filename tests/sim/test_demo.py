"""`mftool sim demo`: channels, keyframes, masks, hand keypoints, ground truth, determinism."""

from __future__ import annotations

import dataclasses
import filecmp
import json

import cv2
import numpy as np
import pytest

from mftool.cli.main import build_parser, main
from mftool.geometry import pinhole, se3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.sim import assets, camera, hand
from mftool.sim.demo import STEADY_REACH_M, DemoConfig, _steadying_grip, front_lit, plan_demo, write_demo
from mftool.sim.render import Light, hidden_by, render

SMALL = dict(fps=4.0, width=192, height=108)
STAGE_FACING = {"/camera/color", "/camera/depth", "/camera/calibration", "/task", "/masks", "/hand/keypoints"}


@pytest.fixture(scope="module")
def demo_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("demo") / "pour.mcap"
    write_demo(
        path, DemoConfig(function="pour", tool="mug", target="bowl", clean_depth=True, particles=10, **SMALL)
    )
    return path


def _frame_count(reader: LogReader) -> int:
    return reader.message_counts()["/camera/color"]


def test_channels_and_keyframes(demo_log):
    with LogReader(demo_log) as r:
        counts = r.message_counts()
        n = _frame_count(r)
        plan = r.read("/gt/function_plan")[0].proto
        task = r.read("/task")[0].proto
        scene = r.read("/gt/scene")[0].proto
    for topic in (
        "/camera/depth",
        "/camera/calibration",
        "/gt/tool_pose",
        "/gt/keypoints",
        "/gt/function_frames",
    ):
        assert counts[topic] == n
    assert counts["/masks"] == 2 and counts["/hand/keypoints"] >= n // 2
    (step,) = plan.steps
    assert 0 == step.t_0 < step.t_g < step.t_f < step.t_end < n
    assert task.text == "use the mug to pour its contents into the bowl" and list(task.functions) == ["pour"]
    assert scene.kind == "demo" and scene.frame_id == "camera"
    assert [(o.name, o.role) for o in scene.objects] == [("mug", "tool"), ("bowl", "target")]


def test_stage_facing_channels_carry_no_ground_truth(demo_log):
    with LogReader(demo_log) as r:
        topics = set(r.topics())
        schemas = {
            m.channel.topic: m.schema.name for m in r.iter_raw() if not m.channel.topic.startswith("/gt/")
        }
        params = r.provenance()["params"]
    assert topics - {t for t in topics if t.startswith("/gt/")} == STAGE_FACING
    gt_types = {
        "mftool.SimScene",
        "mftool.FunctionalKeypoints",
        "mftool.FunctionPlan",
        "mftool.FunctionFrame",
    }
    assert not gt_types & set(schemas.values())
    # The provenance holds the parameters, not ground truth such as the table's pose.
    assert params["tool"] == "mug" and "T_camera_from_table" not in params


def test_ground_truth_keypoints_follow_the_tool_pose(demo_log):
    tool = assets.build("mug")
    with LogReader(demo_log) as r:
        poses = [convert.from_pose(m.proto.pose) for m in r.iter_messages("/gt/tool_pose")]
        kps = list(r.iter_messages("/gt/keypoints"))
    moved = np.linalg.norm(poses[-1][:3, 3] - poses[0][:3, 3]) + max(
        np.linalg.norm(T[:3, 3] - poses[0][:3, 3]) for T in poses
    )
    assert moved > 0.05
    for T, m in zip(poses, kps, strict=True):
        p = se3.apply(se3.inverse(T), convert.from_vec3(m.proto.p_grasp))
        assert np.allclose(p, tool.keypoints["grasp"], atol=1e-6)
    assert assets.surface_distance(tool, tool.keypoints["function"][None])[0] < 0.002


def test_back_projected_function_point_is_within_3_mm(tmp_path):
    path = tmp_path / "fine.mcap"
    cfg = DemoConfig(function="pour", tool="mug", target="bowl", clean_depth=True, fps=1.0, particles=0)
    write_demo(path, cfg)
    with LogReader(path) as r:
        K = convert.intrinsics(r.read("/camera/calibration")[0].proto)
        depth = convert.depth_m(r.read("/camera/depth")[0].proto)
        kp = r.read("/gt/keypoints")[0].proto
    # p_func (on the mug's lip, facing the camera) seen through the depth of the pixels around it.
    p = convert.from_vec3(kp.p_func)
    u, v = np.round(pinhole.project(K, p)).astype(int)
    window = [(uu, vv) for uu in range(u - 1, u + 2) for vv in range(v - 1, v + 2) if depth[vv, uu] > 0]
    pts = pinhole.backproject(K, np.array(window, float), np.array([depth[vv, uu] for uu, vv in window]))
    assert np.linalg.norm(pts - p, axis=1).min() < 0.003


def test_masks_match_the_instance_buffer(demo_log):
    tool, bowl = assets.build("mug"), assets.build("bowl")
    with LogReader(demo_log) as r:
        masks = {m.proto.role: m.proto for m in r.iter_messages("/masks")}
        T_tool = convert.from_pose(r.read("/gt/tool_pose")[0].proto.pose)
        T_target = convert.from_pose(r.read("/gt/target_pose")[0].proto.pose)
    w, h = SMALL["width"], SMALL["height"]
    frame = render(
        [(assets.render_mesh(tool), T_tool), (assets.render_mesh(bowl), T_target)],
        camera.intrinsics(w, h),
        np.eye(4),
        w,
        h,
    )
    for index, role in ((0, "tool"), (1, "target")):
        m = np.frombuffer(masks[role].mask, np.uint8).reshape(h, w).astype(bool)
        truth = frame.instance == index
        iou = (m & truth).sum() / (m | truth).sum()
        assert iou > 0.5, role
        assert "eroded" in masks[role].source or "dilated" in masks[role].source


def test_hand_keypoints_are_noisy_joints_near_the_grasp(demo_log):
    with LogReader(demo_log) as r:
        hands = {m.proto.frame_index: m.proto for m in r.iter_messages("/hand/keypoints")}
        plan = r.read("/gt/function_plan")[0].proto.steps[0]
        kps = {m.proto.frame_index: m.proto for m in r.iter_messages("/gt/keypoints")}
        K = convert.intrinsics(r.read("/camera/calibration")[0].proto)
    hk = hands[plan.t_g]
    joints = np.array([convert.from_vec3(j) for j in hk.joints])
    assert joints.shape == (21, 3) and hk.handedness == "right" and len(hk.pixels) == 42
    assert np.allclose(pinhole.project(K, joints), np.array(hk.pixels).reshape(21, 2), atol=1e-3)
    p_grasp = convert.from_vec3(kps[plan.t_g].p_grasp)
    assert np.linalg.norm(joints[[8, 12, 16]] - p_grasp, axis=1).min() < 0.06


def test_brush_demo_shows_crumbs_on_the_plate_that_the_brush_moves(tmp_path):
    w, h = 320, 180  # crumbs are 6 mm: about 1.3 px here
    path = tmp_path / "brush.mcap"
    write_demo(path, DemoConfig(function="brush", tool="brush", target="plate", fps=2.0, width=w, height=h))
    with LogReader(path) as r:
        rgb = [convert.decode_image(m.proto).astype(int) for m in r.iter_messages("/camera/color")]
        invalid = [(convert.decode_image(m.proto) == 0).mean() for m in r.iter_messages("/camera/depth")]
        T_target = convert.from_pose(r.read("/gt/target_pose")[0].proto.pose)
        settings = json.loads(r.read("/gt/scene")[0].proto.settings_json)
    plate = render(
        [(assets.render_mesh(assets.build("plate")), T_target)], camera.intrinsics(w, h), np.eye(4), w, h
    )
    inner = cv2.erode((plate.instance == 0).astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    # The plate is neutral white; the beige crumbs are the only warm pixels on it.
    first, last = ((im[..., 0] - im[..., 2] > 20) & inner for im in (rgb[0], rgb[-1]))
    assert first.sum() > 30
    assert (first & last).sum() < 0.5 * first.sum()  # swept away from where they lay
    assert settings["particles"] == 30
    assert 0.4 < np.mean(invalid) < 0.5  # as in a real recording: mostly the room and the image borders


def test_demo_is_byte_identical_and_seeded(tmp_path):
    # brush: the crumbs moved by MuJoCo are part of the log and must repeat too
    cfg = DemoConfig(function="brush", tool="brush", target="plate", fps=3.0, width=96, height=54)
    write_demo(tmp_path / "a.mcap", cfg)
    write_demo(tmp_path / "b.mcap", cfg)
    assert filecmp.cmp(tmp_path / "a.mcap", tmp_path / "b.mcap", shallow=False)
    other = DemoConfig(**{**cfg.__dict__, "seed": 1})
    write_demo(tmp_path / "c.mcap", other)
    assert not filecmp.cmp(tmp_path / "a.mcap", tmp_path / "c.mcap", shallow=False)


def test_cli_demo_options_and_errors(tmp_path, capsys):
    out = tmp_path / "d.mcap"
    args = ["sim", "demo", "--function", "pound", "--tool", "hammer", "--fps", "2", "--size", "96x54"]
    assert main([*args, "--no-hand-keypoints", "--second-hand", "-o", str(out)]) == 0
    with LogReader(out) as r:
        assert "/hand/keypoints" not in r.topics()
        assert r.read("/task")[0].proto.target == "nail_block"
        assert json.loads(r.read("/gt/scene")[0].proto.settings_json)["second_hand"] is True
    parser = build_parser()
    for flag, want in (([], None), (["--second-hand"], True), (["--no-second-hand"], False)):
        assert parser.parse_args([*args, *flag, "-o", str(out)]).second_hand is want
    assert main(["sim", "demo", "--function", "pour", "--tool", "hammer", "-o", str(out)]) == 2
    assert "hammer: is a pound tool" in capsys.readouterr().err
    assert main([*args, "--size", "big", "-o", str(out)]) == 2
    assert main([*args, "--fps", "0", "-o", str(out)]) == 2
    assert main([*args, "--jpeg-quality", "0", "-o", str(out)]) == 2
    assert "--jpeg-quality 0: expected 1 to 100" in capsys.readouterr().err
    assert main([*args, "--particles", "-1", "-o", str(out)]) == 2
    assert "--particles -1: expected a count >= 0" in capsys.readouterr().err
    brush = ["sim", "demo", "--function", "brush", "--tool", "brush", "--fps", "1", "--size", "96x54"]
    assert main([*brush, "--particles", "5", "-o", str(out)]) == 0
    with LogReader(out) as r:
        assert json.loads(r.read("/gt/scene")[0].proto.settings_json)["particles"] == 5


def _plan(function: str, tool: str, **kw):
    target = next(e.default_target for e in assets.catalog() if e.name == tool)
    return plan_demo(DemoConfig(function=function, tool=tool, target=target, fps=7.5, particles=0, **kw))


def test_the_second_hand_steadies_the_target_in_some_demos_unless_forced():
    drawn = [len(_plan("cut", "knife", seed=s).hands) for s in range(12)]
    assert set(drawn) == {1, 2} and 2 <= drawn.count(2) <= 7  # about SECOND_HAND_SHARE of 12
    for seed in (0, 1, 2):
        assert len(_plan("cut", "knife", seed=seed, second_hand=True).hands) == 2
        assert len(_plan("cut", "knife", seed=seed, second_hand=False).hands) == 1
    left = _plan("cut", "knife", seed=0, second_hand=True).hands[1]
    assert not left.right and left.track.closure.max() == 1.0


def test_a_demo_is_lit_from_the_cameras_side():
    behind = Light(direction=(0.3, 0.5, 0.8), intensity=0.6, ambient=0.4, colour_temperature_k=5000.0)
    lit = front_lit(behind)
    assert lit.direction == (0.3, -0.5, 0.8) and lit.intensity == 0.6 and lit.ambient == 0.4
    front = dataclasses.replace(behind, direction=(0.3, -0.2, 0.8))
    assert front_lit(front) == front


@pytest.mark.parametrize(("function", "tool", "side"), [("pour", "mug", -1), ("cut", "knife", 1)])
def test_the_demonstrator_stands_at_a_side_and_reaches_in_from_there(function, tool, side):
    plan = _plan(function, tool, seed=0)
    hips = plan.T_body[:3, 3]
    assert np.sign(hips[0]) == side and abs(hips[0]) > 0.4  # beside the table, not behind it
    right = plan.hands[0]
    p_tool0 = plan.T_tool[0, :3, 3]
    target = plan.T_target[:3, 3]
    # The tool lies between the demonstrator and the target; the hand waits on their side of the target.
    assert side * (p_tool0[0] - target[0]) > 0.05
    assert side * (hips[0] - right.track.T_world_from_grip[0, 0, 3]) > 0.1
    assert side * (right.track.T_world_from_grip[0, 0, 3] - target[0]) > 0.1
    # The forearm at the grasp runs back toward the shoulder (within 45 degrees, in the table plane).
    g = plan.keyframes["t_g"]
    pose = right.pose(g)
    forearm, to_shoulder = (pose.elbow - pose.joints[0])[:2], (right.shoulder - pose.joints[0])[:2]
    cos = forearm @ to_shoulder / np.linalg.norm(forearm) / np.linalg.norm(to_shoulder)
    assert cos > np.cos(np.deg2rad(45))


def test_seed_0_is_a_careful_demo_like_the_real_recording():
    plan = _plan("pour", "mug", seed=0)
    T, kf = plan.T_tool, plan.keyframes
    speed = np.linalg.norm(np.diff(T[: kf["t_f"] + 1, :3, 3], axis=0), axis=1) * 7.5
    tilt = np.degrees(np.arccos(np.clip(T[: kf["t_f"] + 1, 2, 2], -1, 1)))
    assert 0.08 < speed.max() < 0.16  # real: 0.11 m/s
    assert 25 < (np.abs(np.diff(tilt)) * 7.5).max() < 50  # real: 35 deg/s
    assert 13 <= kf["t_g"] <= 19  # real: frame 16 of 54
    assert len(T) / 7.5 < 18.0
    brisk = _plan("pour", "mug", seed=3)  # briskness (3 * 0.618) % 1 = 0.85
    assert len(brisk.T_tool) < 0.75 * len(T)


@pytest.mark.parametrize(("function", "tool"), [("pour", "mug"), ("cut", "knife"), ("scoop", "spoon")])
def test_the_resting_hand_shows_the_camera_its_palm_or_back(function, tool):
    # An open hand lying edge-on to the camera reads as a paddle to a hand detector.
    plan = _plan(function, tool, seed=0)
    eye = camera.demo_camera()[:3, 3]
    T_rest = plan.hands[0].track.T_world_from_grip[0]
    normal, view = T_rest[:2, 1], (T_rest[:3, 3] - eye)[:2]
    if np.linalg.norm(normal) < 1e-6:  # palm down over a knife lying flat: nothing to turn
        assert abs(T_rest[2, 1]) > 0.999
    else:
        assert abs(normal @ view) / np.linalg.norm(normal) / np.linalg.norm(view) > 0.99
    # Only turned about the vertical from the orientation it grasps in.
    R_grasp = plan.hands[0].track.T_world_from_grip[plan.keyframes["t_g"], :3, :3]
    assert np.allclose((T_rest[:3, :3] @ R_grasp.T)[:, 2], [0.0, 0.0, 1.0], atol=1e-9)


def test_the_steadying_arm_moves_off_a_rim_where_it_would_hide_the_right_hand():
    plan = _plan("brush", "brush", seed=2, second_hand=True)
    left, eye = plan.hands[1], plan.T_world_from_cam[:3, 3]
    target, T_target = plan.target, plan.T_target
    far_side = np.array([left.shoulder[0], T_target[1, 3] + 0.3, left.shoulder[2]])
    default = hand.rim_grip(T_target, assets.render_mesh(target).vertices, far_side)
    T = T_target @ default.T_obj_from_grip
    arm = hand.pose_hand(T, default.radius_m, 1.0, left.shoulder, right=False)
    # Points just behind the far side's forearm, seen from the camera: that rim would hide them.
    behind = eye + 1.05 * (0.5 * (arm.joints[0] + arm.elbow) - eye)
    joints = np.repeat(behind[None], 21, axis=0)
    assert hidden_by(arm.mesh, eye, joints).all()
    clear = _steadying_grip(
        T_target, target, left.shoulder, joints + np.array([0.0, 0.0, 2.0]), eye, left.skin_rgb
    )
    assert np.allclose(clear.T_obj_from_grip, default.T_obj_from_grip)  # nothing hidden: the far side
    moved = _steadying_grip(T_target, target, left.shoulder, joints, eye, left.skin_rgb)
    T_moved = T_target @ moved.T_obj_from_grip
    assert np.linalg.norm(T_moved[:3, 3] - T[:3, 3]) > 0.02
    assert np.linalg.norm(T_moved[:3, 3] - left.shoulder) <= STEADY_REACH_M
    away = (T_target[:3, 3] - eye)[:2]
    assert (T_moved[:3, 3] - T_target[:3, 3])[:2] @ away > 0  # on the rim's far half from the camera
    arm_moved = hand.pose_hand(T_moved, moved.radius_m, 1.0, left.shoulder, right=False)
    assert not hidden_by(arm_moved.mesh, eye, joints).any()
