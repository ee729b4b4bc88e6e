import numpy as np
import pytest

from mftool.geometry import se3, so3
from mftool.geometry.target_frame import largest_cluster, principal_axes, target_frame
from mftool.testing import random_pose


def _board(rng: np.random.Generator, n: int = 3000) -> np.ndarray:
    """The visible top and one side of a 30 x 20 x 2 cm board lying on z = 0, in its own frame."""
    top = np.column_stack([rng.uniform(-0.15, 0.15, n), rng.uniform(-0.1, 0.1, n), np.full(n, 0.02)])
    side = np.column_stack(
        [rng.uniform(-0.15, 0.15, n // 5), np.full(n // 5, -0.1), rng.uniform(0, 0.02, n // 5)]
    )
    return np.concatenate([top, side])


def test_principal_axes_are_orthonormal_and_ordered():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(500, 3)) * [0.3, 0.1, 0.01]
    _c, V, s = principal_axes(p)
    np.testing.assert_allclose(V.T @ V, np.eye(3), atol=1e-12)
    assert np.linalg.det(V) == pytest.approx(1.0)
    assert s[0] > s[1] > s[2]
    assert abs(V[:, 0] @ [1, 0, 0]) > 0.99


@pytest.mark.parametrize("snap_deg", [0.0, 15.0])
def test_table_target_frame_z_up_and_box_centre(snap_deg):
    rng = np.random.default_rng(1)
    T = random_pose(rng)
    p = se3.apply(T, _board(rng))
    up = se3.rotate(T, np.array([0, 0, 1.0]))
    T_f = target_frame(p, up, support_point=se3.apply(T, np.zeros(3)), snap_deg=snap_deg)
    np.testing.assert_allclose(T_f[:3, :3].T @ T_f[:3, :3], np.eye(3), atol=1e-9)
    assert np.linalg.det(T_f[:3, :3]) == pytest.approx(1.0)
    assert np.degrees(np.arccos(min(1.0, T_f[:3, 2] @ up))) < 2.0
    # The box reaches the support: the board's centre is 1 cm up.
    assert np.linalg.norm(T_f[:3, 3] - se3.apply(T, np.array([0, 0, 0.01]))) < 0.005


def test_wall_board_z_points_out_of_the_wall():
    rng = np.random.default_rng(2)
    R = so3.exp(np.array([np.pi / 2, 0, 0]))  # the board's z turned horizontal: -y, out of a wall at y = 0.02
    p = _board(rng) @ R.T
    normal = R @ [0, 0, 1.0]
    T_f = target_frame(p, normal * 3.0)
    assert T_f[:3, 2] @ normal > 0.999
    assert abs(T_f[2, 2]) < 1e-3


def test_normal_sign_picks_the_side_away_from_the_support():
    p = _board(np.random.default_rng(3))
    assert target_frame(p, [0, 0, 1.0])[2, 2] > 0.99
    assert target_frame(p, [0, 0, -1.0])[2, 2] < -0.99


def test_largest_cluster_drops_flying_pixels():
    rng = np.random.default_rng(4)
    body = rng.uniform(-0.03, 0.03, (2000, 3))
    streak = np.outer(np.linspace(0.06, 0.3, 20), [1.0, 0.3, 0.2])  # sparse points along a ray
    kept = largest_cluster(np.concatenate([body, streak]))
    assert len(kept) >= 1990 and np.abs(kept).max() < 0.05
