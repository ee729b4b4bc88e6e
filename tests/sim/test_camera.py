"""Camera presets (intrinsics, depth footprint, --preset), the demo and scene camera placements."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mftool.cli.main import main
from mftool.errors import InputError
from mftool.geometry import pinhole, se3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.sim import camera, demo, noise, recording, scene

CONFIG = dict(function="pour", tool="mug", target="bowl")


def _valid_on_a_wall(config: recording.RecordingConfig, z_m: float) -> np.ndarray:
    """Which pixels (H, W) bool get depth when the whole image sees a light wall ``z_m`` away, head on."""
    shape = (config.height, config.width)
    depth = np.full(shape, z_m, np.float32)
    ones = np.ones(shape, np.float32)
    rng = np.random.default_rng(0)
    return noise.noisy_depth(depth, ones, ones, rng, config.depth_noise, config.intrinsics()) > 0


def test_presets_carry_their_recorders_intrinsics_at_their_own_size():
    kinect = camera.preset("kinect-720p")
    np.testing.assert_allclose(
        camera.intrinsics(1280, 720, kinect), [[605.9, 0, 639.6], [0, 605.7, 366.5], [0, 0, 1]]
    )
    np.testing.assert_array_equal(camera.intrinsics(1280, 720, kinect), camera.intrinsics(1280, 720))
    realsense = camera.preset("realsense-480p")
    assert (realsense.width, realsense.height, realsense.fps) == (640, 480, 30.0)
    np.testing.assert_allclose(
        camera.intrinsics(640, 480, realsense), [[615, 0, 320], [0, 615, 240], [0, 0, 1]]
    )
    # Half the size: half the focal length, the principal point scaled about pixel centres.
    np.testing.assert_allclose(
        camera.intrinsics(320, 240, realsense), [[307.5, 0, 159.75], [0, 307.5, 119.75], [0, 0, 1]]
    )


def test_a_preset_sets_the_configs_intrinsics_and_depth_footprint():
    config = recording.RecordingConfig(**CONFIG, width=320, height=240, preset="realsense-480p")
    np.testing.assert_array_equal(
        config.intrinsics(), camera.intrinsics(320, 240, camera.preset("realsense-480p"))
    )
    d = config.depth_noise
    assert (d.fov_deg, d.fov_tilt_deg, d.min_range_m, d.max_range_m) == ((87.0, 58.0), 0.0, 0.3, 3.0)
    assert d.sigma_m == noise.DepthNoise().sigma_m  # the noise itself stays the model's
    default = recording.RecordingConfig(**CONFIG)
    assert default.depth_noise == noise.DepthNoise()
    np.testing.assert_array_equal(default.intrinsics(), camera.intrinsics(640, 360))
    with pytest.raises(
        InputError, match="--preset kinect: unknown camera preset; expected one of kinect-720p"
    ):
        recording.RecordingConfig(**CONFIG, preset="kinect")


def test_kinect_720p_depth_covers_the_colour_frame_and_nfov_leaves_its_border():
    for cfg in ({}, {"preset": "kinect-720p"}):  # the default is WFOV binned, as the real recording's
        wide = _valid_on_a_wall(recording.RecordingConfig(**CONFIG, width=320, height=180, **cfg), 1.0)
        assert wide.mean() > 0.99 and wide[:, [0, -1]].mean() > 0.99 and wide[[0, -1]].mean() > 0.99
    nfov_config = recording.RecordingConfig(**CONFIG, width=320, height=180, preset="kinect-nfov")
    nfov = _valid_on_a_wall(nfov_config, 1.0)
    assert not nfov[:, :30].any() and not nfov[:, -30:].any() and not nfov[:5].any()
    assert nfov[90:, 100:220].mean() > 0.99 and 0.6 < nfov.mean() < 0.72
    # Out of range: WFOV 2x2-binned ends at 2.88 m, the RealSense-like footprint at 3 m (a light wall
    # nearer than about 2 m returns signal enough everywhere; farther the ToF return fades into holes).
    assert not _valid_on_a_wall(recording.RecordingConfig(**CONFIG, preset="kinect-720p"), 2.9).any()
    realsense = recording.RecordingConfig(**CONFIG, width=320, height=240, preset="realsense-480p")
    assert _valid_on_a_wall(realsense, 1.9).mean() > 0.99
    assert not _valid_on_a_wall(realsense, 0.29).any() and not _valid_on_a_wall(realsense, 3.1).any()


def _height_and_angle(T_world_from_cam: np.ndarray) -> tuple[float, float]:
    """Height (m) above the table z = 0 and the optical axis' angle from the table normal (degrees)."""
    axis = T_world_from_cam[:3, 2]
    return float(T_world_from_cam[2, 3]), float(np.degrees(np.arccos(-axis[2])))


@pytest.mark.parametrize("preset", [None, "realsense-480p"])
@pytest.mark.parametrize("place", [camera.demo_camera, camera.scene_camera], ids=["demo", "scene"])
def test_cameras_stand_like_the_real_one_043_m_up_67_degrees_from_the_normal(place, preset):
    T = place(None if preset is None else camera.preset(preset))
    height_m, angle_deg = _height_and_angle(T)
    assert height_m == pytest.approx(0.43, abs=0.005) and angle_deg == pytest.approx(67.0, abs=1.0)
    np.testing.assert_allclose(T[:3, 0] @ [0, 0, 1], 0.0, atol=1e-12)  # level: no roll
    back_m = np.linalg.norm((T[:3, 3] - place()[:3, 3])[:2])
    assert back_m == pytest.approx(0.0 if preset is None else 0.25)


@pytest.mark.parametrize("preset", [None, "realsense-480p"])
def test_demo_camera_sees_the_table_origin_and_15_cm_above_it_in_the_depth_footprint(preset):
    config = recording.RecordingConfig(**CONFIG, preset=preset)
    K, d, shape = config.intrinsics(), config.depth_noise, (config.height, config.width)
    T_cam_from_table = se3.inverse(camera.demo_camera(config.camera_preset()))
    p = se3.apply(T_cam_from_table, np.array([[0.0, 0.0, 0.05], [0.0, 0.0, 0.20]]))
    if preset is None:
        assert 0.55 <= np.linalg.norm(p[0]) <= 0.65  # an object's middle on the table, as in the real one
    inside = noise.in_depth_fov(K, shape, d.fov_deg, d.fov_tilt_deg)
    for u, v in np.round(pinhole.project(K, p)).astype(int):
        assert 0.15 * shape[0] < v < 0.85 * shape[0] and inside[v, u]


@pytest.mark.parametrize("preset", [None, "realsense-480p"])
def test_scene_camera_sees_the_whole_workspace_farther_than_the_demo_camera(preset):
    config = recording.RecordingConfig(**CONFIG, preset=preset)
    K, (w, h) = config.intrinsics(), (config.width, config.height)
    corners = np.array([[x, y, 0.0] for x in scene.WORKSPACE_X_M for y in scene.WORKSPACE_Y_M])
    p = se3.apply(se3.inverse(camera.scene_camera(config.camera_preset())), corners)
    uv = pinhole.project(K, p)
    assert np.all(uv > 0.1 * w) and np.all(uv[:, 0] < 0.9 * w) and np.all(uv[:, 1] < 0.9 * h)
    d_demo = np.linalg.norm(se3.apply(se3.inverse(camera.demo_camera(config.camera_preset())), [0, 0, 0]))
    assert np.linalg.norm(p, axis=1).min() > d_demo - 0.1 and np.linalg.norm(p, axis=1).max() < d_demo + 0.5


def test_cli_scene_preset_sets_size_intrinsics_and_records_the_footprint(tmp_path):
    out = tmp_path / "s.mcap"
    args = ["sim", "scene", "--function", "brush", "--tool", "sponge", "--clean-depth", "-o", str(out)]
    assert main([*args, "--preset", "realsense-480p"]) == 0
    with LogReader(out) as r:
        K = convert.intrinsics(r.read("/camera/calibration")[0].proto)
        depth = convert.decode_image(r.read("/camera/depth")[0].proto)
        settings = json.loads(r.read("/gt/scene")[0].proto.settings_json)
        params = r.provenance()["params"]
    assert depth.shape == (480, 640)
    np.testing.assert_allclose(K, camera.intrinsics(640, 480, camera.preset("realsense-480p")))
    assert settings["preset"] == params["preset"] == "realsense-480p"
    assert settings["depth_noise"]["fov_deg"] == [87.0, 58.0]
    assert main([*args, "--preset", "kinect-720p", "--size", "160x90"]) == 0  # --size overrides
    with LogReader(out) as r:
        K = convert.intrinsics(r.read("/camera/calibration")[0].proto)
        assert json.loads(r.read("/gt/scene")[0].proto.settings_json)["depth_noise"]["max_range_m"] == 2.88
    np.testing.assert_allclose(K, camera.intrinsics(160, 90))


def test_cli_demo_preset_sets_size_and_fps_unless_overridden(tmp_path, monkeypatch, capsys):
    written = []
    monkeypatch.setattr(demo, "write_demo", lambda path, config, progress: written.append(config))
    args = ["sim", "demo", "--function", "pour", "--tool", "mug", "-o", str(tmp_path / "d.mcap")]
    assert main(args) == 0
    assert main([*args, "--preset", "realsense-480p"]) == 0
    assert main([*args, "--preset", "kinect-720p", "--fps", "7.5", "--size", "320x180"]) == 0
    got = [(c.preset, c.width, c.height, c.fps) for c in written]
    assert got == [(None, 640, 360, 15.0), ("realsense-480p", 640, 480, 30.0), ("kinect-720p", 320, 180, 7.5)]
    capsys.readouterr()
    assert main([*args, "--preset", "kinect"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "mftool: error: --preset kinect: unknown camera preset; expected one of kinect-720p, kinect-nfov, "
        "realsense-480p\n"
    )


def test_help_lists_every_preset(capsys):
    with pytest.raises(SystemExit):
        main(["sim", "scene", "--help"])
    out = capsys.readouterr().out
    for p in camera.PRESETS.values():
        assert f"{p.name:<15} {p.width}x{p.height} px, {p.fps:g} fps" in out
