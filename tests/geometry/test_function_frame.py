import numpy as np
import pytest

from mftool.geometry import se3
from mftool.geometry.function_frame import function_frame
from mftool.testing import assert_pose_close, random_pose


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


def _straight_tool(rng: np.random.Generator, angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """K (3, 3) of a straight tool along +x whose grasp lies ``angle_deg`` off the line, and its side axis."""
    a = np.radians(angle_deg)
    p_func, p_center = np.array([0.12, 0.0, 0.0]), np.zeros(3)
    p_grasp = p_func + 0.2 * np.array([-np.cos(a), 0.0, np.sin(a)])
    return np.stack([p_func, p_grasp, p_center]), np.array([0.0, 1.0, 0.0])


def test_side_fallback_is_used_for_nearly_collinear_keypoints_and_says_so():
    K, side = _straight_tool(np.random.default_rng(0), 0.1)
    pi = function_frame(*K, side=side, min_angle_deg=2.0)
    assert pi.normal_source == "tool side axis"
    np.testing.assert_allclose(pi.n, [0, 1, 0], atol=1e-12)
    wide = function_frame(*_straight_tool(np.random.default_rng(0), 10.0)[0], side=side)
    assert wide.normal_source == "u x v"


def test_side_fallback_does_not_flip_under_a_tiny_perturbation():
    # u x v of collinear points turns anywhere round v: a 0.01 degree nudge of p_grasp either way flips it.
    K, side = _straight_tool(np.random.default_rng(1), 0.0)
    normals = []
    for nudge in (
        np.array([0, 0, 1.0]),
        np.array([0, 0, -1.0]),
        np.array([0, 1.0, 0]),
        np.array([0, -1.0, 0]),
    ):
        Kp = K.copy()
        Kp[1] = K[1] + 0.2 * np.radians(0.01) * nudge
        normals.append(function_frame(*Kp, side=side).n)
    assert min(float(n @ normals[0]) for n in normals) > 0.999999
    flip = [
        function_frame(K[0], K[1] + 1e-5 * d, K[2]).n for d in (np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))
    ]
    assert flip[0] @ flip[1] < -0.99  # the paper's n, for contrast


def test_side_fallback_is_covariant_under_rigid_motion():
    rng = np.random.default_rng(2)
    K, side = _straight_tool(rng, 0.05)
    for _ in range(5):
        T = random_pose(rng)
        a = function_frame(*K, side=side).transformed(T)
        b = function_frame(*se3.apply(T, K), side=se3.rotate(T, side))
        assert_pose_close(a.T, b.T, atol_m=1e-9, atol_deg=1e-7)
        assert b.normal_source == "tool side axis"


def test_batched_sources_per_frame():
    K0, side = _straight_tool(np.random.default_rng(3), 0.1)
    K1, _ = _straight_tool(np.random.default_rng(3), 20.0)
    pi = function_frame(
        np.stack([K0[0], K1[0]]), np.stack([K0[1], K1[1]]), np.stack([K0[2], K1[2]]), side=side
    )
    assert list(pi.normal_source) == ["tool side axis", "u x v"]


@pytest.mark.parametrize(
    ("moved", "names"),
    [(1, "p_func and p_grasp"), (2, "p_func and p_center"), (None, "p_grasp and p_center")],
)
def test_coinciding_points_are_named(moved, names):
    K = np.array([[0.1, 0, 0], [-0.1, 0.02, 0], [0.0, 0, 0]])
    if moved is None:
        K[1] = K[2]
    else:
        K[moved] = K[0]
    with pytest.raises(ValueError, match=names):
        function_frame(*K, side=np.array([0, 0, 1.0]))


def test_side_along_v_is_rejected():
    K, _ = _straight_tool(np.random.default_rng(4), 0.0)
    with pytest.raises(ValueError, match="parallel to v"):
        function_frame(*K, side=np.array([1.0, 0, 0]))
