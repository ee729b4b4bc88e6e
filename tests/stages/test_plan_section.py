"""The held section from one RGB-D view: a round handle's width from its outline across the view, and the
mask's edge moved to the depth image's."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from mftool.geometry import pinhole, se3
from mftool.perception.footprint import completed
from mftool.stages.plan import sample_grasps
from mftool.stages.plan.carve import section_reach
from mftool.stages.plan.section import fit_section, round_section
from mftool.stages.plan.silhouette import View, depth_outline, unseen_outline

R_M, LENGTH_M = 0.012, 0.12  # a handle like the cleaver's, lying on the table along x
SIZE = (360, 640)


def _view(erode_px: int, noise_m: float, seed: int = 0) -> tuple[View, np.ndarray]:
    """The handle (axis x at height R_M) on the table z = 0, seen as the scene camera sees a tool (0.8 m
    away, 25 degrees above the table, 303 px focal length): the view (the mask ``erode_px`` off the tool's
    edge: eroded when > 0, dilated when < 0; depth with ``noise_m`` noise) and the seen points (P, 3)."""
    eye = np.array([0.3, -0.7, 0.35])
    z = -eye / np.linalg.norm(eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T_cam_from_base = se3.inverse(se3.make(np.stack([x, np.cross(z, x), z], axis=1), eye))
    K = np.array([[303.0, 0, SIZE[1] / 2], [0, 303.0, SIZE[0] / 2], [0, 0, 1.0]])
    v, u = np.mgrid[0 : SIZE[0], 0 : SIZE[1]]
    rays = (
        pinhole.backproject(K, np.stack([u, v], -1).astype(float), np.ones(SIZE))
        @ se3.inverse(T_cam_from_base)[:3, :3].T
    )  # base-frame directions, unit depth along the camera's z
    # the ray eye + t d meets the cylinder y^2 + (z - R)^2 = R^2 where a t^2 + b t + c = 0
    dy, dz = rays[..., 1], rays[..., 2]
    a, b = dy**2 + dz**2, 2 * (eye[1] * dy + (eye[2] - R_M) * dz)
    c = eye[1] ** 2 + (eye[2] - R_M) ** 2 - R_M**2
    disc = b**2 - 4 * a * c
    t_cyl = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
    t_cyl = np.where(np.abs(eye[0] + t_cyl * rays[..., 0]) <= LENGTH_M / 2, t_cyl, np.inf)
    t_table = np.where(dz < 0, -eye[2] / np.where(dz < 0, dz, -1.0), np.inf)
    tool = t_cyl < t_table
    rng = np.random.default_rng(seed)
    depth = np.where(tool, t_cyl, np.where(np.isfinite(t_table), t_table, 0.0))
    depth = np.where(depth > 0, depth + rng.normal(0.0, noise_m, SIZE), 0.0)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * abs(erode_px) + 1,) * 2)
    shifted = (cv2.erode if erode_px > 0 else cv2.dilate)(tool.astype(np.uint8), kernel) > 0
    seen = eye + depth[tool & shifted][:, None] * rays[tool & shifted]
    return View(K, shifted, T_cam_from_base, depth), seen


@pytest.mark.parametrize("erode_px", [2, -2])
def test_depth_moves_the_masks_edge_to_the_tools(erode_px):
    view, _ = _view(erode_px, noise_m=0.002)
    truth, _ = _view(0, noise_m=0.002)
    refined = depth_outline(view, table_z=0.0).tool_mask
    # Where the detector's mask is off by 2 px all round, the refined one is off by about a pixel's ring
    # at most (the table-side edge, where the tool meets the table within the lift, is given up).
    off = lambda m: int((m ^ truth.tool_mask).sum())  # noqa: E731
    assert off(refined) < 0.5 * off(view.tool_mask)


def test_a_round_handle_is_as_wide_as_its_outline_across_the_view():
    # Depth noise of 2 mm (the scene camera's is 2-3 mm at 0.8 m, smoother) and a mask eroded 2 px (5 mm):
    # a circle fitted to the seen half of the handle has no stable radius, and the mask alone is 10 mm short.
    view, seen = _view(2, noise_m=0.002)
    q_grasp = np.array([0.0, -R_M, R_M])
    section = round_section(seen, q_grasp, 0.03, depth_outline(view, table_z=0.0))
    assert section is not None
    assert abs(section.axis[0]) > 0.99
    assert section.radius_m == pytest.approx(R_M, abs=0.0015)
    d = section.centre - np.array([0.0, 0.0, R_M])
    assert np.linalg.norm(d - d[0] * np.array([1.0, 0, 0])) < 0.003
    assert abs(fit_section(seen, q_grasp, 0.03).radius_m - R_M) > 0.003
    blurred = round_section(seen, q_grasp, 0.03, view)  # the eroded mask without depth
    assert blurred is None or blurred.radius_m < R_M - 0.003


def test_a_flat_handle_is_not_taken_as_round():
    view, _ = _view(0, noise_m=0.001)
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-0.05, 0.05, 4000), rng.uniform(-0.017, 0.017, 4000)
    top = np.stack([x, y, np.full_like(x, 0.012)], axis=1)  # the top of a 34 x 12 mm bar
    near = np.stack([x, np.full_like(x, -0.017), rng.uniform(0, 0.012, 4000)], axis=1)
    assert round_section(np.concatenate([top, near]), np.array([0.0, 0.0, 0.012]), 0.03, view) is None


def _edge_dropped(view: View) -> View:
    """``view`` as the flying-pixel filter leaves it: no depth on the tool's outermost ring of pixels."""
    inner = cv2.erode(view.tool_mask.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    return dataclasses.replace(view, depth_m=np.where(view.tool_mask & ~inner, 0.0, view.depth_m))


def test_the_unseen_outline_grows_onto_pixels_without_depth_only():
    view = _edge_dropped(_view(0, noise_m=0.001)[0])
    least = depth_outline(view, table_z=0.0)
    most = unseen_outline(least).tool_mask
    assert (most & ~least.tool_mask).any()
    assert np.all(view.depth_m[most & ~least.tool_mask] <= 0)
    assert not (most & ~view.tool_mask).any()  # the table beside the handle was seen past


# Down onto the handle lying along x, the fingers closing across it (along y).
T_DOWN = se3.make(np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]), np.array([0.0, 0.0, R_M]))


@pytest.mark.parametrize("drift_m", [0.0, -0.006])
def test_the_section_may_reach_its_far_side_the_camera_did_not_see(drift_m):
    # The edge pixels lost and the whole depth image nearer by a drift: the seen points lie in front of the
    # handle, but its silhouette's cone still bounds the far side from above.
    view = _edge_dropped(_view(0, noise_m=0.001)[0])
    view = dataclasses.replace(view, depth_m=np.where(view.depth_m > 0, view.depth_m + drift_m, 0.0))
    least = depth_outline(view, table_z=0.0)
    reach = section_reach(least, T_DOWN[None], np.array([0.015]), table_z=0.0)[0]
    assert R_M <= reach < R_M + 0.015
    away = T_DOWN.copy()
    away[1, 3] = 0.1  # 10 cm beside the handle: nothing to reach but the planned section
    assert section_reach(least, away[None], np.array([0.015]), table_z=0.0)[0] == pytest.approx(0.0075)


def test_points_lifted_where_the_camera_saw_the_table_do_not_hold_the_grasp():
    # A mask 2 px wider than the handle (the transfer's refined mask added 734 px on the cut sample): the
    # transfer lifts its pixels that no point explains onto a plane 1 cm above the table, beside the handle,
    # and filled down to the table they were material between the pads (the sample cleaver's 24 mm handle
    # measured 38 mm). Their pixels' depth shows the table there: the plan drops them.
    view, seen = _view(-2, noise_m=0.001)
    points = completed(view.camera, view.T_cam_from_base, view.tool_mask, view.depth_m, seen, 0.0)
    assert np.abs(points[len(seen) :, 1]).max() > R_M + 0.02  # lifted well beside the handle
    best = sample_grasps(points, np.zeros((0, 3)), np.array([0.0, -R_M, R_M]), np.eye(4), view=view)[0]
    assert not best.rejected
    assert best.width_m == pytest.approx(2 * R_M, abs=0.003)
