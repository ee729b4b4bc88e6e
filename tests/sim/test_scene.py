"""`mftool sim scene`: placement in the workspace and the view, extrinsics, ground truth in base."""

from __future__ import annotations

import dataclasses
import filecmp

import numpy as np
import pytest

from mftool.cli.main import main
from mftool.geometry import pinhole, se3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.sim import assets, camera, noise, scene
from mftool.sim.scene import SceneConfig, write_scene


@pytest.fixture(scope="module")
def scene_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "scoop.mcap"
    write_scene(
        path, SceneConfig(function="scoop", tool="ladle", target="tub", layout_seed=3, clean_depth=True)
    )
    return path


def test_channels_and_extrinsics(scene_log):
    with LogReader(scene_log) as r:
        counts = r.message_counts()
        ext = r.read("/camera/extrinsics")[0].proto
        sim = r.read("/gt/scene")[0].proto
    assert counts["/camera/color"] == counts["/camera/depth"] == 1 and counts["/masks"] == 2
    assert ext.parent_frame_id == "base" and ext.child_frame_id == "camera"
    assert np.allclose(convert.from_frame_transform(ext), camera.scene_camera(), atol=1e-9)
    assert sim.kind == "scene" and sim.frame_id == "base" and sim.layout_seed == 3
    assert np.allclose(convert.from_pose(sim.camera_pose), camera.scene_camera(), atol=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_placement_rests_apart_in_workspace_and_view(seed):
    tool, target = assets.build("ladle"), assets.build("tub")
    K, T_cam = camera.intrinsics(320, 180), camera.scene_camera()
    T_tool, T_target = scene.place(tool, target, np.random.default_rng(seed), K, T_cam, 320, 180)
    feet = []
    for model, T in ((tool, T_tool), (target, T_target)):
        v = se3.apply(T, assets.render_mesh(model).vertices)
        assert abs(v[:, 2].min()) < 1e-6  # resting on the table
        offset, _ = scene.footprint(model)
        T_place = T @ se3.inverse(model.T_rest)
        centre = T_place[:2, :2] @ offset + T_place[:2, 3]
        assert scene.WORKSPACE_X_M[0] <= centre[0] <= scene.WORKSPACE_X_M[1]
        assert scene.WORKSPACE_Y_M[0] <= centre[1] <= scene.WORKSPACE_Y_M[1]
        uv = pinhole.project(K, se3.apply(se3.inverse(T_cam), v))
        assert uv.min() >= 0 and uv[:, 0].max() < 320 and uv[:, 1].max() < 180
        feet.append((centre, np.linalg.norm(v[:, :2] - centre, axis=1).max()))
    assert np.linalg.norm(feet[0][0] - feet[1][0]) > feet[0][1] + feet[1][1]


def test_back_projected_function_point_is_within_3_mm(scene_log):
    with LogReader(scene_log) as r:
        K = convert.intrinsics(r.read("/camera/calibration")[0].proto)
        depth = convert.depth_m(r.read("/camera/depth")[0].proto)
        kp = r.read("/gt/keypoints")[0].proto
        T_base_from_cam = convert.from_frame_transform(r.read("/camera/extrinsics")[0].proto)
    assert kp.frame_id == "base"
    p = se3.apply(se3.inverse(T_base_from_cam), convert.from_vec3(kp.p_func))
    u, v = np.round(pinhole.project(K, p)).astype(int)
    window = [(uu, vv) for uu in range(u - 1, u + 2) for vv in range(v - 1, v + 2) if depth[vv, uu] > 0]
    pts = pinhole.backproject(K, np.array(window, float), np.array([depth[vv, uu] for uu, vv in window]))
    assert np.linalg.norm(pts - p, axis=1).min() < 0.003


def test_noisy_scene_is_mostly_valid_on_objects_and_invalid_in_the_background(tmp_path):
    config = SceneConfig(function="pour", tool="bottle", target="bowl", layout_seed=1)
    write_scene(tmp_path / "noisy.mcap", config)
    write_scene(tmp_path / "clean.mcap", dataclasses.replace(config, clean_depth=True))  # same layout
    with LogReader(tmp_path / "noisy.mcap") as r:
        depth = convert.decode_image(r.read("/camera/depth")[0].proto)
        masks = {
            m.proto.role: np.frombuffer(m.proto.mask, np.uint8).reshape(depth.shape)
            for m in r.iter_messages("/masks")
        }
    with LogReader(tmp_path / "clean.mcap") as r:
        clean = convert.decode_image(r.read("/camera/depth")[0].proto)
    d = config.depth_noise
    in_footprint = noise.in_depth_fov(config.intrinsics(), depth.shape, d.fov_deg, d.fov_tilt_deg)
    background = (clean == 0) | ~in_footprint  # beyond range (the far room), outside the footprint
    assert 0.2 < background.mean() < 0.8 and np.all(depth[background] == 0)
    near = (clean > 0) & (clean < 1200) & in_footprint  # the table and objects (far clutter returns less)
    assert near.mean() > 0.2 and (depth[near] == 0).mean() < 0.05  # mostly their edge bands
    for role in ("tool", "target"):
        assert (depth[masks[role] > 0] == 0).mean() < 0.1, role


@pytest.mark.parametrize("preset", [None, "realsense-480p"])
@pytest.mark.parametrize("entry", [e for e in assets.catalog() if e.role == "tool"], ids=lambda e: e.name)
def test_every_tool_and_its_target_are_placed_in_view_and_in_the_depth_footprint(entry, preset):
    tool, target = assets.build(entry.name), assets.build(entry.default_target)
    w, h = (640, 360) if preset is None else (640, 480)
    config = SceneConfig(entry.function, entry.name, entry.default_target, width=w, height=h, preset=preset)
    K, T_cam = config.intrinsics(), camera.scene_camera(config.camera_preset())
    d = config.depth_noise
    in_footprint = noise.in_depth_fov(K, (h, w), d.fov_deg, d.fov_tilt_deg)
    for seed in range(10):
        poses = scene.place(tool, target, np.random.default_rng(seed), K, T_cam, w, h)
        for model, T in zip((tool, target), poses, strict=True):
            v = se3.apply(se3.inverse(T_cam) @ T, assets.render_mesh(model).vertices)
            u, v = np.round(pinhole.project(K, v)).astype(int).T
            assert in_footprint[v, u].all() and np.ptp(u) >= 10, (model.name, seed)


def test_scene_is_byte_identical_per_seed(tmp_path):
    cfg = SceneConfig(function="cut", tool="cleaver", target="cutting_board", width=160, height=90)
    write_scene(tmp_path / "a.mcap", cfg)
    write_scene(tmp_path / "b.mcap", cfg)
    write_scene(tmp_path / "c.mcap", SceneConfig(**{**cfg.__dict__, "layout_seed": 5}))
    assert filecmp.cmp(tmp_path / "a.mcap", tmp_path / "b.mcap", shallow=False)
    assert not filecmp.cmp(tmp_path / "a.mcap", tmp_path / "c.mcap", shallow=False)


def test_cli_scene(tmp_path, capsys):
    out = tmp_path / "s.mcap"
    assert (
        main(
            [
                "sim",
                "scene",
                "--function",
                "brush",
                "--tool",
                "sponge",
                "--layout-seed",
                "2",
                "--size",
                "160x90",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    with LogReader(out) as r:
        assert r.read("/task")[0].proto.text == "use the sponge to brush the crumbs across the plate"
    assert main(["sim", "scene", "--function", "brush", "--tool", "plate", "-o", str(out)]) == 2
    assert "is a target, not a tool" in capsys.readouterr().err


def test_a_user_spec_file_is_recorded_by_path_so_the_scene_rebuilds(tmp_path):
    spec = tmp_path / "my_mug.yaml"
    text = (assets.SPEC_DIR / "tools" / "mug.yaml").read_text()
    spec.write_text(text.replace("name: mug\n", "name: my_mug\n"))
    out = tmp_path / "s.mcap"
    write_scene(out, SceneConfig(function="pour", tool=str(spec), target="bowl", width=160, height=90))
    with LogReader(out) as r:
        objects = r.read("/gt/scene")[0].proto.objects
        assert r.read("/task")[0].proto.tool == "my_mug"
    assert objects[0].name == str(spec)
    assert assets.build(objects[0].name, objects[0].shape_seed).name == "my_mug"
