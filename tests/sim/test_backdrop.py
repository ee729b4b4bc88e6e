"""Backdrops: seeded table cloths, lights and clutter that stays out of the masks and the workspace."""

from __future__ import annotations

import numpy as np

from mftool.geometry import pinhole, se3
from mftool.sim import assets, backdrop, camera, scene
from mftool.sim.render import Table, render
from mftool.sim.scene import SceneConfig, write_scene

WORKSPACE = (scene.WORKSPACE_X_M, scene.WORKSPACE_Y_M)


def _scene_backdrop(seed: int) -> backdrop.Backdrop:
    keep_clear = (WORKSPACE, ((-0.2, 0.3), (-0.2, 0.2)))
    return backdrop.backdrop(seed, scene.TABLE, (-1.0, 0.0), keep_clear=keep_clear)


def test_the_same_seed_gives_the_same_backdrop_and_seeds_vary_it():
    a, b = _scene_backdrop(4), _scene_backdrop(4)
    assert a.table == b.table and a.light == b.light and len(a.clutter) == len(b.clutter)
    assert all(
        np.array_equal(m.vertices, n.vertices) for (m, _), (n, _) in zip(a.clutter, b.clutter, strict=True)
    )
    drawn = [_scene_backdrop(s) for s in range(12)]
    assert len({d.table.surface for d in drawn}) >= 3
    assert any(d.table.ir is not None and d.table.ir < 0.2 for d in drawn)  # a dark cloth, dark in the IR too
    assert len({d.light for d in drawn}) == 12


def test_scene_clutter_stays_outside_the_robot_workspace():
    (x0, x1), (y0, y1) = WORKSPACE
    for seed in range(20):
        for mesh, T in _scene_backdrop(seed).clutter:
            xy = se3.apply(T, mesh.vertices)[:, :2]
            inside = (xy[:, 0] > x0) & (xy[:, 0] < x1) & (xy[:, 1] > y0) & (xy[:, 1] < y1)
            assert not inside.any(), seed


def test_demo_clutter_keeps_clear_of_the_points_to_avoid():
    path = np.stack([np.linspace(-0.3, 0.3, 50), np.linspace(-0.1, 0.3, 50)], axis=1)
    placed = 0
    for seed in range(10):
        d = backdrop.backdrop(seed, Table(), (0.0, 1.0), avoid_xy=path)
        on_table = [
            (m, T) for m, T in d.clutter if T[2, 3] == 0 and se3.apply(T, m.vertices)[:, 2].min() > -0.01
        ]
        placed += len(on_table)
        for mesh, T in on_table:
            xy = se3.apply(T, mesh.vertices)[:, :2]
            gap = np.min(np.linalg.norm(xy[:, None] - path[None], axis=2))
            assert gap > 0.05, seed
    assert placed >= 10  # the corners beside the path still take props


def test_clutter_never_enters_the_masks(tmp_path, monkeypatch):
    seen = {}

    def spy(meshes, K, T_world_from_cam, width, height, **kwargs):
        seen.update(frame=render(meshes, K, T_world_from_cam, width, height, **kwargs), meshes=meshes, K=K)
        return seen["frame"]

    monkeypatch.setattr(scene, "render", spy)
    cfg = SceneConfig(function="pour", tool="mug", target="bowl", width=320, height=240, layout_seed=3)
    write_scene(tmp_path / "s.mcap", cfg)
    frame, meshes = seen["frame"], seen["meshes"]
    assert len(meshes) > 2 and frame.instance.max() >= 2  # clutter in view, with ids after tool and target
    # /masks cut instance 0 (and 1): every pixel of instance 0 lies on the mug, none on a prop.
    v, u = np.nonzero(frame.instance == 0)
    assert len(u) > 50
    p_cam = pinhole.backproject(seen["K"], np.stack([u, v], 1).astype(float), frame.depth_m[v, u])
    p_tool = se3.apply(se3.inverse(meshes[0][1]) @ camera.scene_camera(), p_cam)
    assert np.percentile(assets.surface_distance(assets.build("mug"), p_tool), 99) < 0.005
