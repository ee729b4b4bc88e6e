"""The depth noise model: range-dependent noise, edge bands, dark-surface, range and field-of-view dropout."""

from __future__ import annotations

import numpy as np

from mftool.sim import camera, noise

#: The noise alone, without the depth camera's field of view (tested on its own below).
NO_FOV = noise.DepthNoise(fov_deg=None)


def _plane(z: float = 0.5, albedo: float = 0.7, shape=(120, 160)):
    return (
        np.full(shape, z, np.float32),
        np.full(shape, albedo, np.float32),
        np.full(shape, 0.9, np.float32),
    )


def test_noise_on_a_light_plane_is_millimetres_and_quantised():
    depth, albedo, cos = _plane(0.5)
    out = noise.noisy_depth(depth, albedo, cos, np.random.default_rng(0), NO_FOV)
    assert out.dtype == np.uint16
    valid = out > 0
    assert valid.mean() > 0.97
    std_mm = (out[valid].astype(float) - 500.0).std()
    assert 0.8 < std_mm < 2.0
    far = noise.noisy_depth(*_plane(1.5), np.random.default_rng(0), NO_FOV)
    assert (far[far > 0].astype(float) - 1500.0).std() > 2 * std_mm


def test_dark_surfaces_are_noisier_and_drop_out_more():
    light = noise.noisy_depth(*_plane(0.6, albedo=0.7), np.random.default_rng(1), NO_FOV)
    dark = noise.noisy_depth(*_plane(0.6, albedo=0.08), np.random.default_rng(1), NO_FOV)
    assert (dark == 0).mean() > 0.2 > (light == 0).mean()
    assert (dark[dark > 0].astype(float) - 600).std() > 2 * (light[light > 0].astype(float) - 600).std()


def test_no_hit_and_out_of_range_are_invalid():
    depth, albedo, cos = _plane(0.5)
    depth[:, :40] = 0.0
    depth[:, 40:80] = 3.0
    depth[:, 80:90] = 0.1
    out = noise.noisy_depth(depth, albedo, cos, np.random.default_rng(2), NO_FOV)
    assert np.all(out[:, :90] == 0)


def test_depth_edges_get_a_band_of_dropout_and_flying_pixels():
    depth, albedo, cos = _plane(0.8, shape=(200, 200))
    depth[60:140, 60:140] = 0.5
    out = noise.noisy_depth(depth, albedo, cos, np.random.default_rng(3), NO_FOV).astype(float)
    band = np.zeros(depth.shape, bool)
    band[57:143, 57:143] = True
    band[63:137, 63:137] = False
    inner = np.zeros(depth.shape, bool)
    inner[80:120, 80:120] = True
    assert (out[band] == 0).mean() > 3 * max((out[inner] == 0).mean(), 0.01)
    flying = (out > 520) & (out < 780)
    assert flying[band].mean() > 0.02 and not flying[inner].any()


def test_noise_is_seeded():
    a = noise.noisy_depth(*_plane(), np.random.default_rng(7), NO_FOV)
    b = noise.noisy_depth(*_plane(), np.random.default_rng(7), NO_FOV)
    c = noise.noisy_depth(*_plane(), np.random.default_rng(8), NO_FOV)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_clean_depth_rounds_to_millimetres():
    d = np.array([[0.0, 0.5004, 0.5006]], np.float32)
    assert noise.clean_depth(d).tolist() == [[0, 500, 501]]


def test_colour_noise_is_small_and_seeded():
    rgb = np.full((50, 60, 3), 120, np.uint8)
    a = noise.noisy_color(rgb, np.random.default_rng(0))
    assert np.array_equal(a, noise.noisy_color(rgb, np.random.default_rng(0)))
    diff = a.astype(float) - 120
    assert 1.0 < diff.std() < 3.0 and abs(diff.mean()) < 0.3


def test_depth_outside_the_nfov_field_of_view_is_invalid():
    w, h = 640, 360
    K = camera.intrinsics(w, h)
    depth, albedo, cos = _plane(0.6, shape=(h, w))
    out = noise.noisy_depth(depth, albedo, cos, np.random.default_rng(4), K=K)
    seen = noise.in_depth_fov(K, (h, w), (75.0, 65.0), 6.0)
    assert np.all(out[~seen] == 0) and (out[seen] > 0).mean() > 0.97
    # 75 degrees of the colour image's 93 across: the side bands; tilted 6 degrees down: a band at the top.
    assert 0.30 < 1 - seen.mean() < 0.38
    assert not seen[:, :60].any() and not seen[:, -60:].any() and seen[h // 2, 100 : w - 100].all()
    assert not seen[:10].any() and seen[-10:, w // 2].all()
    assert np.array_equal(noise.noisy_depth(depth, albedo, cos, np.random.default_rng(4)), out)
