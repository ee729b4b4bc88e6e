import numpy as np
import pytest

from mftool.errors import InputError
from mftool.geometry import se3
from mftool.perception.keypoints import (
    carry,
    center_point,
    contact_points,
    function_point,
    grasp_point,
    grip_frame,
)
from mftool.testing import random_pose


def _box(rng, lo, hi, n=2000):
    return rng.uniform(lo, hi, (n, 3))


def test_center_point_reaches_the_support():
    rng = np.random.default_rng(0)
    top = _box(rng, [-0.1, -0.02, 0.03], [0.1, 0.02, 0.03])  # only the top face is seen
    kp = center_point(top, up=(0, 0, 1), floor_m=0.0)
    np.testing.assert_allclose(kp.p, [0, 0, 0.015], atol=0.003)
    assert center_point(top).source == "bbox-pca"


def test_grasp_point_from_fingertips_and_fallback():
    rng = np.random.default_rng(1)
    handle = _box(rng, [-0.2, -0.01, 0.0], [-0.05, 0.01, 0.02])
    joints = np.tile([-0.15, 0.0, 0.06], (21, 1))
    joints[[4, 8, 12, 16, 20, 3, 7, 11, 15, 19]] = [-0.15, 0.0, 0.025]
    joints[[5, 6, 9, 10, 13, 14, 17, 18]] = [[-0.15, s, 0.01] for s in (0.02, -0.02) * 4]  # a fist round it
    kp = grasp_point(handle, joints, t_g=7)
    assert kp.source == "hand-keypoints" and np.linalg.norm(kp.p - [-0.15, 0, 0.01]) < 0.012
    # The held part was not seen at t_0 (only the blade's points): the grip's centre itself, less sure.
    blade = handle[handle[:, 0] > -0.12]
    hidden = grasp_point(blade, joints, t_g=7)
    assert hidden.source == "hand-centre" and hidden.confidence < kp.confidence
    np.testing.assert_allclose(hidden.p, [-0.15, 0.0, 0.01], atol=1e-9)
    touch = contact_points(handle, np.array([[-0.1, 0.0, 0.03]]), 0.015)
    assert len(touch) and np.linalg.norm(grasp_point(handle, None, touch).p[:2] - [-0.1, 0]) < 0.01
    with pytest.raises(InputError, match="t_g = 7"):
        grasp_point(handle, None, t_g=7)
    far = np.tile([-0.12, 0.0, 0.2], (21, 1))  # a hand 18 cm above the handle: the nearest tool point, unsure
    kp = grasp_point(handle, far, t_g=7)
    assert kp.source == "hand-nearest" and kp.confidence < 0.5 and abs(kp.p[0] + 0.12) < 0.01


def test_function_point_pour_is_the_lip_over_the_opening():
    rng = np.random.default_rng(2)
    bowl = _box(rng, [-0.05, -0.05, 0.0], [0.05, 0.05, 0.05])
    mug = _box(rng, [0.0, -0.03, 0.08], [0.1, 0.03, 0.12])  # tilted over, its lip at x = 0
    kp = function_point("pour", mug, bowl)
    assert kp.source == "pour-opening" and np.linalg.norm(kp.p - [0.0, 0.0, 0.08]) < 0.01


@pytest.mark.parametrize("function", ["cut", "brush", "scoop", "pound"])
def test_function_point_contact_region(function):
    rng = np.random.default_rng(3)
    block = _box(rng, [-0.04, -0.03, 0.0], [0.04, 0.03, 0.04])
    tool = _box(rng, [-0.1, -0.001, 0.036], [0.1, 0.001, 0.07])  # an edge 4 mm into the block's top
    kp = function_point(function, tool, block)
    assert kp.p[2] < 0.045 and abs(kp.p[0]) < 0.02


def test_carry_follows_the_motion():
    rng = np.random.default_rng(4)
    M = np.stack([np.eye(4), *(random_pose(rng) for _ in range(4))])
    p = rng.normal(size=3)
    track = carry(p, M, 2)
    np.testing.assert_allclose(track[2], p, atol=1e-12)
    np.testing.assert_allclose(track[0], se3.apply(se3.inverse(M[2]), p), atol=1e-12)


@pytest.mark.parametrize("function", ["cut", "brush", "pound"])
def test_function_point_is_the_middle_of_the_contact_part_not_where_it_was_seen_best(function):
    """A blade 12 cm long pressed 2 mm into a board, its lowest points seen mostly near one end (the hand or
    the view hides the rest): the function point is the middle of the part that meets the board, at the
    contact's height, where the centroid of the seen contact points lies near the well-seen end."""
    rng = np.random.default_rng(4)
    board = _box(rng, [-0.1, -0.1, -0.02], [0.1, 0.1, 0.0])
    edge = np.concatenate(
        [
            _box(rng, [-0.06, 0, -0.002], [0.06, 0, 0.001], 40),
            _box(rng, [0.03, 0, -0.002], [0.06, 0, 0.001], 400),
        ]
    )
    blade = _box(rng, [-0.06, 0.0, 0.001], [0.06, 0.0, 0.025], 800)
    kp = function_point(function, np.concatenate([edge, blade]), board)
    assert kp.source == "contact-footprint"
    np.testing.assert_allclose(kp.p, [0.0, 0.0, -0.002], atol=0.004)
    assert edge[:, 0].mean() > 0.03  # the seen contact points' centre: 3 cm or more off


def test_grip_frame_waits_for_the_hand_to_close():
    handle = np.stack([np.linspace(-0.2, -0.05, 50), np.zeros(50), np.zeros(50)], axis=-1)
    times = np.arange(30) / 15.0
    hands = [None] * 30
    for t in range(10, 30):  # the grip's centre comes down onto the handle until frame 15, then holds
        hands[t] = np.tile([-0.12, 0.0, max(0.005, 0.035 - 0.006 * (t - 10))], (21, 1))
    at = lambda t: handle  # noqa: E731
    assert grip_frame(10, 25, times, hands, at, window_s=0.5) == 15
    assert grip_frame(10, 25, times, hands, at, window_s=0.25) == 13  # no later than the window
    assert grip_frame(10, 14, times, hands, at, window_s=0.5) == 13  # and before t_f
    assert grip_frame(3, 25, times, hands, at, window_s=0.2) == 3  # no hand in the window: t_g itself
    # A hand that does not close on the seen points in the window (2.9 cm off at frame 11): t_g too.
    assert grip_frame(6, 25, times, hands, at, window_s=0.35) == 6
