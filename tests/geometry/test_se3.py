import numpy as np

from mftool.geometry import se3, so3
from mftool.testing import assert_pose_close, random_pose


def test_inverse_composes_to_identity():
    rng = np.random.default_rng(0)
    for _ in range(10):
        T = random_pose(rng)
        assert_pose_close(T @ se3.inverse(T), np.eye(4), atol_m=1e-12, atol_deg=1e-9)


def test_pq_round_trip_and_apply():
    rng = np.random.default_rng(2)
    T = np.stack([random_pose(rng) for _ in range(4)])
    np.testing.assert_allclose(se3.from_pq(se3.to_pq(T)), T, atol=1e-12)
    p = rng.normal(size=3)
    np.testing.assert_allclose(se3.apply(T[0], p), (T[0] @ np.append(p, 1.0))[:3], atol=1e-12)
    np.testing.assert_allclose(se3.rotate(T[0], p), T[0][:3, :3] @ p, atol=1e-12)


def test_interpolate_endpoints_and_midpoint():
    rng = np.random.default_rng(3)
    A, B = random_pose(rng), random_pose(rng)
    assert_pose_close(se3.interpolate(A, B, 0.0), A, atol_m=1e-12, atol_deg=1e-7)
    assert_pose_close(se3.interpolate(A, B, 1.0), B, atol_m=1e-12, atol_deg=1e-7)
    M = se3.interpolate(A, B, 0.5)
    np.testing.assert_allclose(M[:3, 3], (A[:3, 3] + B[:3, 3]) / 2, atol=1e-12)


def test_gap_is_origin_distance_and_rotation_angle():
    A = se3.make(np.eye(3), [0.1, 0.0, 0.0])
    B = se3.make(so3.exp(np.array([0.0, 0.0, np.radians(30.0)])), [0.1, 0.03, 0.04])
    d, a = se3.gap(A, B)
    assert np.isclose(d, 0.05) and np.isclose(a, 30.0)
    assert se3.gap(B, B) == (0.0, 0.0)
