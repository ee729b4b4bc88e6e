"""Support plane and depth-only frame-0 masks on synthetic plane + box depth images."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mftool.errors import InputError
from mftool.geometry import pinhole, so3
from mftool.perception.segment import SupportPlane, auto_masks, fit_support_plane, off_support, tool_cloud

H, W = 120, 160
K = np.array([[150.0, 0.0, 80.0], [0.0, 150.0, 60.0], [0.0, 0.0, 1.0]])
#: A table 0.6 m in front of the camera along its axis, tilted 30 degrees about the camera's x axis.
N = so3.exp(np.radians([30.0, 0.0, 0.0])) @ np.array([0.0, 0.0, -1.0])
D = 0.6


def _plane_depth() -> np.ndarray:
    """Depth (H, W) of the plane N . p + D = 0 along each pixel's ray."""
    v, u = np.mgrid[0:H, 0:W]
    rays = pinhole.backproject(K, np.stack([u, v], -1), np.ones((H, W)))
    return (-D / (rays @ N)).astype(np.float32)


def _with_boxes(depth: np.ndarray, boxes: list[tuple[int, int, int, int, float]]) -> np.ndarray:
    """Boxes (u0, v0, u1, v1, height m) standing out of the plane toward the camera."""
    out = depth.copy()
    for u0, v0, u1, v1, h in boxes:
        out[v0:v1, u0:u1] -= h
    return out


def test_plane_fit_recovers_a_tilted_table_and_orients_toward_the_camera():
    rng = np.random.default_rng(0)
    depth = _with_boxes(_plane_depth(), [(60, 50, 80, 70, 0.05)])
    depth = depth + rng.normal(0, 0.001, depth.shape).astype(np.float32)
    depth[rng.random(depth.shape) < 0.4] = 0  # 40 % holes
    plane = fit_support_plane(K, depth, seed=0)
    assert isinstance(plane, SupportPlane)
    assert np.degrees(np.arccos(np.clip(plane.normal @ N, -1, 1))) < 1.0
    assert abs(plane.offset - D) < 0.005
    assert plane.distance(np.zeros((1, 3)))[0] > 0  # the camera is on the positive side


def test_plane_fit_gives_the_same_bits_every_call_whichever_triple_wins():
    rng = np.random.default_rng(0)
    depth = _with_boxes(_plane_depth(), [(60, 50, 80, 70, 0.05)])
    depth = depth + rng.normal(0, 0.001, depth.shape).astype(np.float32)
    first = fit_support_plane(K, depth)
    for _ in range(20):
        again = fit_support_plane(K, depth)
        assert again.normal.tobytes() == first.normal.tobytes() and again.offset == first.offset
    for seed in range(1, 6):  # another RANSAC winner, the same refined plane
        other = fit_support_plane(K, depth, seed=seed)
        assert np.degrees(np.arccos(min(1.0, other.normal @ first.normal))) < 1e-5
        assert abs(other.offset - first.offset) < 1e-8


def test_plane_fit_is_not_tilted_by_a_far_strip_just_off_the_table():
    # The far 20 rows 7 mm nearer (a shelf behind the table): a RANSAC plane through table and strip holds
    # both in its 6 mm band, and least squares on that band kept 0.25-0.45 degrees and 2-4 mm of its tilt
    # (Open3D's segment_plane plus one refit, five seeds); the biweight settles on the table.
    rng = np.random.default_rng(0)
    depth = _with_boxes(_plane_depth(), [(0, 0, W, 20, 0.007)])
    depth = depth + rng.normal(0, 0.001, depth.shape).astype(np.float32)
    for seed in range(3):
        plane = fit_support_plane(K, depth, seed=seed)
        assert np.degrees(np.arccos(min(1.0, plane.normal @ N))) < 0.02
        assert abs(plane.offset - D) < 0.0002


def test_plane_fit_takes_the_table_over_a_large_box_top_beside_it():
    # A box top 8 cm up covering 40 % of the image: the trials ranked on a sample still pick the table.
    rng = np.random.default_rng(1)
    depth = _with_boxes(_plane_depth(), [(0, 0, 64, H, 0.08)])
    depth = depth + rng.normal(0, 0.001, depth.shape).astype(np.float32)
    plane = fit_support_plane(K, depth, seed=3)
    assert np.degrees(np.arccos(np.clip(plane.normal @ N, -1, 1))) < 0.1
    assert abs(plane.offset - D) < 0.0005


def test_auto_masks_take_the_moved_object_as_the_tool():
    base = _plane_depth()
    target = (20, 40, 60, 80, 0.04)
    frames = [_with_boxes(base, [target, (100, 50, 115, 65, 0.03)])]
    for i in range(1, 5):  # the tool lifts and moves toward the target
        frames.append(_with_boxes(base, [target, (100 - 8 * i, 50, 115 - 8 * i, 65, 0.03 + 0.02 * i)]))
    plane = fit_support_plane(K, frames[0])
    masks = auto_masks(K, frames, plane)
    assert set(masks) == {"tool", "target"}
    _, tool_u = np.nonzero(masks["tool"])
    _, target_u = np.nonzero(masks["target"])
    assert 100 <= tool_u.mean() <= 115 and 20 <= target_u.mean() <= 60
    assert not (masks["tool"] & masks["target"]).any()


def test_auto_masks_refuse_an_empty_table():
    base = _plane_depth()
    plane = fit_support_plane(K, base)
    with pytest.raises(InputError, match="auto masks"):
        auto_masks(K, [base, base], plane)


def test_plane_fit_refuses_an_image_without_depth():
    with pytest.raises(InputError, match="support plane"):
        fit_support_plane(K, np.zeros((H, W), np.float32))


def test_auto_masks_find_the_mug_and_the_bowl_of_the_sample_pour():
    # A person's arm at the image edge, clutter on the table, shelves behind: the mug is the object whose place
    # empties when the hand takes it away, the bowl the one it comes to.
    from mftool.log.reader import LogReader
    from mftool.stages.extract import LogVideo, first_masks

    path = Path(__file__).resolve().parents[2] / "sample_logs" / "pour_demo.mcap"
    with LogReader(path) as reader:
        video, truth = LogVideo(reader), first_masks(reader)
        n = len(video)
        depths = [video.frame(round(i * (n - 1) / 15)).depth_m for i in range(16)]  # as the stage samples
    plane = fit_support_plane(video.K, depths[0])
    found = auto_masks(video.K, depths, plane)
    for role in ("tool", "target"):
        iou = np.count_nonzero(found[role] & truth[role]) / np.count_nonzero(found[role] | truth[role])
        assert iou > 0.4, (role, iou)  # /masks are detector-like: a few pixels wider than the objects


def test_off_support_drops_the_mask_edge_that_sees_the_table_and_keeps_a_flat_interior():
    plane = SupportPlane(N, D)
    # A 3 cm tall block whose mask is 2 px too wide all round (those pixels see the table), beside a flat
    # 1 mm plate whose whole mask lies on the table.
    depth = _with_boxes(_plane_depth(), [(40, 40, 70, 70, 0.03), (100, 40, 130, 70, 0.001)])
    mask = np.zeros((H, W), bool)
    mask[38:72, 38:72] = True
    mask[40:70, 100:130] = True
    kept = off_support(K, depth, mask, plane)
    block = np.zeros((H, W), bool)
    block[40:70, 40:70] = True
    assert not (kept & mask & ~block)[:, :80].any()  # the table seen past the block's silhouette goes
    assert kept[40:70, 40:70].all()
    assert kept[43:67, 103:127].all()  # the plate's interior stays, on the table as it is
    points = tool_cloud(K, depth, mask, plane)
    assert np.all(plane.distance(points) > 0.0005)  # no point of the result lies on the table
