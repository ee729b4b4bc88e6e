"""Materials: every spec part names one, specular metal is dark in the infrared, textures are seeded."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
import yaml

from mftool.errors import ConfigError
from mftool.geometry import se3
from mftool.sim import assets, camera, materials
from mftool.sim.render import Table, render

SPECS = assets.spec_paths()


@pytest.mark.parametrize("name", sorted(SPECS))
def test_every_spec_part_names_a_known_material(name):
    doc = yaml.safe_load(SPECS[name].read_text())
    assert all(p.get("material") in materials.MATERIALS for p in doc["parts"])
    mesh = assets.render_mesh(assets.build(name))
    assert mesh.surfaces is not None and len(mesh.surfaces) == len(doc["parts"])
    assert mesh.face_ir is not None and np.all((mesh.face_ir >= 0) & (mesh.face_ir <= 1))


def test_an_unknown_material_is_named_in_the_error(tmp_path):
    doc = yaml.safe_load(SPECS["mug"].read_text())
    doc["parts"][0]["material"] = "unobtainium"
    path = tmp_path / "mug.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match=r"unobtainium.*ceramic_glaze"):
        assets.build(path)


def _frame(name: str, shape_seed: int = 0, width: int = 640, height: int = 360):
    model = assets.build(name, shape_seed)
    T = se3.make(np.eye(3), [0.0, 0.0, 0.0]) @ model.T_rest
    K = camera.intrinsics(width, height)
    return render([(assets.render_mesh(model), T)], K, camera.demo_camera(), width, height, table=Table())


def test_brushed_steel_returns_little_infrared_and_glaze_much():
    knife = assets.build("knife")
    blade = next(i for i, p in enumerate(knife.parts) if p.name == "blade")
    frame = _frame("knife")
    mesh = assets.render_mesh(knife)
    assert np.all(mesh.face_ir[mesh.face_part == blade] <= 0.2)
    assert np.median(frame.ir[frame.instance == 0]) < 0.4  # mostly blade
    mug = _frame("mug")
    assert np.median(mug.ir[mug.instance == 0]) > 0.6  # glazed ceramic, whatever the print's colour


def test_textures_are_seeded_and_deterministic():
    tile = [assets.render_mesh(assets.build("mug", s)).surfaces[0].tile for s in (0, 0, 1)]
    assert np.array_equal(tile[0], tile[1]) and not np.array_equal(tile[0], tile[2])
    a, b = _frame("mug", 3), _frame("mug", 3)
    assert np.array_equal(a.rgb, b.rgb)
    rgb = [assets.render_mesh(assets.build("mug", s)).face_rgb[0] for s in range(6)]
    assert len({tuple(c) for c in rgb}) == 6  # the glaze's colour varies per seed


def test_the_printed_mug_has_many_more_corners_than_the_same_mug_untextured():
    mug = assets.build("mug")
    textured = assets.render_mesh(mug)
    counts = []
    for mesh in (textured, dataclasses.replace(textured, surfaces=None)):
        frame = render([(mesh, mug.T_rest)], camera.intrinsics(1280, 720), camera.demo_camera(), 1280, 720)
        inside = cv2.erode((frame.instance == 0).astype(np.uint8), np.ones((9, 9), np.uint8))
        corners = cv2.goodFeaturesToTrack(
            cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY), 300, 0.01, 4, mask=inside
        )
        counts.append(0 if corners is None else len(corners))
    # Untextured, Shi-Tomasi finds corners only at the rim, the handle and the shading (about 40).
    assert counts[0] > 1.5 * counts[1]


def test_a_printed_mug_is_printed_all_the_way_round():
    # A tracker needs corners on all of the wrap the camera sees, not only round the face, word and stars.
    for seed in range(4):
        body = assets.render_mesh(assets.build("mug", seed)).surfaces[0]
        h, w = body.tile.shape[:2]
        ink = np.abs(body.tile - body.rgb).sum(-1)[int(0.2 * h) : int(0.8 * h)] > 0.2
        eighths = [ink[:, k * w // 8 : (k + 1) * w // 8].mean() for k in range(8)]
        assert min(eighths) > 0.1, (seed, eighths)
