"""ToolTracker on a synthetic textured box moved by a known rigid motion over a textured table."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mftool.errors import InputError
from mftool.geometry import pinhole, se3, so3
from mftool.perception.track import ToolTracker, TrackConfig
from mftool.perception.track_scene import SceneChange

H, W = 240, 320
K = np.array([[400.0, 0.0, 160.0], [0.0, 400.0, 120.0], [0.0, 0.0, 1.0]])
TABLE_Z_M = 0.70


def _texture(p: np.ndarray) -> np.ndarray:
    """A checkerboard of 1 cm squares with a smooth tint, as grey levels (N,) uint8 of points ``p`` (N, 3)."""
    q = np.floor(p / 0.01).astype(int)
    checker = (q.sum(axis=1) % 2) * 120 + 60
    tint = 40 * np.sin(p[:, 0] * 150) * np.cos(p[:, 1] * 110)
    return np.clip(checker + tint, 0, 255).astype(np.uint8)


def _box_points(size=(0.10, 0.06, 0.04), step=0.001) -> np.ndarray:
    """The surface of a box resting on the table (bottom face left out), in the camera frame (N, 3)."""
    sx, sy, sz = size
    xs, ys, zs = (np.arange(-s / 2, s / 2 + 1e-9, step) for s in (sx, sy, sz))
    top = np.stack(np.meshgrid(xs, ys, [-sz / 2]), -1).reshape(-1, 3)
    side_x = np.concatenate(
        [np.stack(np.meshgrid([x], ys, zs), -1).reshape(-1, 3) for x in (-sx / 2, sx / 2)]
    )
    side_y = np.concatenate(
        [np.stack(np.meshgrid(xs, [y], zs), -1).reshape(-1, 3) for y in (-sy / 2, sy / 2)]
    )
    return np.concatenate([top, side_x, side_y]) + np.array([0.0, 0.0, TABLE_Z_M - sz / 2])


def _render(points: np.ndarray, grey: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RGB (H, W, 3), depth (H, W) m and the object's mask (H, W) of ``points`` over the table (z-buffered splat)."""
    v, u = np.mgrid[0:H, 0:W]
    table = pinhole.backproject(K, np.stack([u, v], -1).reshape(-1, 2), np.full(H * W, TABLE_Z_M))
    rgb = np.repeat(((_texture(table * [1.3, 1.3, 1]) // 2) + 100).reshape(H, W, 1), 3, axis=2)
    depth = np.full((H, W), TABLE_Z_M, np.float32)
    mask = np.zeros((H, W), bool)
    uv = np.round(pinhole.project(K, points)).astype(int)
    ok = (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H)
    order = np.argsort(-points[ok, 2])  # far first: the nearest point is written last
    uv, z, g = uv[ok][order], points[ok, 2][order], grey[ok][order]
    nearer = z < depth[uv[:, 1], uv[:, 0]]
    uv, z, g = uv[nearer], z[nearer], g[nearer]
    depth[uv[:, 1], uv[:, 0]] = z
    rgb[uv[:, 1], uv[:, 0]] = g[:, None]
    mask[uv[:, 1], uv[:, 0]] = True
    return cv2.GaussianBlur(rgb, (0, 0), 1.0), depth, mask  # a camera's optics soften the texture's edges


def _motion(i: int, centre: np.ndarray) -> np.ndarray:
    """The box's motion M_i (4, 4) in the camera frame: lifted, slid and turned about its centre."""
    R = so3.exp(np.radians([1.5 * i, 1.0 * i, 2.0 * i]))
    t = np.array([0.002 * i, -0.001 * i, -0.003 * i])
    return se3.make(np.eye(3), centre + t) @ se3.make(R, np.zeros(3)) @ se3.make(np.eye(3), -centre)


def _video(n: int, blank: tuple[int, ...] = ()):
    box = _box_points()
    grey = _texture(box - box.mean(axis=0))
    centre = box.mean(axis=0)
    frames = []
    for i in range(n):
        M = _motion(i, centre)
        rgb, depth, mask = _render(se3.apply(M, box), grey)
        if i in blank:  # the camera saw nothing: black frame, no depth
            rgb, depth = np.zeros_like(rgb), np.zeros_like(depth)
        rng = np.random.default_rng(i)
        depth = np.where(depth > 0, depth + rng.normal(0, 0.001, depth.shape), 0).astype(np.float32)
        frames.append((rgb, depth, mask, M))
    return frames, centre


def _errors(steps, frames, centre):
    rot = [np.degrees(so3.angle(s.M[:3, :3], f[3][:3, :3])) for s, f in zip(steps, frames, strict=True)]
    trans = [
        np.linalg.norm(se3.apply(s.M, centre) - se3.apply(f[3], centre))
        for s, f in zip(steps, frames, strict=True)
    ]
    return np.array(rot), np.array(trans)


@pytest.fixture(scope="module")
def video():
    return _video(12, blank=())


#: Geometric ICP (the default), and coloured ICP: on this box, whose faces pin its pose, the photometric term of
#: the hard-edged checkerboard costs up to 3 degrees (it earns its place on tools the geometry lets slide:
#: test_track_fit, bench/track.py).
ICP = pytest.mark.parametrize(("lambda_geometric", "max_deg"), [(1.0, 2.0), (0.9, 3.5)])


@ICP
def test_tracks_a_known_rigid_motion(video, lambda_geometric, max_deg):
    frames, centre = video
    rgb0, depth0, mask0, _ = frames[0]
    tracker = ToolTracker(K, rgb0, depth0, mask0, TrackConfig(icp_lambda_geometric=lambda_geometric))
    assert tracker.model_points.shape[1] == 3 and len(tracker.model_points) > 1000
    for rgb, depth, _, _ in frames[1:]:
        tracker.update(rgb, depth)
    steps = tracker.finish()
    assert [s.status for s in steps] == ["reference"] + ["tracked"] * (len(frames) - 1)
    rot, trans = _errors(steps, frames, centre)
    assert rot.max() < max_deg and trans.max() < 0.005, (rot, trans)
    # The tracked mask covers the box where it really is.
    last_mask = frames[-1][2]
    iou = np.count_nonzero(steps[-1].mask & last_mask) / np.count_nonzero(steps[-1].mask | last_mask)
    assert iou > 0.7
    assert all(s.mask.shape == (H, W) for s in steps)


def test_blank_frames_are_bridged_by_interpolation():
    frames, centre = _video(10, blank=(4, 5))
    rgb0, depth0, mask0, _ = frames[0]
    tracker = ToolTracker(K, rgb0, depth0, mask0, TrackConfig())
    for rgb, depth, _, _ in frames[1:]:
        tracker.update(rgb, depth)
    steps = tracker.finish()
    assert [s.frame_index for s in steps if s.status == "bridged"] == [4, 5]
    assert all("interpolated" in s.note for s in steps if s.status == "bridged")
    rot, trans = _errors(steps, frames, centre)
    assert rot.max() < 3.0 and trans.max() < 0.008, (rot, trans)


def test_exclude_hides_the_hand_from_the_mask(video):
    frames, _ = video
    rgb0, depth0, mask0, _ = frames[0]
    tracker = ToolTracker(K, rgb0, depth0, mask0)
    hand = np.zeros((H, W), bool)
    hand[:, : W // 2] = True
    step = tracker.update(frames[1][0], frames[1][1], hand)
    assert not (step.mask & hand).any()


def test_a_mask_without_depth_is_refused():
    rgb = np.zeros((H, W, 3), np.uint8)
    with pytest.raises(InputError, match="pixels with depth"):
        ToolTracker(K, rgb, np.zeros((H, W), np.float32), np.ones((H, W), bool))


def _hand_joints(M: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """21 joints rigidly attached to the box (a hand holding it): spread over its top, 1 cm above it."""
    rng = np.random.default_rng(7)
    offsets = rng.uniform([-0.04, -0.025, -0.03], [0.04, 0.025, -0.03], (21, 3))
    return se3.apply(M, centre + offsets)


def test_the_holding_hand_carries_the_tool_through_frames_it_hides():
    frames, centre = _video(10)
    rgb0, depth0, mask0, _ = frames[0]
    hidden = (5, 6, 7)
    results = {}
    for with_hand in (False, True):
        tracker = ToolTracker(K, rgb0, depth0, mask0)
        for i, (rgb, depth, _, M) in enumerate(frames[1:], start=1):
            # The hand covers the whole box on the hidden frames: no depth and no features to go by.
            excl = np.ones((H, W), bool) if i in hidden else None
            tracker.update(rgb, depth, excl, hand=_hand_joints(M, centre) if with_hand else None)
        results[with_hand] = tracker.finish()
    without, held = results[False], results[True]
    assert [s.frame_index for s in without if s.status == "bridged"] == list(hidden)
    assert all(held[i].status == "tracked" and "hand" in held[i].note for i in hidden), [
        held[i].note for i in hidden
    ]
    rot, trans = _errors(held, frames, centre)
    assert rot.max() < 3.0 and trans.max() < 0.008, (rot, trans)


def test_a_still_tool_keeps_its_pose_exactly():
    box = _box_points()
    grey = _texture(box - box.mean(axis=0))
    centre = box.mean(axis=0)
    frames = []
    for i in range(8):
        M = _motion(max(i - 4, 0), centre)  # still for frames 0-4, then moving
        rgb, depth, mask = _render(se3.apply(M, box), grey)
        depth = (depth + np.random.default_rng(i).normal(0, 0.001, depth.shape)).astype(np.float32)
        frames.append((rgb, depth, mask, M))
    tracker = ToolTracker(K, frames[0][0], frames[0][1], frames[0][2])
    for rgb, depth, _, _ in frames[1:]:
        tracker.update(rgb, depth)
    steps = tracker.finish()
    for s in steps[1:5]:
        assert np.array_equal(s.M, np.eye(4)) and s.note == "still", s.note
    assert all(s.note != "still" for s in steps[6:])
    rot, trans = _errors(steps, frames, centre)
    assert rot.max() < 2.0 and trans.max() < 0.005, (rot, trans)


def test_the_unchanged_scene_is_static_and_the_moved_tool_foreground():
    depth0 = np.full((H, W), TABLE_Z_M, np.float32)
    tool0 = np.zeros((H, W), bool)
    tool0[100:120, 100:140] = True
    depth0[tool0] = TABLE_Z_M - 0.04
    scene = SceneChange(depth0, tool0, 0.01, 2)
    depth = depth0.copy()
    depth[tool0] = TABLE_Z_M  # the tool was lifted off: the table shows where it lay
    depth[20:40, 20:60] = TABLE_Z_M - 0.10  # ... and is held up here
    static, fg = scene.static(depth), scene.foreground(depth)
    assert static[200, 300] and not fg[200, 300]  # the table
    assert fg[30, 40] and not static[30, 40]  # the moved tool
    assert not fg[110, 120] and not static[110, 120]  # where it lay: neither (no evidence for a pose there)
    depth[tool0] = TABLE_Z_M - 0.04  # put back
    assert scene.foreground(depth)[110, 120]


def test_tracks_left_on_the_background_do_not_hold_a_moving_tool(video):
    frames, centre = video
    rgb0, depth0, mask0, _ = frames[0]
    tracker = ToolTracker(K, rgb0, depth0, mask0)
    # Features wrongly seeded on the table all round the box (as from a wrong pose): they do not move.
    table = np.zeros((H, W), bool)
    table[20:220, 20:300] = True
    table &= ~cv2.dilate(mask0.astype(np.uint8), np.ones((31, 31), np.uint8)).astype(bool)
    tracker._tracks.seed(cv2.cvtColor(rgb0, cv2.COLOR_RGB2GRAY), depth0, table, np.eye(4))
    tracker._tracks.keep(np.arange(len(tracker._tracks)) >= 0)
    for rgb, depth, _, _ in frames[1:6]:
        step = tracker.update(rgb, depth)
        assert step.note != "still", step.note
    rot, trans = _errors(tracker.finish(), frames[:6], centre)
    assert rot.max() < 2.0 and trans.max() < 0.005, (rot, trans)


def test_lost_frames_are_carried_by_the_holding_hand():
    frames, centre = _video(10, blank=(5, 6, 7))  # the camera saw nothing: no depth, no features
    rgb0, depth0, mask0, _ = frames[0]
    tracker = ToolTracker(K, rgb0, depth0, mask0)
    for rgb, depth, _, M in frames[1:]:
        tracker.update(rgb, depth, hand=_hand_joints(M, centre))
    steps = tracker.finish()
    bridged = [s for s in steps if s.status == "bridged"]
    assert [s.frame_index for s in bridged] == [5, 6, 7]
    assert all("carried by the holding hand" in s.note for s in bridged), [s.note for s in bridged]
    rot, trans = _errors(steps, frames, centre)
    assert rot.max() < 3.0 and trans.max() < 0.008, (rot, trans)


def test_a_change_of_hand_is_not_a_motion():
    # The box rests; the hand passed as nearest turns from the right one over it to a left one (here a copy
    # turned 180 degrees: a left palm fits a right one so turned) while the box is hidden (frames 5-7: the hand
    # covers it, and the camera sees nothing to track features by).
    frames, centre = _video(1)
    rgb0, depth0, mask0, _ = frames[0]
    right = _hand_joints(np.eye(4), centre)
    flip = se3.make(np.eye(3), centre) @ se3.make(so3.exp([np.pi, 0, 0]), np.zeros(3))
    left = se3.apply(flip @ se3.make(np.eye(3), -centre), right)
    worst = {}
    for sides in (False, True):
        tracker = ToolTracker(K, rgb0, depth0, mask0)
        for i in range(1, 10):
            hidden = i in (5, 6, 7)
            hand, side = (left, "left") if hidden else (right, "right")
            tracker.update(
                np.zeros_like(rgb0) if hidden else rgb0,
                depth0,
                np.ones((H, W), bool) if hidden else None,
                hand=hand,
                hand_side=side if sides else None,
            )
        worst[sides] = max(np.degrees(so3.angle(s.M[:3, :3], np.eye(3))) for s in tracker.finish())
    assert worst[False] > 90.0  # without handedness the switch reads as the box turning over
    assert worst[True] < 1.0, worst


def test_a_hand_reaching_over_a_resting_tool_does_not_move_it():
    # The textured box rests while a hand sweeps 1 cm a frame along it, over its top: its still tracks say it
    # did not move, however far the palm goes.
    frames, centre = _video(1)
    rgb0, depth0, mask0, _ = frames[0]
    tracker = ToolTracker(K, rgb0, depth0, mask0)
    for i in range(1, 8):
        depth = (depth0 + np.random.default_rng(i).normal(0, 0.001, depth0.shape)).astype(np.float32)
        hand = _hand_joints(se3.make(np.eye(3), [0.01 * i - 0.04, 0.0, -0.01]), centre)
        tracker.update(rgb0, depth, hand=hand, hand_side="right")
    steps = tracker.finish()
    assert all(s.note == "still" and np.array_equal(s.M, np.eye(4)) for s in steps[1:]), [
        s.note for s in steps
    ]


def test_the_support_is_left_out_where_the_frame_shows_it_under_a_depth_drift(video):
    # The whole image 8 mm nearer than at frame 0 (a time-of-flight camera's drift, or a frame-0 plane fitted
    # 8 mm low): measured from the frame-0 plane the table stands 8 mm out, past the 6 mm clearance, and ICP
    # took it for the tool; measured from the support the frame shows, it is left out and the box kept.
    frames, _ = video
    rgb0, depth0, mask0, _ = frames[0]
    tracker = ToolTracker(K, rgb0, depth0, mask0)
    depth = np.where(depth0 > 0, depth0 - 0.008, 0).astype(np.float32)
    table, _ = pinhole.depth_points(
        K, depth, ~cv2.dilate(mask0.astype(np.uint8), np.ones((9, 9))).astype(bool)
    )
    box, _ = pinhole.depth_points(K, depth, cv2.erode(mask0.astype(np.uint8), np.ones((5, 5))).astype(bool))
    static = tracker._scene.static(depth)
    assert not tracker._off_support(table, depth, static).any()
    assert tracker._off_support(box, depth, static).mean() > 0.95


def _bar_video(n_still: int, n: int):
    """A thin uniform bar (a knife's blade: 20 x 2 x 0.4 cm, no texture to track) resting on the table for
    ``n_still`` frames, then slid 1.5 cm sideways, lifted 0.5 cm and turned 3 degrees a frame; and the joints of
    a hand sweeping 1 cm a frame over it, 1 cm above, from frame 1."""
    bar = _box_points(size=(0.20, 0.02, 0.004), step=0.001)
    grey = np.full(len(bar), 230, np.uint8)
    centre = bar.mean(axis=0)
    frames, hands = [], []
    for i in range(n):
        k = max(i - n_still, 0)
        M = se3.make(so3.exp(np.radians([0.0, 3.0 * k, 0.0])), np.zeros(3))
        M = (
            se3.make(np.eye(3), centre + np.array([0.0, 0.015 * k, -0.005 * k]))
            @ M
            @ se3.make(np.eye(3), -centre)
        )
        rgb, depth, mask = _render(se3.apply(M, bar), grey)
        depth = (depth + np.random.default_rng(i).normal(0, 0.001, depth.shape)).astype(np.float32)
        frames.append((rgb, depth, mask, M))
        hands.append(_hand_joints(se3.make(np.eye(3), [0.01 * i - 0.05, 0.0, -0.01]), centre))
    return frames, hands, centre


@pytest.mark.parametrize("rest_share", [TrackConfig().rest_share, 1.01])
def test_a_textureless_tool_at_rest_under_a_sweeping_hand_keeps_its_pose(rest_share):
    # No tracks say the bar is still (features_max 0: none, as on a textureless knife under a hand), and any pose
    # nearby fits the flat table's depth: its frame-0 view, unchanged, says it still lies there (rest_share
    # 1.01: never, and the hand drags it along).
    frames, hands, centre = _bar_video(6, 6)
    rgb0, depth0, mask0, _ = frames[0]
    tracker = ToolTracker(K, rgb0, depth0, mask0, TrackConfig(rest_share=rest_share, features_max=0))
    for (rgb, depth, _, _), hand in zip(frames[1:], hands[1:], strict=True):
        tracker.update(rgb, depth, hand=hand, hand_side="right")
    steps = tracker.finish()
    at_rest = [np.array_equal(s.M, np.eye(4)) and s.note.startswith("at rest") for s in steps[1:]]
    assert all(at_rest) == (rest_share <= 1.0), [s.note for s in steps]
    rot, trans = _errors(steps, frames, centre)
    assert (rot.max() < 0.1 and trans.max() < 0.001) == (rest_share <= 1.0), (rot, trans)


def test_an_unchanged_view_of_the_tool_says_it_rests_a_lifted_one_not():
    frames, _, _ = _bar_video(2, 4)
    rgb0, depth0, mask0, _ = frames[0]
    scene = SceneChange(depth0, mask0, 0.01, 2, rgb0)
    assert scene.unchanged(frames[1][0], frames[1][1], None, 25, 0.15) == pytest.approx(1.0)
    assert scene.unchanged(frames[3][0], frames[3][1], None, 25, 0.15) < 0.3  # lifted: the table shows
    hand = np.ones((H, W), bool)
    assert scene.unchanged(frames[1][0], frames[1][1], hand, 25, 0.15) is None  # hidden: nothing to say
    assert SceneChange(depth0, mask0, 0.01, 2).unchanged(rgb0, depth0, None, 25, 0.15) is None
