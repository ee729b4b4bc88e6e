"""Trajectory warping (appendix C) and the Franka Hand grasp sampler of the plan stage."""

from __future__ import annotations

import numpy as np
import pytest

from mftool import robot
from mftool.geometry import pinhole, se3, so3
from mftool.stages.plan import GraspConfig, PlanInfeasible, WarpConfig, sample_grasps, warp
from mftool.stages.plan.grasp import Opening
from mftool.stages.plan.silhouette import View
from mftool.stages.plan.warp import align_angle, keyframe_turn, symmetry_turn


def _demo(n: int = 20) -> np.ndarray:
    s = np.linspace(0, 1, n)
    p = np.stack([0.3 * np.cos(s), 0.3 * np.sin(s), 0.1 + 0.05 * s], axis=1)
    return se3.make(so3.exp(np.stack([0 * s, 0.5 * s, s], axis=1)), p)


def test_warp_lands_the_function_keyframe_and_keeps_the_motion():
    T, t_f = _demo(), 12
    T_func = se3.make(so3.exp([0.1, 0, 0]), [0.02, -0.03, 0.12])
    out = warp(T, np.array([0.3, 0.0, 0.1]), T_func, t_f)
    np.testing.assert_allclose(out[t_f, :3, 3], T_func[:3, 3], atol=1e-12)
    np.testing.assert_allclose(out[:, :3, :3], T[:, :3, :3])  # rotations are the demo's
    np.testing.assert_allclose(np.diff(out[:, :3, 3], axis=0), np.diff(T[:, :3, 3], axis=0), atol=1e-12)


def test_warp_scale_scales_the_motion_about_the_keyframe():
    T, t_f = _demo(), 12
    out = warp(T, np.zeros(3), np.eye(4), t_f, WarpConfig(scale=0.5))
    np.testing.assert_allclose(
        out[:, :3, 3] - out[t_f, :3, 3], 0.5 * (T[:, :3, 3] - T[t_f, :3, 3]), atol=1e-12
    )


def test_align_rotation_turns_the_demo_start_towards_the_test_tool():
    T = _demo()
    q0 = so3.exp([0, 0, np.pi / 2]) @ T[0, :3, 3] + [0, 0, 0.07]  # a quarter turn round z, and higher
    assert align_angle(T[0, :3, 3], q0, "z") == pytest.approx(np.pi / 2)
    out = warp(T, q0, T[-1], len(T) - 1, WarpConfig(align_axis="z"))
    start = out[0, :3, 3] - out[-1, :3, 3]
    turned = so3.exp([0, 0, np.pi / 2]) @ (T[0, :3, 3] - T[-1, :3, 3])
    np.testing.assert_allclose(start, turned, atol=1e-12)
    np.testing.assert_allclose(out[:, :3, :3], so3.exp([0, 0, np.pi / 2]) @ T[:, :3, :3], atol=1e-12)


def test_symmetry_repositioning_turns_frames_and_points_alike():
    T = _demo()
    out = warp(T, np.zeros(3), np.eye(4), 5, WarpConfig(symmetry_deg=180.0))
    R = so3.exp([0, 0, np.pi])
    np.testing.assert_allclose(out[:, :3, :3], R @ T[:, :3, :3], atol=1e-12)
    np.testing.assert_allclose(out[:, :3, 3] - out[5, :3, 3], (T[:, :3, 3] - T[5, :3, 3]) @ R.T, atol=1e-12)


def _handle(
    radius: float = 0.012, length: float = 0.12, seen_from=(0.0, -1.0, 1.0), n: int = 3000
) -> np.ndarray:
    """The half of a horizontal cylinder (axis x, resting on the table z = 0) that a camera sees (None: all
    of it)."""
    rng = np.random.default_rng(0)
    phi, x = rng.uniform(0, 2 * np.pi, n), rng.uniform(-length / 2, length / 2, n)
    normal = np.stack([0 * phi, np.cos(phi), np.sin(phi)], axis=1)
    seen = normal @ np.asarray(seen_from) > 0 if seen_from is not None else np.ones(n, bool)
    return (np.stack([x, radius * np.cos(phi), radius + radius * np.sin(phi)], axis=1))[seen]


def _camera(
    eye: np.ndarray, at: np.ndarray, size=(480, 640), f: float = 900.0
) -> tuple[np.ndarray, np.ndarray]:
    """A pinhole camera at ``eye`` looking at ``at`` (base frame): K (3, 3), T_cam_from_base (4, 4)."""
    z = (at - eye) / np.linalg.norm(at - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T_base_from_cam = se3.make(np.stack([x, np.cross(z, x), z], axis=1), eye)
    K = np.array([[f, 0, size[1] / 2], [0, f, size[0] / 2], [0, 0, 1.0]])
    return K, se3.inverse(T_base_from_cam)


def _mask(K: np.ndarray, T_cam_from_base: np.ndarray, points: np.ndarray, size=(480, 640)) -> np.ndarray:
    """The pixels (H, W) the points (P, 3, base frame) project into."""
    uv = np.rint(pinhole.project(K, se3.apply(T_cam_from_base, points))).astype(int)
    mask = np.zeros(size, bool)
    mask[uv[:, 1], uv[:, 0]] = True
    return mask


def test_grasps_hold_the_handle_from_above_and_reject_collisions():
    handle = _handle()
    q_grasp = np.array([0.0, 0.0, 0.012])
    grasps = sample_grasps(handle, np.zeros((0, 3)), q_grasp, np.eye(4))
    best = grasps[0]
    assert not best.rejected and np.isfinite(best.score)
    assert best.T_frame_from_ee[2, 2] < -0.99  # straight down
    assert abs(best.T_frame_from_ee[:3, 0] @ [1.0, 0, 0]) > 0.99  # fingers close across the handle
    assert best.width_m == pytest.approx(0.024, abs=2e-3)
    # Opened wider on the way in than the window's outer edge, the window within libfranka's default.
    assert best.pregrasp_width_m > best.width_m + best.epsilon_outer_m
    assert 0 < best.epsilon_inner_m <= best.epsilon_outer_m <= robot.GRASP_EPSILON_M
    assert [g.score for g in grasps if not g.rejected] == sorted(
        (g.score for g in grasps if not g.rejected), reverse=True
    )
    # A few target points right where the best grasp's +y finger pad goes: that grasp, and every one whose
    # fingers pass there, is now rejected.
    pad = (best.pregrasp_width_m / 2 + robot.FINGER_THICKNESS_M / 2) * np.array([0.0, 1.0, 0.0])
    cluster = se3.apply(best.T_frame_from_ee, pad + np.random.default_rng(1).uniform(-0.002, 0.002, (10, 3)))
    blocked = sample_grasps(handle, cluster, q_grasp, np.eye(4))
    same = [g for g in blocked if np.allclose(g.T_frame_from_ee, best.T_frame_from_ee)]
    assert same and "through the target" in same[0].rejected
    assert sum("through the target" in g.rejected for g in blocked) > 1
    assert not any(np.allclose(g.T_frame_from_ee, best.T_frame_from_ee) for g in blocked if not g.rejected)


def test_a_section_wider_than_the_hand_is_not_held_across_it():
    r = 0.045
    grasps = sample_grasps(
        _handle(radius=r, seen_from=None, n=30000), np.zeros((0, 3)), np.array([0.0, 0.0, r]), np.eye(4)
    )
    assert any(f"the hand's {robot.HAND_OPENING_M[1] * 1000:g} mm" in g.rejected for g in grasps)
    # What is kept from above holds a chord near the top and opens as wide as the cylinder is between its
    # pads (within the grasp's window), not the 90 mm diameter.
    kept = [g for g in grasps if not g.rejected and g.T_frame_from_ee[2, 2] < -0.99]
    assert kept
    w, pad = robot.FINGER_WIDTH_M / 2, robot.PAD_LENGTH_M / 2
    box = np.stack(np.meshgrid(*(np.linspace(-h, h, n) for h, n in ((w, 11), (0.06, 481), (pad, 11)))), -1)
    box = box.reshape(-1, 3)
    for g in kept[:50]:
        q = se3.apply(g.T_frame_from_ee, box)
        inside = (q[:, 1] ** 2 + (q[:, 2] - r) ** 2 <= r**2) & (np.abs(q[:, 0]) <= 0.06)
        section = 2 * np.abs(box[inside, 1]).max()
        assert section < robot.HAND_OPENING_M[1] and section <= g.pregrasp_width_m
        assert g.width_m - g.epsilon_inner_m - 0.001 < section < g.width_m + g.epsilon_outer_m + 0.001


def test_fingertips_keep_above_the_table():
    # A handle lying on the table, thinner than the pads reach below its centre line: a grasp from the
    # side would put a fingertip into the table.
    grasps = sample_grasps(_handle(radius=0.004), np.zeros((0, 3)), np.array([0.0, 0.0, 0.004]), np.eye(4))
    kept = [g for g in grasps if not g.rejected]
    assert any("table" in g.rejected for g in grasps)
    tips = [se3.apply(g.T_frame_from_ee, [0, 0, robot.PAD_LENGTH_M / 2])[2] for g in kept]
    assert min(tips, default=1.0) > 0.0


def test_a_part_out_of_view_has_no_grasp():
    far = np.array([0.0, 0.0, 0.2])  # q_grasp 19 cm above a handle: what the human held is not in the points
    with pytest.raises(PlanInfeasible, match="not in view") as e:
        sample_grasps(_handle(), np.zeros((0, 3)), far, np.eye(4))
    assert e.value.constraint == "grasp"


def test_a_part_seen_by_a_few_points_has_no_grasp_and_says_so():
    # Two points near q_grasp, the rest of the tool beyond the held radius: no section can be fitted.
    points = np.array([[0.0, 0.0, 0.0], [0.004, 0.0, 0.0], [0.3, 0.0, 0.0], [0.31, 0.0, 0.0]])
    with pytest.raises(PlanInfeasible, match="barely in view") as e:
        sample_grasps(points, np.zeros((0, 3)), np.zeros(3), np.eye(4))
    assert e.value.constraint == "grasp"


def test_the_far_side_of_a_section_ends_where_the_tool_mask_ends():
    # A flat handle (34 x 12 mm) on the table, seen from the -y side: the far half of its top is missing
    # from the points, as a single view's edge filter leaves it. Without the view the section is taken as
    # symmetric about the seen ridge (too narrow); the mask's outline gives the far edge.
    rng = np.random.default_rng(2)
    x, y, z = rng.uniform(-0.06, 0.06, 20000), rng.uniform(-0.017, 0.017, 20000), rng.uniform(0, 0.012, 20000)
    solid = np.stack([x, y, z], axis=1)
    top = np.stack([x, y, np.full_like(x, 0.012)], axis=1)
    near = np.stack([x, np.full_like(x, -0.017), z], axis=1)
    seen = np.concatenate([top[y < 0.002], near])[::10]
    K, T_cam_from_base = _camera(np.array([0.0, -0.8, 0.5]), np.zeros(3))
    view = View(K, _mask(K, T_cam_from_base, np.concatenate([solid, top])), T_cam_from_base)
    q_grasp = np.array([0.0, 0.0, 0.006])
    blind = sample_grasps(seen, np.zeros((0, 3)), q_grasp, np.eye(4))[0]
    seeing = sample_grasps(seen, np.zeros((0, 3)), q_grasp, np.eye(4), view=view)[0]
    assert seeing.T_frame_from_ee[2, 2] < -0.99 and abs(seeing.T_frame_from_ee[1, 1]) > 0.99  # across y
    assert seeing.width_m == pytest.approx(0.034, abs=0.003)
    assert seeing.T_frame_from_ee[1, 3] == pytest.approx(0.0, abs=0.002)  # centred on the handle
    assert blind.width_m < 0.034 - 0.006


def test_symmetry_turn_turns_the_demo_about_the_vertical_only():
    T = _demo()
    t_f = 12
    twist = so3.exp(np.array([0.0, 0.0, 1.2]))
    tilt = so3.exp(np.array([0.3, 0.0, 0.0]))
    T_func = se3.make(tilt @ twist @ T[t_f, :3, :3], np.array([0.02, -0.01, 0.05]))  # swing after twist
    out = symmetry_turn(T, T_func, t_f)
    np.testing.assert_allclose(out[t_f, :3, 3], T_func[:3, 3], atol=1e-12)
    # Heights above the keyframe are kept (the tilt is left to the keyframe constraint), the rest turned.
    np.testing.assert_allclose(out[:, 2, 3] - out[t_f, 2, 3], T[:, 2, 3] - T[t_f, 2, 3], atol=1e-12)
    np.testing.assert_allclose(out[:, :3, :3], twist @ T[:, :3, :3], atol=1e-9)


def test_keyframe_turn_carries_aligns_attitude_to_every_frame_and_keeps_the_motion():
    # Align tilted the keyframe by 40 degrees (a mallet's face turned down where the demo hammer's frame
    # held it tilted): every frame turns with it in the tool's own frame, so each frame's rotation relative
    # to the keyframe stays the demo's; positions are not moved.
    T, t_f = _demo(), 12
    T_func = se3.make(T[t_f, :3, :3] @ so3.exp(np.array([0.0, np.radians(40.0), 0.0])), T[t_f, :3, 3])
    out = keyframe_turn(T, T_func, t_f)
    np.testing.assert_allclose(out[t_f], T_func, atol=1e-12)
    np.testing.assert_allclose(out[:, :3, 3], T[:, :3, 3])
    relative = np.einsum("nij,kj->nik", out[:, :3, :3], out[t_f, :3, :3])
    np.testing.assert_allclose(relative, np.einsum("nij,kj->nik", T[:, :3, :3], T[t_f, :3, :3]), atol=1e-12)
    # Without it, the frame three steps on would stand 40 degrees off its keyframe's turned attitude.
    off = so3.log(out[t_f + 3, :3, :3].T @ T[t_f + 3, :3, :3])
    assert np.degrees(np.linalg.norm(off)) == pytest.approx(40.0, abs=1e-6)


def test_the_far_edge_is_found_at_the_seen_tops_height_not_its_highest_noise():
    # The flat handle of the test above with 2 mm depth noise on its top: the highest noisy point stands
    # about 5 mm above the top, and a line across the handle there leaves the mask 2-3 times as far short
    # of the far edge (the camera is 32 degrees above the table).
    rng = np.random.default_rng(4)
    x, y, z = rng.uniform(-0.06, 0.06, 20000), rng.uniform(-0.017, 0.017, 20000), rng.uniform(0, 0.012, 20000)
    solid = np.stack([x, y, z], axis=1)
    top = np.stack([x, y, 0.012 + rng.normal(0.0, 0.002, len(x))], axis=1)
    near = np.stack([x, np.full_like(x, -0.017), z], axis=1)
    seen = np.concatenate([top[y < 0.002], near])[::10]
    K, T_cam_from_base = _camera(np.array([0.0, -0.8, 0.5]), np.zeros(3))
    view = View(
        K,
        _mask(K, T_cam_from_base, np.concatenate([solid, solid * [1, 1, 0] + [0, 0, 0.012]])),
        T_cam_from_base,
    )
    q_grasp = np.array([0.0, 0.0, 0.006])
    best = sample_grasps(seen, np.zeros((0, 3)), q_grasp, np.eye(4), view=view)[0]
    at_noise = sample_grasps(seen, np.zeros((0, 3)), q_grasp, np.eye(4), GraspConfig(top_m=1e-6), view)[0]
    assert best.width_m == pytest.approx(0.034, abs=0.003)
    assert at_noise.width_m < 0.034 - 0.004


def test_a_section_that_changes_along_the_pads_is_known_less_well():
    # Without a view, sampled from the points: on a uniform 24 mm handle the window is the points' grain;
    # where a 24 mm handle steps to 40 mm under the pads, the three measurements across them disagree and
    # the window widens (or the grasp is refused: more than libfranka's 5 mm either way).
    uniform = _handle(seen_from=None)
    thick = _handle(radius=0.02, seen_from=None)
    stepped = np.concatenate([uniform[uniform[:, 0] < 0.0], thick[thick[:, 0] >= 0.0]])
    config = GraspConfig(anchors=1)
    a = sample_grasps(uniform, np.zeros((0, 3)), np.array([0.0, 0.0, 0.024]), np.eye(4), config)
    b = sample_grasps(stepped, np.zeros((0, 3)), np.array([0.0, 0.0, 0.024]), np.eye(4), config)
    down = lambda gs: [g for g in gs if not g.rejected and g.T_frame_from_ee[2, 2] < -0.99]  # noqa: E731
    eps = [g.epsilon_inner_m for g in down(a)]
    assert eps and max(eps) < 0.002
    wide = [g for g in b if g.T_frame_from_ee[2, 2] < -0.99 and abs(g.T_frame_from_ee[0, 3]) < 0.005]
    assert wide and all(g.rejected or g.epsilon_inner_m > 0.003 for g in wide)


def test_a_carved_reach_widens_the_pregrasp_opening_up_to_the_hands_widest():
    opening = Opening.measured(np.full(3, 0.01), np.full(3, 0.001), np.full(3, 0.001), 0.003, 2.0)
    wider = opening.past(np.array([0.0, 0.02, 0.05]), 0.003)
    # A reach within the measured opening leaves it; 2 cm each way opens 4 cm and the clearance; a reach
    # past the hand opens it fully.
    assert wider.pregrasp_width_m[0] == pytest.approx(opening.pregrasp_width_m[0])
    assert wider.pregrasp_width_m[1] == pytest.approx(0.043)
    assert wider.pregrasp_width_m[2] == pytest.approx(robot.HAND_OPENING_M[1])
    assert np.array_equal(wider.width_m, opening.width_m)
