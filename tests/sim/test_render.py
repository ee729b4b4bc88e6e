"""The ray-cast renderer: instance buffer, depth geometry, shading and determinism."""

from __future__ import annotations

import cv2
import numpy as np

from mftool.geometry import pinhole, se3
from mftool.sim import assets, camera, shapes
from mftool.sim.render import Table, corner_normals, hidden_by, render

#: A close camera looking down at the table (the renderer's tests do not follow the demo camera's placement).
T_TABLE_FROM_CAM = camera.look_at([0.0, -0.36, 0.33], [0.0, 0.10, 0.0])


def _mug_frame(width: int = 320, height: int = 180):
    mug = assets.build("mug")
    mesh = assets.render_mesh(mug)
    T_table_from_mug = se3.make(np.eye(3), [0.0, 0.05, 0.0]) @ mug.T_rest
    K = camera.intrinsics(width, height)
    frame = render([(mesh, T_table_from_mug)], K, T_TABLE_FROM_CAM, width, height, table=Table())
    return mug, T_table_from_mug, K, frame


def test_intrinsics_scale_the_kinect_calibration():
    K = camera.intrinsics(640, 360)
    assert np.isclose(K[0, 0], 605.9 / 2) and np.isclose(K[1, 1], 605.7 / 2)
    assert abs(K[0, 2] - 319.55) < 1e-9 and abs(K[1, 2] - 183.0) < 1e-9
    # 4:3 crops rows about the centre: same focal length, principal point shifted by the crop.
    K43 = camera.intrinsics(640, 480)
    assert np.isclose(K43[0, 0], K[0, 0]) and np.isclose(K43[1, 2] - K[1, 2], 60.0)


def test_look_at_gives_an_opencv_camera():
    T = camera.look_at([0.0, -1.0, 0.0], [0.0, 0.0, 0.0])
    assert np.allclose(T[:3, 2], [0, 1, 0])  # z forward
    assert np.allclose(T[:3, 0], [1, 0, 0])  # x right
    assert np.allclose(T[:3, 1], [0, 0, -1])  # y down


def test_every_mug_pixel_back_projects_onto_the_mug_surface():
    mug, T_table_from_mug, K, frame = _mug_frame()
    v, u = np.nonzero(frame.instance == 0)
    assert len(u) > 200
    p_cam = pinhole.backproject(K, np.stack([u, v], 1).astype(float), frame.depth_m[v, u])
    T_mug_from_cam = se3.inverse(T_table_from_mug) @ T_TABLE_FROM_CAM
    dist = assets.surface_distance(mug, se3.apply(T_mug_from_cam, p_cam))
    assert np.percentile(dist, 99) < 0.002


def test_instance_buffer_background_and_table():
    _, _, _, frame = _mug_frame()
    assert set(np.unique(frame.instance)) == {-1, 0}
    table = (frame.instance == -1) & (frame.depth_m > 0)
    room = frame.depth_m == 0
    assert table.mean() > 0.3 and room.mean() > 0.05
    assert np.all(frame.cos_incidence[room] == 0) and np.all(frame.cos_incidence[~room] > 0)


def test_shading_lights_faces_toward_the_light_and_casts_shadows():
    _, _, _, frame = _mug_frame()
    grey = frame.rgb.astype(float).mean(axis=2)
    table = (frame.instance == -1) & (frame.depth_m > 0)
    ratio = grey[table] / np.maximum(frame.albedo[table] * 255.0, 1.0)
    # Lit table pixels are brighter than their albedo times the ambient share; shadowed ones are not.
    assert ratio.max() > 0.9 and ratio.min() < 0.5


def test_render_is_deterministic():
    a, b = _mug_frame()[3], _mug_frame()[3]
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth_m, b.depth_m)


def test_corner_normals_are_smooth_on_a_sphere_and_flat_on_a_box():
    v, f = shapes.sphere_mesh(0.05)
    radial = v[f] / np.linalg.norm(v[f], axis=2, keepdims=True)
    angle = np.degrees(np.arccos(np.clip(np.sum(corner_normals(v, f) * radial, axis=2), -1, 1)))
    assert angle.max() < 2.0  # the sphere's own radial normals, not its facets' (11 degrees apart)
    v, f = shapes.box_mesh(0.1, 0.05, 0.02)
    face = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    assert np.allclose(corner_normals(v, f), face[:, None], atol=1e-6)


def test_a_sphere_shades_smoothly_across_its_facets():
    v, f = shapes.sphere_mesh(0.04)
    mesh = assets.RenderMesh(v, f, np.full((len(f), 3), 200, np.uint8), np.zeros(len(f), np.int32))
    T = se3.make(np.eye(3), [0.0, 0.05, 0.04])
    frame = render([(mesh, T)], camera.intrinsics(640, 360), T_TABLE_FROM_CAM, 640, 360)
    grey = frame.rgb[..., 0].astype(float)
    inside = cv2.erode((frame.instance == 0).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    # Brightness changes steadily along a row (second difference small): no steps at facet edges, which
    # flat facets give (15-17 grey levels here).
    bend = np.abs(np.diff(grey, 2, axis=1))[inside[:, 2:] & inside[:, :-2]]
    assert inside.sum() > 1000 and np.percentile(bend, 99.5) <= 4


def test_hidden_by_finds_what_a_mesh_hides_from_an_eye():
    v, f = shapes.box_mesh(0.05, 0.05, 0.05)
    box = assets.RenderMesh(
        v + np.array([0.0, 0.0, 0.5]), f, np.zeros((len(f), 3), np.uint8), np.zeros(len(f), np.int32)
    )
    points = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.3], [0.3, 0.0, 1.0]])  # behind, before, beside the box
    assert hidden_by(box, np.zeros(3), points).tolist() == [True, False, False]
