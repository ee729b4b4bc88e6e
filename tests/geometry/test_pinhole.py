"""The camera model: projection and back-projection round trips, with and without lens distortion."""

from __future__ import annotations

import numpy as np
import pytest

from mftool.geometry import pinhole

K = np.array([[605.9, 0.0, 639.6], [0.0, 605.7, 366.5], [0.0, 0.0, 1.0]])
#: An Azure Kinect colour camera's factory calibration (1280x720): rational_polynomial, 8 coefficients.
KINECT_D = [0.5305, -2.6585, 0.00065, -0.00025, 1.4792, 0.4078, -2.4815, 1.4110]
CAMERAS = {
    "pinhole": pinhole.Camera(K),
    "plumb_bob": pinhole.Camera(K, [0.12, -0.25, 0.001, -0.002, 0.09]),
    "rational_polynomial": pinhole.Camera(K, KINECT_D, "rational_polynomial"),
    "equidistant": pinhole.Camera(K, [0.05, -0.01, 0.002, -0.0005], "equidistant"),
}


def _pixels(rng: np.random.Generator, n: int = 500) -> np.ndarray:
    """Pixels (n, 2) over a 1280x720 image, its corners included."""
    uv = rng.uniform([0, 0], [1280, 720], size=(n, 2))
    return np.vstack([uv, [[0, 0], [1279, 0], [0, 719], [1279, 719]]])


@pytest.mark.parametrize("name", sorted(CAMERAS))
def test_pixels_back_projected_and_projected_again_land_within_a_hundredth_of_a_pixel(name):
    cam = CAMERAS[name]
    uv = _pixels(np.random.default_rng(0))
    z = np.random.default_rng(1).uniform(0.3, 3.0, len(uv))
    p = pinhole.backproject(cam, uv, z)
    np.testing.assert_allclose(p[:, 2], z)
    assert np.abs(pinhole.project(cam, p) - uv).max() < 0.01


@pytest.mark.parametrize("name", sorted(set(CAMERAS) - {"pinhole"}))
def test_distortion_moves_pixels_away_from_the_pinhole_ones(name):
    """The round trip above would also pass if distortion were ignored both ways; a corner pixel moves."""
    p = pinhole.backproject(CAMERAS["pinhole"], np.array([[0.0, 0.0]]), np.array([1.0]))
    assert np.abs(pinhole.project(CAMERAS[name], p) - [0.0, 0.0]).max() > 1.0


def test_a_bare_matrix_is_a_camera_without_distortion_and_keeps_the_batch_shape():
    p = np.random.default_rng(2).uniform([-0.5, -0.3, 0.5], [0.5, 0.3, 2.0], size=(4, 5, 3))
    for cam in (K, CAMERAS["pinhole"], pinhole.Camera(K, np.zeros(5))):
        uv = pinhole.project(cam, p)
        assert uv.shape == (4, 5, 2)
        np.testing.assert_allclose(uv[..., 0], K[0, 0] * p[..., 0] / p[..., 2] + K[0, 2])
    uv = pinhole.project(CAMERAS["rational_polynomial"], p)
    assert uv.shape == (4, 5, 2) and pinhole.project(CAMERAS["rational_polynomial"], p[:0]).shape == (0, 5, 2)


def test_depth_points_undistort_the_pixels_before_scaling_by_depth():
    cam = CAMERAS["rational_polynomial"]
    depth = np.zeros((720, 1280))
    depth[0, 0] = depth[360, 640] = 2.0
    pts, uv = pinhole.depth_points(cam, depth)
    assert uv.tolist() == [[0, 0], [640, 360]]
    np.testing.assert_allclose(pinhole.project(cam, pts), uv, atol=0.01)


def test_wrong_coefficient_count_or_model_is_refused():
    with pytest.raises(ValueError, match="takes 8 coefficients, found 5"):
        pinhole.Camera(K, [0.1, 0, 0, 0, 0], "rational_polynomial")
    with pytest.raises(ValueError, match="distortion model 'kannala'"):
        pinhole.Camera(K, [0.1], "kannala")
    assert not pinhole.Camera(K, [0.0] * 4, "kannala").distorted  # no coefficients: nothing to apply
