"""The tool mask's refinement: a thin handle the detector's mask lost comes back, by colour or by depth, and
neither the table nor the target is added."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mftool.perception.refine_mask import refine_mask
from mftool.perception.segment import SupportPlane

# A camera 1 m above the table, looking straight down: the support is z = 1 m in the camera frame.
K = np.array([[300.0, 0.0, 160.0], [0.0, 300.0, 120.0], [0.0, 0.0, 1.0]])
PLANE = SupportPlane(np.array([0.0, 0.0, -1.0]), 1.0)
TABLE_RGB, STEEL_RGB, WOOD_RGB = (150, 40, 50), (190, 190, 195), (115, 50, 40)


def _scene(handle_rgb: tuple[int, int, int], handle_depth_m: float):
    """rgb (240, 320, 3), depth (240, 320) m, the detector's tool mask (its head only), the target's mask and
    the true tool (head + a 3 px wide, 25 px = 8 cm long handle)."""
    rng = np.random.default_rng(0)
    rgb = np.clip(np.array(TABLE_RGB) + rng.normal(0, 6, (240, 320, 3)), 0, 255)
    depth = 1.0 + rng.normal(0, 0.0015, (240, 320))
    head = np.zeros((240, 320), bool)
    head[100:120, 100:120] = True
    handle = np.zeros_like(head)
    handle[109:112, 120:145] = True
    target = np.zeros_like(head)
    target[95:125, 149:180] = True  # a steel box just past the handle's end, standing 3 cm
    for region, colour, z in (
        (head, STEEL_RGB, 0.97),
        (handle, handle_rgb, handle_depth_m),
        (target, STEEL_RGB, 0.97),
    ):
        rgb[region] = np.array(colour) + rng.normal(0, 4, (int(region.sum()), 3))
        depth[region] = z + rng.normal(0, 0.0015, int(region.sum()))
    return np.clip(rgb, 0, 255).astype(np.uint8), depth, head, target, head | handle


@pytest.mark.parametrize(
    ("handle_rgb", "handle_depth_m"),
    [(STEEL_RGB, 1.0), (WOOD_RGB, 0.98)],
    ids=["steel-handle-without-depth", "wooden-handle-like-the-table-standing-2cm"],
)
def test_a_thin_handle_missing_from_the_mask_comes_back_and_the_table_and_target_do_not(
    handle_rgb: tuple[int, int, int], handle_depth_m: float
) -> None:
    rgb, depth, mask, target, truth = _scene(handle_rgb, handle_depth_m)
    refined = refine_mask(rgb, depth, K, PLANE, mask, target)
    handle = truth & ~mask
    assert (refined & handle).sum() >= 0.9 * handle.sum()
    assert (refined >= mask).all()
    assert not (refined & target).any()
    # A pixel of edge here and there, as a detector's mask has; no table farther out.
    assert not (refined & ~cv2.dilate(truth.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)).any()
    np.testing.assert_array_equal(refine_mask(rgb, depth, K, PLANE, mask, target), refined)


def test_a_table_coloured_flat_handle_is_not_invented() -> None:
    """A 'handle' that neither looks like the tool nor stands out of the table is table: nothing is added."""
    rgb, depth, mask, target, _ = _scene(TABLE_RGB, 1.0)
    refined = refine_mask(rgb, depth, K, PLANE, mask, target)
    ring = cv2.dilate(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    assert not (refined & ~ring).any()
