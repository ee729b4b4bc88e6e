"""The target frame (paper appendix A, "Target Frame Detection"): PCA of the target's segmented points.

The origin is the centre of the points' 3D bounding box, taken in the PCA frame (a single view sees only part
of the target, and an axis-aligned box in the camera frame would be rotated with it); z is the principal axis
closest to the support's normal, pointing away from the support (up for a bowl on a table, out of the wall for
a board on a wall); x is the principal axis of largest spread left, y = z x x.
"""

from __future__ import annotations

import numpy as np


def _points(points: np.ndarray, what: str, minimum: int = 3) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{what}: expected shape (P, 3), got {p.shape}")
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) < minimum:
        raise ValueError(f"{what}: expected at least {minimum} finite points, got {len(p)}")
    return p


def principal_axes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """PCA of ``points`` (P, 3): (centroid (3,), axes (3, 3) with unit columns in order of decreasing spread,
    right-handed, and the standard deviations (3,) along them (m)). Non-finite rows are ignored. The sign of
    each axis is arbitrary but deterministic."""
    p = _points(points, "points")
    c = p.mean(axis=0)
    w, V = np.linalg.eigh(np.cov((p - c).T))
    order = np.argsort(w)[::-1]
    w, V = w[order], V[:, order]
    for i in range(2):  # a deterministic sign: the largest component positive
        if V[np.argmax(np.abs(V[:, i])), i] < 0:
            V[:, i] = -V[:, i]
    V[:, 2] = np.cross(V[:, 0], V[:, 1])
    return c, V, np.sqrt(np.maximum(w, 0.0))


def box_in_frame(points: np.ndarray, R: np.ndarray, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The bounding box of ``points`` (P, 3) in the frame with axes ``R`` (3, 3, columns) at ``origin`` (3,):
    (lo (3,), hi (3,)) in that frame's coordinates."""
    q = (_points(points, "points", 1) - origin) @ np.asarray(R, dtype=float)
    return q.min(axis=0), q.max(axis=0)


def target_frame(
    points: np.ndarray,
    support_normal: np.ndarray,
    *,
    support_point: np.ndarray | None = None,
    snap_deg: float = 30.0,
) -> np.ndarray:
    """T_frame_from_target (4, 4): the target frame of the target's points ``points`` (P, 3), given the support's
    normal ``support_normal`` (3,) (any length), both in the same frame (for example the camera's).

    z is the principal axis closest to the normal, oriented to agree with ``support_normal`` (pass the normal
    that points from the support toward the target: up from a table, out of a wall). x is the principal axis of
    largest spread among the other two, y = z x x. The origin is the centre of the points' bounding box in
    this frame; with ``support_point`` (3,) (a point on the support plane) the box reaches down to the plane
    along z, as the hidden underside of a target resting on it does. Where the chosen axis lies within
    ``snap_deg`` of the normal, z is the normal itself and x the principal axis of the points across it: one
    view sees a part of the target whose spread tilts its principal axes by 5-15 degrees (the inside of a
    bowl's far wall, the outside of its near wall), while a target resting on its support stands along the
    support's normal. ``snap_deg=0`` keeps the principal axis."""
    p = _points(points, "target points")
    nrm = np.asarray(support_normal, dtype=float).reshape(3)
    if not np.linalg.norm(nrm) > 1e-12:
        raise ValueError("support_normal has zero length")
    nrm = nrm / np.linalg.norm(nrm)
    c, V, _ = principal_axes(p)
    k = int(np.argmax(np.abs(V.T @ nrm)))
    z = V[:, k] * np.sign(V[:, k] @ nrm)
    x = V[:, next(i for i in range(3) if i != k)]
    if np.degrees(np.arccos(min(1.0, abs(float(V[:, k] @ nrm))))) < snap_deg:
        z = nrm
        flat = p - np.outer((p - c) @ z, z)
        _, Vf, _ = principal_axes(flat + 1e-9 * z)
        x = Vf[:, 0] - (Vf[:, 0] @ z) * z
        x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z], axis=-1)
    lo, hi = box_in_frame(p, R, c)
    if support_point is not None:
        z_support = (np.asarray(support_point, dtype=float).reshape(3) - c) @ z
        lo[2] = min(lo[2], z_support)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = c + R @ ((lo + hi) / 2)
    return T


def largest_cluster(points: np.ndarray, *, voxel_m: float = 0.006, min_per_voxel: int = 1) -> np.ndarray:
    """The points (K, 3) of the largest 26-connected cluster of ``voxel_m`` voxels holding at least
    ``min_per_voxel`` of ``points`` (P, 3): a segmented depth cloud without its flying pixels (the streaks a
    time-of-flight camera leaves along the rays at a mask's edge) and stray background. All points when no
    voxel is that full."""
    p = _points(points, "points", 1)
    keys = np.floor(p / voxel_m).astype(np.int64)
    uniq, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    dense = np.flatnonzero(counts >= min_per_voxel)
    if len(dense) == 0:
        return p
    index = {tuple(uniq[i]): i for i in dense}
    steps = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)]
    label = {}
    sizes = []
    for start in dense:
        if start in label:
            continue
        k = len(sizes)
        label[start], stack, size = k, [start], 0
        while stack:
            i = stack.pop()
            size += counts[i]
            x, y, z = uniq[i]
            for a, b, c in steps:
                j = index.get((x + a, y + b, z + c))
                if j is not None and j not in label:
                    label[j] = k
                    stack.append(j)
        sizes.append(size)
    best = int(np.argmax(sizes))
    keep = np.array([label.get(i, -1) == best for i in range(len(uniq))])
    return p[keep[inverse]]
