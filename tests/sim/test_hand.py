"""The capsule hand: a grip on the handle, closing fingers, 21 MANO joints, mirrored left hand."""

from __future__ import annotations

import numpy as np
import pytest

from mftool.geometry import se3
from mftool.sim import assets, hand


def _radial(joints: np.ndarray) -> np.ndarray:
    """Distance of joints (N, 3) in the grip frame from the rod axis (grip +x)."""
    return np.hypot(joints[:, 1], joints[:, 2])


def test_mano_joint_names():
    assert len(hand.JOINT_NAMES) == 21
    assert hand.JOINT_NAMES[:6] == ("wrist", "thumb1", "thumb2", "thumb3", "thumb4", "index1")
    assert hand.JOINT_NAMES[-1] == "pinky4"


@pytest.mark.parametrize("name", ["mug", "knife", "hammer"])
def test_grip_sits_on_the_handle_axis_under_p_grasp(name):
    tool = assets.build(name)
    grip = hand.tool_grip(tool)
    T = grip.T_obj_from_grip
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    p_grasp_g = se3.apply(se3.inverse(T), tool.keypoints["grasp"])
    # p_grasp lies at the rod radius on the palm side (+y of the grip; a hook's +y points into the loop,
    # p_grasp is on the bar's outside).
    side = 1.0 if grip.style == "power" else -1.0
    assert np.isclose(p_grasp_g[1], side * grip.radius_m, atol=1e-6) and abs(p_grasp_g[2]) < 1e-6
    # The index finger side (+x) points toward the function point.
    assert T[:3, 0] @ (tool.keypoints["function"] - tool.keypoints["grasp"]) > 0
    # The rod axis lies inside the handle part.
    assert assets.surface_distance(tool, T[:3, 3][None])[0] <= grip.radius_m + 1e-3


def test_fingers_close_round_the_rod_without_entering_it():
    r = 0.012
    open_, closed = hand.hand_joints(r, 0.0), hand.hand_joints(r, 1.0)
    tips = [4, 8, 12, 16, 20]
    assert np.all(_radial(closed[tips]) < _radial(open_[tips]))
    assert np.all(_radial(closed[5:]) >= r + 0.005)
    assert np.all(np.linalg.norm(closed[tips[1:]] - closed[[5, 9, 13, 17]], axis=1) < 0.06)


def test_pose_hand_places_joints_and_a_mesh_in_the_world():
    tool = assets.build("mug")
    grip = hand.tool_grip(tool)
    T_world_from_tool = se3.make(np.eye(3), [0.1, 0.0, 0.05])
    shoulder = np.array([-0.2, 0.6, 0.36])
    pose = hand.pose_hand(T_world_from_tool @ grip.T_obj_from_grip, grip.radius_m, 1.0, shoulder)
    assert pose.joints.shape == (21, 3)
    p_grasp = se3.apply(T_world_from_tool, tool.keypoints["grasp"])
    assert np.linalg.norm(pose.joints[[8, 12, 16]] - p_grasp, axis=1).max() < 0.07
    assert np.isclose(np.linalg.norm(pose.elbow - pose.joints[0]), 0.26)
    assert pose.mesh.vertices.max(axis=0)[1] >= shoulder[1]  # the upper arm reaches the shoulder
    assert len(pose.mesh.faces) == len(pose.mesh.face_rgb)


def test_left_hand_is_the_mirror_image():
    T = np.eye(4)
    right = hand.pose_hand(T, 0.01, 0.5, np.array([0.0, 0.0, -0.5]))
    left = hand.pose_hand(T, 0.01, 0.5, np.array([0.0, 0.0, -0.5]), right=False)
    assert np.allclose(left.joints, right.joints * [-1, 1, 1])


def test_rim_grip_holds_the_edge_facing_the_shoulder():
    bowl = assets.build("bowl")
    mesh = assets.render_mesh(bowl)
    T_world_from_bowl = se3.make(np.eye(3), [0.1, 0.0, 0.0])
    grip = hand.rim_grip(T_world_from_bowl, mesh.vertices, np.array([0.2, 0.6, 0.4]))
    c = grip.T_obj_from_grip[:3, 3]
    assert np.isclose(c[2], mesh.vertices[:, 2].max())
    assert c[1] > 0.05  # on the side toward the shoulder (+y)
    # The forearm leaves along -z of the grip: toward the shoulder.
    assert -grip.T_obj_from_grip[1, 2] > 0.9


@pytest.mark.parametrize("name", ["mug", "mug_squat", "mug_tall", "teapot"])
def test_a_loop_handle_is_hooked_by_fingers_through_the_loop_with_the_thumb_on_top(name):
    tool = assets.build(name)
    grip = hand.tool_grip(tool)
    assert grip.style == ("hook1" if name == "mug_squat" else "hook2")
    joints = se3.apply(grip.T_obj_from_grip, hand.hand_joints(grip.radius_m, 1.0, grip.style, grip.span_m))
    body = tool.part("body")
    q = se3.apply(se3.inverse(body.T_obj_from_part), joints)
    r_out = body.size[0]
    # No joint inside the body's wall (the thumb of the old wrap closed through it).
    assert np.all((np.hypot(q[:, 0], q[:, 1]) > r_out + 0.004) | (q[:, 2] > body.size[2]))
    # The hooked fingers' middle joints lie between the bar and the body, within the loop's height.
    n_in = 1 if grip.style == "hook1" else 2
    g = hand.hand_joints(grip.radius_m, 1.0, grip.style, grip.span_m)
    pip = g[[6 + 4 * k for k in range(n_in)]]
    assert np.all(np.abs(pip[:, 0]) < grip.span_m / 2) and np.all(pip[:, 1] > 0)
    # The thumb's tip rests on top of the handle, above the loop.
    assert g[4, 0] > grip.span_m / 2 + grip.radius_m
