"""The depth noise model: smooth range- and IR-dependent noise, drift, edge ring, shadow, range and view."""

from __future__ import annotations

import numpy as np

from mftool.sim import camera, noise

#: The noise alone, without the depth camera's field of view (tested on its own below).
NO_FOV = noise.DepthNoise(fov_deg=None)
#: The 1280x720 colour camera the model was tuned at (its focal length sets the noise's cell size in pixels).
K720 = camera.intrinsics(1280, 720)


def _plane(z: float = 0.5, ir: float = 0.7, cos: float = 0.9, shape=(120, 160)):
    return (
        np.full(shape, z, np.float32),
        np.full(shape, ir, np.float32),
        np.full(shape, cos, np.float32),
    )


#: The real recording's table patch as the sim shows it (depth, IR return, cos of incidence).
TABLE = _plane(0.54, 0.59, 0.69, (200, 200))


def _video(planes, n: int, fps: float, seed: int) -> np.ndarray:
    """``n`` frames (n, H, W) float mm of a static scene through one DepthSensor."""
    sensor = noise.DepthSensor(NO_FOV, np.random.default_rng(seed))
    return np.stack([sensor.depth(*planes, i / fps, K720) for i in range(n)]).astype(float)


def _neighbour_correlation(img: np.ndarray) -> float:
    r = img - img.mean()
    return float(np.corrcoef(r[:, :-1].ravel(), r[:, 1:].ravel())[0, 1])


def test_noise_on_a_light_plane_is_millimetres_quantised_and_grows_with_range():
    out = noise.noisy_depth(*_plane(0.5), np.random.default_rng(0), NO_FOV, K720)
    assert out.dtype == np.uint16 and np.all(out > 0)
    std_mm = out.astype(float).std()
    assert 0.4 < std_mm < 1.5
    far = noise.noisy_depth(*_plane(1.2), np.random.default_rng(0), NO_FOV, K720)
    assert far.astype(float).std() > 2.5 * std_mm


def test_the_table_noise_is_spatially_smooth_with_the_real_recordings_magnitude():
    # The sim's wood table (IR 0.59) 0.54 m deep, seen from 0.43 m above it (incidence cos 0.69), as the real
    # recording's table patch: real 1.6-1.8 mm, neighbour correlation 0.95.
    out = noise.noisy_depth(*TABLE, np.random.default_rng(1), NO_FOV, K720)
    img = out.astype(float)
    assert 1.2 < img.std() < 2.1
    assert _neighbour_correlation(img) > 0.9
    assert _neighbour_correlation(img[:, ::8]) < 0.5  # correlated over a few pixels, not the whole image


def test_no_holes_on_a_lit_table_in_any_frame():
    video = _video(_plane(0.54, 0.59, 0.69, (60, 80)), 30, 7.5, seed=2)
    assert np.all(video > 0)


def test_the_whole_image_drifts_slowly_between_frames():
    stds, lag1 = [], []
    for seed in range(6):
        means = _video(_plane(0.54, 0.59, 0.69, (40, 40)), 54, 7.5, seed).mean(axis=(1, 2))
        stds.append(means.std())
        lag1.append(np.corrcoef(means[:-1], means[1:])[0, 1])
    # Real: the patch mean drifts 1.5-2 mm over 54 frames at 7.5 fps, and slowly (neighbouring frames agree).
    assert 1.0 < np.median(stds) < 2.6
    assert np.median(lag1) > 0.6


def test_the_drift_does_not_depend_on_the_frame_rate():
    def drift_std(fps: float) -> float:
        n = round(7.2 * fps)
        return float(
            np.median([_video(_plane(shape=(8, 8)), n, fps, s).mean((1, 2)).std() for s in range(12)])
        )

    slow, fast = drift_std(7.5), drift_std(30.0)
    assert abs(slow - fast) < 0.3 * slow


def test_depth_edges_drop_out_just_outside_and_not_inside():
    depth, ir, cos = _plane(0.8, shape=(200, 200))
    depth[60:140, 60:140] = 0.5
    out = noise.noisy_depth(depth, ir, cos, np.random.default_rng(3), NO_FOV, K720).astype(float)
    ring = np.zeros(depth.shape, bool)
    ring[55:145, 55:145] = True
    ring[60:140, 60:140] = False
    inner = np.zeros(depth.shape, bool)
    inner[63:137, 63:137] = True
    assert (out[ring] == 0).mean() > 0.05
    assert (out[inner] == 0).mean() < 0.002
    flying = (out > 520) & (out < 780)
    assert flying[ring].mean() > 0.01 and not flying[inner].any()


def test_a_near_object_casts_an_occlusion_shadow_on_its_plus_u_side():
    depth = np.full((20, 100), 0.8, np.float32)
    depth[:, 40:60] = 0.4
    fx, baseline_m = 600.0, 0.03
    shadow = noise.occluded(depth, fx * baseline_m)
    width_px = fx * baseline_m * (1 / 0.4 - 1 / 0.8)  # 22.5 px of the far plane hidden from the depth camera
    assert shadow[:, 60 : 59 + int(width_px)].all() and not shadow[:, 62 + int(width_px) :].any()
    assert not shadow[:, :60].any()


def test_dropout_and_noise_follow_the_infrared_return():
    light = noise.noisy_depth(*TABLE, np.random.default_rng(4), NO_FOV, K720)
    cloth = noise.noisy_depth(*_plane(0.54, 0.06, 0.69, (200, 200)), np.random.default_rng(4), NO_FOV, K720)
    mirror = noise.noisy_depth(*_plane(0.54, 0.0, 0.69, (200, 200)), np.random.default_rng(4), NO_FOV, K720)
    # Real: a dark cloth 6-7 mm with 19 % holes, a light table 1.6-1.8 mm and none.
    holes = cloth == 0
    assert (light == 0).sum() == 0 and 0.1 < holes.mean() < 0.3 and mirror.max() == 0
    assert cloth[cloth > 0].astype(float).std() > 2.5 * light.astype(float).std()
    # Clustered: a hole's right neighbour is a hole far more often than a random pixel is.
    assert (holes[:, :-1] & holes[:, 1:]).sum() / holes[:, :-1].sum() > 2 * holes.mean()


def test_no_hit_and_out_of_range_are_invalid():
    depth, ir, cos = _plane(0.5)
    depth[:, :40] = 0.0
    depth[:, 40:80] = 3.0
    depth[:, 80:90] = 0.1
    out = noise.noisy_depth(depth, ir, cos, np.random.default_rng(2), NO_FOV)
    assert np.all(out[:, :90] == 0)


def test_noise_is_seeded():
    a = _video(_plane(shape=(30, 40)), 3, 7.5, seed=7)
    b = _video(_plane(shape=(30, 40)), 3, 7.5, seed=7)
    c = _video(_plane(shape=(30, 40)), 3, 7.5, seed=8)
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
    depth, ir, cos = _plane(0.6, shape=(h, w))
    nfov = noise.DepthNoise(fov_deg=(75.0, 65.0))
    out = noise.noisy_depth(depth, ir, cos, np.random.default_rng(4), nfov, K=K)
    seen = noise.in_depth_fov(K, (h, w), (75.0, 65.0), 6.0)
    assert np.all(out[~seen] == 0) and np.all(out[seen] > 0)
    # 75 degrees of the colour image's 93 across: the side bands; tilted 6 degrees down: a band at the top.
    assert 0.30 < 1 - seen.mean() < 0.38
    assert not seen[:, :60].any() and not seen[:, -60:].any() and seen[h // 2, 100 : w - 100].all()
    assert not seen[:10].any() and seen[-10:, w // 2].all()
    assert np.array_equal(noise.noisy_depth(depth, ir, cos, np.random.default_rng(4), nfov), out)
    # The default, WFOV binned as in the real recording, covers the whole colour frame.
    assert np.all(noise.noisy_depth(depth, ir, cos, np.random.default_rng(4), K=K) > 0)
