"""How far the held section may reach across the fingers, by free-space carving: an honest upper bound for
the Franka Hand's pre-grasp opening where a single view sees only part of the section.

A point in the pads' box may hold the tool's material unless the camera saw past it: it projects into the
tool's unseen outline (:func:`mftool.stages.plan.silhouette.unseen_outline`: the depth outline and the
pixels beside it without depth) and lies no nearer the camera than the depth seen there (less
``tolerance_m``, the depth's noise and drift), above the table. Elsewhere the camera's line of sight
passed the point on its way to the table or the background. The far side a view does not see is bounded
so by the silhouette's cone behind the seen front, which a drift of the whole depth image does not move:
the sample ladle's 10 mm handle lay 5-6 mm behind its seen points.

The material counted is what continues, along the closing direction, from the planned section (within
half its width of the fingers' middle): another part of the tool in the box further out is not the held
section (the fingers' way in is collision-checked on the points).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from mftool import robot
from mftool.geometry import pinhole, se3
from mftool.stages.plan.silhouette import View, unseen_outline

#: Candidates carved at once (bounds the grid's memory: each holds a few thousand points).
CHUNK = 128


def may_hold(view: View, p_base: np.ndarray, table_z: float, tolerance_m: float) -> np.ndarray:
    """(...,) True where the base-frame points ``p_base`` (..., 3) may hold the tool's material in ``view``
    (its mask the tool's unseen outline), above the table at base height ``table_z`` (see the module
    docstring)."""
    depth = np.asarray(view.depth_m, dtype=float)
    p = se3.apply(view.T_cam_from_base, p_base)
    front = p[..., 2] > 1e-6
    uv = np.floor(pinhole.project(view.camera, np.where(front[..., None], p, 1.0))).astype(np.int64)
    h, w = depth.shape
    out = np.zeros(p.shape[:-1], bool)
    # The four pixels around the point's projection: the tool may cover part of a pixel whose centre the
    # camera saw past (an edge is anywhere in its pixel).
    for du, dv in ((0, 0), (1, 0), (0, 1), (1, 1)):
        u, v = uv[..., 0] + du, uv[..., 1] + dv
        inside = front & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        u, v = np.where(inside, u, 0), np.where(inside, v, 0)
        seen = depth[v, u]
        behind = (seen <= 0) | (p[..., 2] >= seen - tolerance_m)
        out |= inside & view.tool_mask[v, u] & behind
    return out & (p_base[..., 2] > table_z)


def section_reach(
    view: View,
    T_base_from_ee: np.ndarray,
    width_m: np.ndarray,
    table_z: float,
    *,
    reach_m: float = 0.06,
    step_m: float = 0.001,
    tolerance_m: float = 0.008,
) -> np.ndarray:
    """(C,) how far (m) from the fingers' middle the held section may reach across them (along y), for the
    end effector at ``T_base_from_ee`` (C, 4, 4) closing on a section ``width_m`` (C,) wide centred
    between the pads, up to ``reach_m``; the pads' box sampled every ``step_m`` across, at its middle and
    sides along x and every 2 mm along z. Without a depth image, half of ``width_m``."""
    width_m = np.asarray(width_m, dtype=float)
    if view.depth_m is None:
        return width_m / 2
    most = unseen_outline(view)
    y = np.arange(-round(reach_m / step_m), round(reach_m / step_m) + 1) * step_m
    x = np.array([-1.0, 0.0, 1.0]) * robot.FINGER_WIDTH_M / 2
    z = np.arange(-robot.PAD_LENGTH_M / 2, robot.PAD_LENGTH_M / 2 + 1e-9, 0.002)
    grid = np.stack(np.meshgrid(x, z, y, indexing="ij"), axis=-1)  # (X, Z, Y, 3) in the ee frame
    runs = np.zeros((3, 3, 3), bool)
    runs[1, 1, :] = True  # material continues along y only
    out = np.empty(len(T_base_from_ee))
    for s in range(0, len(T_base_from_ee), CHUNK):
        T = T_base_from_ee[s : s + CHUNK]
        p = np.einsum("cij,xzyj->cxzyi", T[:, :3, :3], grid) + T[:, None, None, None, :3, 3]
        held = may_hold(most, p, table_z, tolerance_m).reshape(-1, len(z), len(y))
        labels, _ = ndimage.label(held, structure=runs)
        seed = np.abs(y) <= np.repeat(width_m[s : s + CHUNK], len(x))[:, None, None] / 2
        keep = np.zeros(labels.max() + 1, bool)
        keep[np.unique(labels[held & seed])] = True
        keep[0] = False
        far = np.where(keep[labels], np.abs(y), 0.0).reshape(len(T), -1).max(axis=1)
        out[s : s + CHUNK] = np.maximum(far, width_m[s : s + CHUNK] / 2)
    return out
