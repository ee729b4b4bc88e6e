import numpy as np
import pytest

from mftool.geometry import se3
from mftool.geometry.function_frame import function_frame
from mftool.testing import random_pose


def test_frame_follows_appendix_b_definitions():
    p_func, p_grasp, p_center = np.array([0.1, 0, 0]), np.array([-0.1, 0.02, 0]), np.array([0.0, 0, 0])
    pi = function_frame(p_func, p_grasp, p_center)
    np.testing.assert_allclose(pi.origin, p_func)
    np.testing.assert_allclose(pi.v, [1, 0, 0])
    u = (p_grasp - p_func) / np.linalg.norm(p_grasp - p_func)
    np.testing.assert_allclose(pi.u, u)
    n = np.cross(u, pi.v)
    np.testing.assert_allclose(pi.n, n / np.linalg.norm(n))
    R = pi.R
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert pi.plane_distance(p_grasp) == pytest.approx(0.0, abs=1e-12)


def test_frame_is_equivariant_under_rigid_motion():
    rng = np.random.default_rng(4)
    K = rng.normal(size=(3, 3))
    T = random_pose(rng)
    a = function_frame(*K).transformed(T)
    b = function_frame(*se3.apply(T, K))
    np.testing.assert_allclose(a.T, b.T, atol=1e-12)


def test_batched_frames():
    rng = np.random.default_rng(5)
    K = rng.normal(size=(3, 6, 3))
    pi = function_frame(K[0], K[1], K[2])
    assert pi.T.shape == (6, 4, 4)


def test_collinear_keypoints_are_rejected():
    with pytest.raises(ValueError, match="collinear"):
        function_frame(np.array([1.0, 0, 0]), np.array([2.0, 0, 0]), np.zeros(3))
