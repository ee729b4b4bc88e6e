import math

import numpy as np
import pytest
import trimesh

from mftool.geometry import se3
from mftool.sim import shapes

CASES = [
    ("box", (0.1, 0.05, 0.02), 0.2 * 0.1 * 0.04),
    ("cylinder", (0.03, 0.05), math.pi * 0.03**2 * 0.1),
    ("capsule", (0.01, 0.05), math.pi * 0.01**2 * 0.1 + 4 / 3 * math.pi * 0.01**3),
    ("sphere", (0.02,), 4 / 3 * math.pi * 0.02**3),
    ("tube", (0.04, 0.004, 0.05, 1), math.pi * (0.04**2 - 0.036**2) * 0.1 + math.pi * 0.036**2 * 0.004),
    ("ring", (0.04, 0.004, 0.05), math.pi * (0.04**2 - 0.036**2) * 0.1),
]


@pytest.mark.parametrize(("shape", "size", "volume"), CASES, ids=[c[0] for c in CASES])
def test_mesh_is_closed_outward_and_has_the_right_volume(shape, size, volume):
    v, f = shapes.mesh(shape, size)
    assert v.dtype == np.float64 and f.dtype == np.int32
    mesh = trimesh.Trimesh(v, f, process=True)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.area_faces.min() > 1e-10
    # Positive signed volume = normals point outward; polygonal circles lose at most a few per cent.
    assert mesh.volume == pytest.approx(volume, rel=0.03)


def _first_hit_down_the_axis(v, f):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32)))
    rays = o3d.core.Tensor(np.array([[0.001, 0.002, 0.2, 0.0, 0.0, -1.0]], dtype=np.float32))
    t = float(scene.cast_rays(rays)["t_hit"].numpy()[0])
    return 0.2 - t if math.isfinite(t) else None


def test_tube_is_open_at_the_top_and_closed_below():
    # A ray down the axis from above enters the cavity and first meets the floor, not a lid.
    assert _first_hit_down_the_axis(*shapes.tube_mesh(0.04, 0.004, 0.05, 1)) == pytest.approx(
        -0.046, abs=1e-6
    )
    assert _first_hit_down_the_axis(*shapes.ring_mesh(0.04, 0.004, 0.05)) is None


def test_segments_are_a_multiple_of_four_within_bounds():
    for r in (0.001, 0.01, 0.04, 0.5):
        n = shapes.segments(r)
        assert n % 4 == 0 and 16 <= n <= 64
    assert shapes.segments(0.04) > shapes.segments(0.01)


def _inside_any(points, geoms):
    inside = np.zeros(len(points), bool)
    for shape, size, T in geoms:
        q = se3.apply(se3.inverse(T), points)
        if shape == "box":
            inside |= np.all(np.abs(q) <= np.array(size) + 1e-12, axis=1)
        else:
            assert shape == "cylinder"
            inside |= (np.linalg.norm(q[:, :2], axis=1) <= size[0]) & (np.abs(q[:, 2]) <= size[1])
    return inside


@pytest.mark.parametrize("has_bottom", [1.0, 0.0])
def test_shell_boxes_cover_the_wall_and_leave_the_cavity_free(has_bottom):
    r, wall, hh = 0.04, 0.004, 0.05
    geoms = shapes.shell_boxes(r, wall, hh, has_bottom)
    rng = np.random.default_rng(0)
    a = rng.uniform(0, 2 * np.pi, 2000)
    # Box inner faces are tangent to the inner circle, so at the joints the wall is thinner by this sagitta.
    sagitta = (r - wall) * (1 - math.cos(math.pi / (len(geoms) - int(has_bottom))))
    rad = rng.uniform(r - wall + sagitta + 1e-6, r, 2000)
    wall_pts = np.stack([rad * np.cos(a), rad * np.sin(a), rng.uniform(-hh, hh, 2000)], axis=1)
    assert _inside_any(wall_pts, geoms).all()
    rad = rng.uniform(0, r - wall - 1e-4, 2000)
    cavity = np.stack([rad * np.cos(a), rad * np.sin(a), rng.uniform(-hh + wall + 1e-4, hh, 2000)], axis=1)
    assert not _inside_any(cavity, geoms).any()
    floor = np.array([[0.0, 0.0, -hh + wall / 2], [0.02, -0.01, -hh + 1e-4]])
    assert _inside_any(floor, geoms).all() == bool(has_bottom)


def test_compound_passes_solid_primitives_through():
    [(shape, size, T)] = shapes.compound("capsule", (0.01, 0.05))
    assert shape == "capsule" and size == (0.01, 0.05) and np.array_equal(T, np.eye(4))
    assert len(shapes.compound("ring", (0.04, 0.004, 0.05))) == shapes.segments(
        0.04, edge_m=0.012, lo=12, hi=32
    )


def test_a_window_opens_the_wall_of_the_mesh_and_of_the_boxes():
    import open3d as o3d

    window = (90.0, 15.0, -0.01, 0.02)  # toward +y
    v, f = shapes.tube_mesh(0.06, 0.004, 0.05, 1, window=window)
    mesh = trimesh.Trimesh(v, f, process=True)
    assert mesh.is_watertight and mesh.is_winding_consistent
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32)))
    rays = np.array(
        [[0, 0, 0.005, 0, 1, 0], [0, 0, 0.005, 0, -1, 0], [0, 0, 0.03, 0, 1, 0]], dtype=np.float32
    )
    t = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    assert (
        np.isinf(t[0]) and t[1] == pytest.approx(0.056, abs=1e-4) and t[2] == pytest.approx(0.056, abs=1e-4)
    )

    geoms = shapes.shell_boxes(0.06, 0.004, 0.05, 1, window=window)
    wall = np.array([[0.0, 0.058, 0.005], [0.0, -0.058, 0.005], [0.0, 0.058, 0.03], [0.0, 0.058, -0.02]])
    assert _inside_any(wall, geoms).tolist() == [False, True, True, True]
    # The physical hole is no wider than the rendered one.
    side = 0.058 * np.array(
        [[math.cos(math.radians(a)), math.sin(math.radians(a)), 0.005] for a in (70, 110)]
    )
    side[:, 2] = 0.005
    assert _inside_any(side, geoms).all()
