"""The tool's points where its depth fails, lifted from its mask onto a plane just above the support."""

from __future__ import annotations

import numpy as np

from mftool.geometry import pinhole, se3, so3
from mftool.perception.footprint import FILL_HEIGHT_M, completed, fill_points, joined

K = np.array([[300.0, 0.0, 160.0], [0.0, 300.0, 120.0], [0.0, 0.0, 1.0]])
H, W = 240, 320


def _camera() -> np.ndarray:
    """T_cam_from_target of a camera 0.5 m back and 0.25 m up, looking at the origin (about 27 degrees down)."""
    eye = np.array([0.5, 0.0, 0.25])
    z = -eye / np.linalg.norm(eye)
    x = np.cross(z, np.array([0.0, 0.0, 1.0]))
    x /= np.linalg.norm(x)
    R_tgt_from_cam = np.stack([x, np.cross(z, x), z], axis=-1)
    return se3.inverse(se3.make(R_tgt_from_cam, eye))


def _bar_mask(T_cam_from_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A 2 cm wide bar lying on the support (z 0 to 1.6 cm) from x = -0.1 to 0.1 along y = 0: its mask
    (H, W) bool and its surface points (N, 3)."""
    g = np.meshgrid(np.linspace(-0.1, 0.1, 200), np.linspace(-0.01, 0.01, 20), indexing="ij")
    top = np.stack([g[0].ravel(), g[1].ravel(), np.full(g[0].size, 0.016)], axis=-1)
    uv = np.round(pinhole.project(K, se3.apply(T_cam_from_target, top))).astype(int)
    mask = np.zeros((H, W), bool)
    mask[uv[:, 1], uv[:, 0]] = True
    return mask, top


def test_a_bar_whose_depth_is_lost_is_lifted_onto_the_plane_above_the_support() -> None:
    T = _camera()
    mask, _ = _bar_mask(T)
    fill = fill_points(K, T, mask, np.zeros((H, W)), np.zeros((0, 3)), floor_m=0.0)
    assert len(fill) == mask.sum()
    np.testing.assert_allclose(fill[:, 2], FILL_HEIGHT_M, atol=1e-9)
    # On the bar's footprint, shifted along the view (here along x) by at most its top's height above the
    # plane over tan(27 degrees), 1.2 cm, and a pixel.
    assert fill[:, 0].min() > -0.12 and fill[:, 0].max() < 0.1
    assert np.abs(fill[:, 1]).max() < 0.02
    assert np.ptp(fill[:, 0]) > 0.18  # the whole bar, not a piece of it


def test_pixels_the_cloud_explains_or_whose_depth_sees_a_higher_surface_get_no_point() -> None:
    T = _camera()
    mask, top = _bar_mask(T)
    seen = top[top[:, 0] > 0]  # the cloud holds the bar's +x half
    out = completed(K, T, mask, np.zeros((H, W)), seen, floor_m=0.0)
    assert out[: len(seen)].tobytes() == seen.tobytes()  # the cloud first, unchanged
    lifted = out[len(seen) :]
    assert len(lifted) and lifted[:, 0].max() < 0.01  # only the -x half is lifted
    # A measured depth 10 cm in front of where the ray meets the plane: a tall surface, not a lying part.
    near = np.where(mask, 0.1, 0.0)
    assert len(fill_points(K, T, mask, near, np.zeros((0, 3)), floor_m=0.0)) == 0
    # The same image with the support 5 cm lower: the points move down with it, in the same order.
    low = fill_points(K, T, mask, np.zeros((H, W)), np.zeros((0, 3)), floor_m=-0.05)
    np.testing.assert_allclose(low[:, 2], FILL_HEIGHT_M - 0.05, atol=1e-9)


def test_a_ray_that_does_not_go_down_gives_no_point() -> None:
    T = se3.inverse(se3.make(so3.exp(np.array([-np.pi / 2, 0.0, 0.0])), np.array([0.0, 0.0, 0.2])))
    mask = np.zeros((H, W), bool)
    mask[:10, :] = True  # the image's top rows look above the horizon
    assert len(fill_points(K, T, mask, np.zeros((H, W)), np.zeros((0, 3)), floor_m=0.0)) == 0


def test_a_lifted_point_alone_behind_the_tool_does_not_join_its_cloud() -> None:
    cloud = np.stack([np.linspace(0.0, 0.1, 30), np.zeros(30), np.full(30, 0.02)], axis=-1)
    line = np.stack([np.linspace(-0.12, -0.004, 40), np.zeros(40), np.full(40, 0.01)], axis=-1)  # a handle
    alone = np.array([[0.3, 0.05, 0.01]])  # a ray over a tall part, lifted 20 cm behind it
    keep = joined(cloud, np.concatenate([line, alone]))
    assert keep[:40].all() and not keep[40]
