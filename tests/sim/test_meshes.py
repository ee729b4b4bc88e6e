import numpy as np
import pytest
import trimesh
import yaml
from scipy.spatial import Delaunay

from mftool.errors import InputError
from mftool.sim import assets, meshes, shapes


def test_a_user_mesh_builds_and_decomposes_into_cached_convex_pieces(tmp_path, monkeypatch):
    monkeypatch.setenv("MFTOOL_CACHE_DIR", str(tmp_path / "cache"))
    v, f = shapes.tube_mesh(0.04, 0.005, 0.05, 1)  # a cup in millimetres, as CAD files often are
    trimesh.Trimesh(v * 1000, f).export(tmp_path / "cup.stl")
    doc = {
        "name": "cad_cup",
        "role": "tool",
        "function": "pour",
        "level": "category",
        "category": "cup",
        "mass_kg": 0.2,
        "parts": [{"name": "body", "shape": "mesh", "file": "cup.stl", "scale": 0.001}],
        "keypoints": {
            "function": {"part": "body", "at": [0.0375, 0, 0.05]},
            "grasp": {"part": "body", "at": [-0.04, 0, 0]},
        },
        "handle": "body",
        "interaction": "body",
    }
    (tmp_path / "cad_cup.yaml").write_text(yaml.safe_dump(doc))
    model = assets.build(tmp_path / "cad_cup.yaml")
    assert np.ptp(assets.render_mesh(model).vertices, axis=0) == pytest.approx([0.08, 0.08, 0.1], abs=1e-3)
    geoms = assets.physics_geoms(model)
    assert len(geoms) > 8 and all(g.shape == "mesh" and g.vertices.shape[1] == 3 for g in geoms)
    # Concave: no convex piece swallows the cavity's centre, though the pieces span the whole cup.
    cavity = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.02]])
    assert not any((Delaunay(g.vertices).find_simplex(cavity) >= 0).any() for g in geoms)
    np.testing.assert_allclose(
        np.ptp(np.concatenate([g.vertices for g in geoms]), axis=0), [0.08, 0.08, 0.1], atol=2e-3
    )
    cached = list((tmp_path / "cache" / "convex").glob("*.npz"))
    assert len(cached) == 1
    again = assets.physics_geoms(assets.build(tmp_path / "cad_cup.yaml"))
    assert all(np.array_equal(a.vertices, b.vertices) for a, b in zip(geoms, again, strict=True))


def test_an_open_mesh_falls_back_to_one_convex_hull(tmp_path, monkeypatch):
    monkeypatch.setenv("MFTOOL_CACHE_DIR", str(tmp_path))
    v, f = shapes.cylinder_mesh(0.03, 0.05)
    band = f[: 2 * shapes.segments(0.03)]  # the side only: a paper-thin sleeve with no inside to sample
    pieces = meshes.convex_pieces(v, band)
    assert len(pieces) == 1
    np.testing.assert_allclose(np.ptp(pieces[0], axis=0), [0.06, 0.06, 0.1], atol=1e-9)


def test_a_flat_or_missing_mesh_is_an_input_error(tmp_path):
    trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], [[0, 1, 2]]).export(tmp_path / "sheet.ply")
    with pytest.raises(InputError, match=r"sheet\.ply: mesh is flat"):
        meshes.load(tmp_path / "sheet.ply")
    with pytest.raises(InputError, match=r"none\.obj: no such mesh file"):
        meshes.load(tmp_path / "none.obj")


def test_decomposition_is_deterministic_and_keeps_the_cavity_open():
    v, f = shapes.tube_mesh(0.04, 0.005, 0.05, 1)
    a, b = meshes.decompose(v, f), meshes.decompose(v, f)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    rng = np.random.default_rng(1)
    ang = rng.uniform(0, 2 * np.pi, 400)
    wall = np.c_[0.0375 * np.cos(ang), 0.0375 * np.sin(ang), rng.uniform(-0.049, 0.049, 400)]
    inside = np.zeros(len(wall), bool)
    for piece in a:
        inside |= Delaunay(piece).find_simplex(wall) >= 0
    assert inside.mean() > 0.97  # neighbouring pieces meet: whole grid cells, not their centres
