"""The hand: a grip on the handle, closing fingers, 21 MANO joints, mirrored left hand, a closed skin mesh
round the joints with a per-demo skin tone."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mftool.geometry import se3, so3
from mftool.sim import assets, hand, skin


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
    # p_grasp lies at the rod radius on the palm side (+y of the grip); a pinch's fingers (+z) point from
    # the loop's bar into the loop, p_grasp is on the bar's outside.
    if grip.style == "pinch":
        assert np.isclose(p_grasp_g[2], -grip.radius_m, atol=1e-6) and abs(p_grasp_g[1]) < 1e-6
    else:
        assert np.isclose(p_grasp_g[1], grip.radius_m, atol=1e-6) and abs(p_grasp_g[2]) < 1e-6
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


@pytest.mark.parametrize("style", ["power", "hook2", "pinch"])
def test_an_open_hand_is_relaxed_its_fingers_curled_a_little_and_spread(style):
    open_, closed = hand.hand_joints(0.006, 0.0, style, 0.044), hand.hand_joints(0.006, 1.0, style, 0.044)
    mcp, tips = [5, 9, 13, 17], [8, 12, 16, 20]
    # Fanned: the fingertips lie farther apart along the knuckle line (+x) than the knuckles do.
    assert np.ptp(open_[tips, 0]) > np.ptp(open_[mcp, 0]) + 0.02
    assert np.ptp(closed[tips, 0]) < np.ptp(closed[mcp, 0]) + 0.005
    # Curled a little: each finger is bent toward the palm side (-y), not held straight.
    for k in range(4):
        a, b, tip = open_[mcp[k]], open_[mcp[k] + 1], open_[tips[k]]
        bend = np.degrees(np.arccos((b - a) @ (tip - b) / np.linalg.norm(b - a) / np.linalg.norm(tip - b)))
        assert 20 < bend < 70 and tip[1] < a[1]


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


def _no_joint_in_the_body(tool, T_obj_from_grip: np.ndarray, g: np.ndarray) -> None:
    body = tool.part("body")
    q = se3.apply(se3.inverse(body.T_obj_from_part), se3.apply(T_obj_from_grip, g))
    # No joint inside the body's wall (the thumb of the old wrap closed through it).
    assert np.all((np.hypot(q[:, 0], q[:, 1]) > body.size[0] + 0.004) | (q[:, 2] > body.size[2]))


@pytest.mark.parametrize("name", ["mug", "mug_squat", "mug_tall", "teapot"])
def test_a_loop_handle_is_pinched_the_index_finger_through_the_loop_the_thumb_beside_it(name):
    tool = assets.build(name)
    grip = hand.tool_grip(tool)
    assert grip.style == "pinch"
    g = hand.hand_joints(grip.radius_m, 1.0, grip.style, grip.span_m)
    _no_joint_in_the_body(tool, grip.T_obj_from_grip, g)
    # The index finger's middle joint lies between the bar and the body (+z), within the loop's height; the
    # fingers point at the body from outside the handle (the knuckles at -z).
    pip = g[6]
    assert abs(pip[0]) < grip.span_m / 2 and pip[2] > grip.radius_m
    assert np.all(g[[5, 9, 13, 17], 2] < -grip.radius_m)
    # The other fingers curl outside the bar (not through the loop); the thumb's tip rests on the handle's
    # side near the top of the loop, outside it.
    assert np.all(g[[10, 14, 18], 2] < 0)
    assert g[4, 0] > 0 and g[4, 2] < 0
    # Turned about the fingers as mftool.sim.demo turns it (back of the hand up), still clear of the body.
    for roll in (hand.PINCH_ROLL_RAD, hand.PINCH_TIPPED_ROLL_RAD):
        T = grip.T_obj_from_grip @ se3.make(so3.exp(np.array([0.0, 0.0, roll])), np.zeros(3))
        _no_joint_in_the_body(tool, T, g)


@pytest.mark.parametrize("style", ["hook1", "hook2"])
def test_a_hook_passes_fingers_through_the_loop_with_the_thumb_on_top(style):
    tool = assets.build("mug")
    grip = hand.tool_grip(tool)
    g = hand.hand_joints(grip.radius_m, 1.0, style, grip.span_m)
    # The hook's frame: +y from the bar into the loop (the pinch's +z), the fingers along +z.
    T_hook = grip.T_obj_from_grip @ se3.make(so3.exp(np.array([np.pi / 2, 0.0, 0.0])), np.zeros(3))
    _no_joint_in_the_body(tool, T_hook, g)
    n_in = 1 if style == "hook1" else 2
    pip = g[[6 + 4 * k for k in range(n_in)]]
    assert np.all(np.abs(pip[:, 0]) < grip.span_m / 2) and np.all(pip[:, 1] > 0)
    assert g[4, 0] > grip.span_m / 2 + grip.radius_m


def _edges_once_each_way(faces: np.ndarray) -> bool:
    """Every directed edge of ``faces`` (F, 3) appears once and its reverse once: closed, wound alike."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    keys = directed[:, 0].astype(np.int64) * (faces.max() + 1) + directed[:, 1]
    reverse = directed[:, 1].astype(np.int64) * (faces.max() + 1) + directed[:, 0]
    return len(np.unique(keys)) == len(keys) and set(keys.tolist()) == set(reverse.tolist())


def _signed_volume(v: np.ndarray, f: np.ndarray) -> float:
    return float(np.einsum("ij,ij->", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])) / 6)


@pytest.mark.parametrize("closure", [0.0, 1.0])
def test_skin_is_closed_wound_outward_and_within_its_face_budget(closure):
    joints = hand.hand_joints(0.012, closure)
    (v, f), rgb = skin.hand_mesh(
        joints, joints[0] + [0.0, 0.06, -0.25], skin.SKIN_RGB, (0.0085, 0.0088, 0.0083, 0.0075), 0.0095
    )
    assert _edges_once_each_way(f)
    assert 0 < _signed_volume(v, f) < 1.5e-3  # outward; under 1.5 litres of hand and forearm
    assert len(f) == len(rgb) < 3000
    pose = hand.pose_hand(np.eye(4), 0.012, closure, np.array([0.0, 0.4, -0.5]))
    assert len(pose.mesh.faces) < 4000  # with the sleeve: the mesh is rebuilt every frame


@pytest.mark.parametrize(("closure", "right"), [(0.0, True), (1.0, True), (0.6, False)])
def test_joints_lie_inside_the_skin_and_fingertips_on_it(closure, right):
    import open3d as o3d

    T = se3.make(so3.exp(np.array([0.3, -0.5, 0.2])), [0.1, -0.2, 0.3])
    pose = hand.pose_hand(T, 0.012, closure, np.array([0.0, 0.4, -0.5]), right=right)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(pose.mesh.vertices.astype(np.float32)),
        o3d.core.Tensor(pose.mesh.faces.astype(np.uint32)),
    )
    dirs = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if any(d)], dtype=float)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    tips = [4, 8, 12, 16, 20]
    inner = np.array([j for j in range(21) if j not in tips])
    origins = np.repeat(pose.joints[inner], len(dirs), axis=0)
    rays = np.hstack([origins, np.tile(dirs, (len(inner), 1))]).astype(np.float32)
    t_hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().reshape(len(inner), len(dirs))
    # From inside, every direction meets the skin, most of them within a finger's or the palm's half width.
    assert np.all(np.isfinite(t_hit)) and np.all(np.median(t_hit, axis=1) < 0.02)
    nearest = np.linalg.norm(pose.mesh.vertices[None] - pose.joints[tips][:, None], axis=2).min(axis=1)
    assert np.all(nearest < 1e-6)  # each fingertip's cap ends on its tip joint


def test_skin_tone_is_drawn_per_seed_and_deterministic():
    tones = np.array([skin.skin_tone(seed) for seed in range(40)])
    assert np.array_equal(tones, [skin.skin_tone(seed) for seed in range(40)])
    assert len({tuple(t) for t in tones}) >= 35
    lum = tones.mean(axis=1)
    palette = np.array(skin.SKIN_TONES_RGB).mean(axis=1)
    assert lum.max() - lum.min() > 0.6 * (palette.max() - palette.min())  # light to dark
    assert np.all(lum > palette.min() - 10) and np.all(lum < palette.max() + 10)
    assert np.all(tones[:, 0] >= tones[:, 1]) and np.all(tones[:, 1] >= tones[:, 2] - 5)  # skin: R > G > B


def test_skin_colour_follows_the_tone_and_is_lighter_on_the_palm():
    dark = (110, 74, 52)
    pose = hand.pose_hand(np.eye(4), 0.012, 0.0, np.array([0.0, 0.4, -0.5]), skin_rgb=dark)
    skin = pose.mesh.face_ir > 0.5  # the sleeve returns its grey, the skin a fixed infrared
    v, f = pose.mesh.vertices, pose.mesh.faces[skin]
    rgb = pose.mesh.face_rgb[skin].astype(float)
    normal = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    # Faces of the palm slab's two sides (grip frame: the back of the hand faces +y, the palm -y).
    centre = v[f].mean(axis=1)
    on_palm = (centre[:, 2] > -0.08) & (centre[:, 2] < -0.02) & (np.abs(centre[:, 0]) < 0.02)
    back, front = on_palm & (normal[:, 1] > 0.9), on_palm & (normal[:, 1] < -0.9)
    assert back.sum() > 5 and front.sum() > 5
    assert np.allclose(rgb[back].mean(axis=0), dark, atol=8)
    assert rgb[front].mean() > rgb[back].mean() + 15
    assert rgb.std(axis=0).min() > 2  # shading variation, not one flat colour
