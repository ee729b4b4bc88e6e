"""Lifting a 2D hand into the camera frame with depth and its metric shape; its mask and its messages."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from mftool.backends.hand import NUM_JOINTS, Hand2D
from mftool.geometry import pinhole
from mftool.perception import hands

K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])


def _hand_shape() -> np.ndarray:
    """A flat-ish open right hand (21, 3), metres, wrist at the origin, fingers up (-y), centred."""
    pts = [np.zeros(3)]
    for f, x in enumerate([-0.045, -0.025, 0.0, 0.02, 0.038]):
        base = np.array([x * (0.6 if f == 0 else 1), -0.02 if f == 0 else -0.08, 0.01 * f])
        for k in range(4):
            pts.append(base + np.array([0.0 if f else -0.01 * k, -0.025 * k, 0.004 * k]))
    W = np.array(pts)
    return W - W.mean(0)


def _render(joints: np.ndarray, shape=(480, 640), background_m: float = 1.5, radius_m: float = 0.009):
    """Depth (H, W): each joint a disc at its depth, drawn far to near, over a flat background."""
    depth = np.full(shape, background_m)
    px = pinhole.project(K, joints)
    for j in np.argsort(-joints[:, 2]):
        r = max(round(radius_m * K[0, 0] / joints[j, 2]), 1)
        cv2.circle(depth, tuple(round(c) for c in px[j]), r, float(joints[j, 2]), -1)
    return depth, px


@pytest.fixture
def scene():
    rng = np.random.default_rng(3)
    W = _hand_shape()
    t = np.array([0.04, -0.02, 0.62])
    joints = W + t
    depth, px = _render(joints)
    # what a backend says: pixels within a pixel, a world shape within a few millimetres
    hand = Hand2D(px + rng.normal(0, 0.5, px.shape), W + rng.normal(0, 0.003, W.shape), 0.9, "right")
    return hand, depth, joints, rng


def test_lifting_with_clean_depth(scene):
    hand, depth, joints, _ = scene
    lifted, conf = hands.lift_hand(hand, depth, K)
    assert lifted.shape == (21, 3) and conf.shape == (21,)
    assert np.abs(lifted - joints).max() < 0.01
    np.testing.assert_allclose(conf, 0.9)


def test_lifting_with_missing_depth_and_a_fingertip_on_the_background(scene):
    hand, depth, joints, rng = scene
    depth = depth.copy()
    depth[rng.random(depth.shape) < 0.45] = 0.0  # 45 % invalid pixels
    u, v = np.round(hand.pixels[8]).astype(int)  # the index fingertip's pixel lands on the far background
    depth[v - 12 : v + 13, u - 12 : u + 13] = np.where(depth[v - 12 : v + 13, u - 12 : u + 13] > 0, 1.5, 0)
    u, v = np.round(hand.pixels[20]).astype(int)  # no depth at all around the little fingertip
    depth[v - 6 : v + 7, u - 6 : u + 7] = 0
    lifted, conf = hands.lift_hand(hand, depth, K)
    err = np.linalg.norm(lifted - joints, axis=1)
    assert err.max() < 0.015, err.round(3)
    assert conf[8] == pytest.approx(0.45) and conf[20] == pytest.approx(0.45)
    assert np.sum(np.isclose(conf, 0.9)) >= 17
    # every joint stays on its pixel's ray
    np.testing.assert_allclose(pinhole.project(K, lifted), hand.pixels, atol=1e-6)


def test_lifting_without_any_depth_gives_nan_and_zero_confidence(scene):
    hand, depth, _, _ = scene
    lifted, conf = hands.lift_hand(hand, np.zeros_like(depth), K)
    assert np.isnan(lifted).all() and (conf == 0).all()


def test_a_majority_on_the_wrong_surface_does_not_move_the_hand_off_its_joints(scene):
    hand, depth, joints, _ = scene
    depth = depth.copy()
    for j in (4, 8, 12, 16, 20, 3, 7):  # seven joints read the background
        u, v = np.round(hand.pixels[j]).astype(int)
        depth[v - 4 : v + 5, u - 4 : u + 5] = 1.5
    lifted, conf = hands.lift_hand(hand, depth, K)
    assert np.linalg.norm(lifted - joints, axis=1).max() < 0.015
    np.testing.assert_allclose(conf[[0, 5, 9, 13, 17]], 0.9)


def test_hand_mask_covers_the_skeleton_and_little_else(scene):
    hand, depth, _, _ = scene
    mask = hands.hand_mask(hand.pixels, depth.shape, radius_px=5)
    assert mask.shape == depth.shape and mask.dtype == bool
    u, v = np.round(hand.pixels).astype(int).T
    assert mask[v, u].all()
    cu, cv = np.round(hand.pixels[[0, 5, 9, 13, 17]].mean(0)).astype(int)
    assert mask[cv, cu]  # the palm is filled
    assert not mask[10, 10] and mask.sum() < 0.1 * mask.size
    with pytest.raises(ValueError, match="finite"):
        hands.hand_mask(np.full((21, 2), np.nan), depth.shape, 5)


def test_keypoints_message_and_backend_answer(scene):
    hand, depth, _, _ = scene
    h3 = hands.lifted(hand, depth, K)
    msg = hands.hand_keypoints(h3, t_ns=1_500_000_000, frame_index=7)
    assert msg.source == "mediapipe" and msg.handedness == "right" and msg.frame_id == "camera"
    assert msg.frame_index == 7 and msg.timestamp.seconds == 1 and msg.timestamp.nanos == 500_000_000
    assert len(msg.joints) == NUM_JOINTS and len(msg.pixels) == 42 and len(msg.confidence) == 21
    np.testing.assert_allclose([msg.joints[3].x, msg.joints[3].y, msg.joints[3].z], h3.joints[3], atol=1e-6)
    back3 = hands.from_hand_keypoints(msg)
    np.testing.assert_allclose(back3.joints, h3.joints, atol=1e-6)
    np.testing.assert_allclose(back3.pixels, h3.pixels, atol=1e-4)
    assert back3.source == "mediapipe" and back3.handedness == h3.handedness
    answer = hands.hands_answer([hand], t_ns=1_500_000_000, frame_index=7)
    assert answer.step == "hands" and answer.backend == "mediapipe"
    back = Hand2D.from_json(json.loads(answer.answer_json)[0])
    np.testing.assert_allclose(back.pixels, hand.pixels, atol=0.01)
    assert back.handedness == "right"
