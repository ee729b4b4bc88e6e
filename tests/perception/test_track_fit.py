"""track_fit.icp: geometric ICP lets a textured cylinder slide about its axis; coloured ICP holds it.
track_fit.depth_check: its slack judges a thin tool by the depth round each projected point."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from mftool.geometry import pinhole, se3, so3
from mftool.perception import track_fit as fit


def _cylinder(step_m: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """The camera-facing half of a 4 cm cylinder along x at 0.5 m, with stripes round it: points (N, 3) and
    colours (N, 3)."""
    a, x = np.meshgrid(np.linspace(np.pi, 2 * np.pi, 120), np.arange(-0.05, 0.05, step_m))
    a, x = a.ravel(), x.ravel()
    p = np.stack([x, 0.02 * np.cos(a), 0.5 + 0.02 * np.sin(a)], axis=-1)
    grey = 0.5 + 0.4 * np.sin(8 * a) * np.cos(60 * x)
    return p, np.repeat(grey[:, None], 3, axis=1)


def _model(points: np.ndarray, colours: np.ndarray) -> o3d.geometry.PointCloud:
    pc = fit.cloud(points, colours)
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(12))
    pc.orient_normals_towards_camera_location(np.zeros(3))
    return pc


def _turn_error(lambda_geometric: float) -> float:
    p, c = _cylinder()
    axis_point = np.array([0.0, 0.0, 0.5])
    R = so3.exp(np.array([np.radians(3.0), 0.0, 0.0]))  # 3 degrees about the cylinder's own axis
    M = se3.make(R, axis_point - R @ axis_point)
    seen = se3.apply(M, p)
    keep = np.abs(np.arctan2(seen[:, 2] - 0.5, seen[:, 1])) > np.radians(20)  # the frame's own view of it
    src = fit.cloud(seen[keep], c[keep])
    M_fit, fitness, _ = fit.icp(src, _model(p, c), np.eye(4), 0.01, 30, lambda_geometric)
    assert fitness > 0.9
    return float(np.degrees(so3.angle(M_fit[:3, :3], M[:3, :3])))


def test_coloured_icp_recovers_a_turn_the_geometry_cannot_see():
    assert _turn_error(1.0) > 2.5  # point-to-plane: every turn about the axis fits the surface
    assert _turn_error(0.9) < 0.1


def test_coloured_icp_without_colours_is_the_geometric_fit():
    p, _ = _cylinder()
    src, model = fit.cloud(p[::3]), _model(p, np.zeros_like(p))
    M0 = se3.make(np.eye(3), [0.003, 0.0, 0.0])
    a = fit.icp(src, model, M0, 0.01, 20, 0.9)
    b = fit.icp(src, model, M0, 0.01, 20, 1.0)
    np.testing.assert_array_equal(a[0], b[0])


def _strip_scene(offset_px: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A knife's spine seen edge-on: model points (N, 3) along a 1-pixel line at 0.5 m over a table at 0.8 m,
    and a depth image (H, W) m in which the spine lies ``offset_px`` pixels below where the model projects."""
    K = np.array([[500.0, 0.0, 80.0], [0.0, 500.0, 60.0], [0.0, 0.0, 1.0]])
    u = np.arange(30, 130)
    points = pinhole.backproject(K, np.stack([u, np.full_like(u, 60)], -1), np.full(len(u), 0.5))
    depth = np.full((120, 160), 0.8, np.float32)
    depth[60 + offset_px, 30:130] = 0.5
    return K, points, depth


@pytest.mark.parametrize("offset_px", [1, 2])
def test_depth_check_slack_forgives_a_thin_tool_a_pixel_off(offset_px):
    K, points, depth = _strip_scene(offset_px)
    exact = fit.depth_check(K, np.eye(4), points, depth, None, 0.01)
    assert exact.support == 0.0 and exact.contradiction == 1.0  # every point sees the table past it
    slack = fit.depth_check(K, np.eye(4), points, depth, None, 0.01, slack_px=2)
    assert slack.support == 1.0 and slack.contradiction == 0.0


def test_depth_check_slack_still_refuses_a_pose_beside_the_tool():
    K, points, depth = _strip_scene(6)
    slack = fit.depth_check(K, np.eye(4), points, depth, None, 0.01, slack_px=2)
    assert slack.support == 0.0 and slack.contradiction == 1.0
