"""Obstacles as 3D bounding boxes, and the clearance rows the trajectory optimiser keeps (paper appendix C).

The tool is a set of points fixed in its function frame. A point keeps its clearance from a box when it lies
beyond one of the box's faces, inflated by the clearance: n_f . x >= n_f . o + h_f + clearance, with n_f
the face's outward normal, o the box centre and h_f its half extent along n_f. That is conservative (a
point off a corner is kept farther than it need be) and linear in x, so for a fixed face the optimiser's
constraint is smooth. Which face each point uses is chosen per step from the trajectory it is linearised
about: the face it is farthest beyond (or least inside). Only the ``rows`` nearest pairs of (point, box)
of each step become constraints; the optimiser checks every point against every box afterwards and solves
again with the rows its solution came near.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.geometry import se3


@dataclass(frozen=True)
class Box:
    """An obstacle's bounding box: its centre and axes ``T_frame_from_box`` (4, 4) in the planning frame, half
    extents ``half_m`` (3,), the ``clearance_m`` the tool keeps from it, and ``exempt``: inclusive ranges of
    steps (first, last) in which it is no obstacle (an intended contact, such as a knife's edge on the board
    around the function keyframe, or a tool resting beside it at the start). A ``grounded`` box stands on the
    support (its -z face on it): no clearance row uses its underside, so a point inside it is pushed out over
    the top or a side, never down into the table."""

    name: str
    T_frame_from_box: np.ndarray
    half_m: np.ndarray
    clearance_m: float = 0.01
    exempt: tuple[tuple[int, int], ...] = ()
    grounded: bool = False

    @classmethod
    def around(
        cls,
        name: str,
        points: np.ndarray,
        *,
        R: np.ndarray | None = None,
        clearance_m: float = 0.01,
        exempt: tuple[tuple[int, int], ...] = (),
    ) -> Box:
        """The box of ``points`` (P, 3) along the axes of ``R`` (3, 3; default: the planning frame's)."""
        R = np.eye(3) if R is None else np.asarray(R, dtype=float)
        q = np.asarray(points, dtype=float) @ R
        lo, hi = q.min(axis=0), q.max(axis=0)
        return cls(name, se3.make(R, R @ (0.5 * (lo + hi))), 0.5 * (hi - lo), clearance_m, exempt)

    def active(self, steps: np.ndarray) -> np.ndarray:
        """(S,) True at the steps (S,) where the box is an obstacle."""
        steps = np.asarray(steps)
        active = np.ones(steps.shape, bool)
        for first, last in self.exempt:
            active &= (steps < first) | (steps > last)
        return active

    def _in_box(self, x: np.ndarray) -> np.ndarray:
        """Points ``x`` (..., 3) in the box's frame (..., 3)."""
        return (np.asarray(x, dtype=float) - self.T_frame_from_box[:3, 3]) @ self.T_frame_from_box[:3, :3]

    def face_separation(self, x: np.ndarray) -> np.ndarray:
        """How far points ``x`` (..., 3) lie beyond each of the six faces (..., 6), in the order +x, +y, +z,
        -x, -y, -z (negative: on the box's side of that face)."""
        q = self._in_box(x)
        return np.concatenate([q - self.half_m, -q - self.half_m], axis=-1)

    def distance(self, x: np.ndarray) -> np.ndarray:
        """Signed distance (...,) of points ``x`` (..., 3) from the box (negative inside), m."""
        q = np.abs(self._in_box(x)) - self.half_m
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        return outside + np.minimum(q.max(axis=-1), 0.0)

    def face_normals(self) -> np.ndarray:
        """The six outward face normals (6, 3) in the planning frame, in the order of :meth:`face_separation`."""
        R = self.T_frame_from_box[:3, :3]
        return np.concatenate([R.T, -R.T])

    def face_offsets(self) -> np.ndarray:
        """(6,) n_f . o + h_f + clearance: the inflated face planes, along :meth:`face_normals`."""
        o = self.T_frame_from_box[:3, 3]
        return self.face_normals() @ o + np.concatenate([self.half_m, self.half_m]) + self.clearance_m


@dataclass(frozen=True)
class ClearanceRows:
    """Per step, ``rows`` linear constraints n . (p^t + R^t c) >= d: tool points ``c`` (N, rows, 3) in the
    function frame, normals ``n`` (N, rows, 3) and offsets ``d`` (N, rows); ``box`` (N, rows) the index of each
    row's box, -1 for an unused row (n = 0, d = -1: always met)."""

    c: np.ndarray
    n: np.ndarray
    d: np.ndarray
    box: np.ndarray


def tool_points_at(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The tool's points (P, 3), given in its function frame, at the poses ``T`` (N, 4, 4): (N, P, 3)."""
    return points @ np.swapaxes(T[:, :3, :3], -1, -2) + T[:, None, :3, 3]


def clearance_rows(
    boxes: tuple[Box, ...],
    T: np.ndarray,
    points: np.ndarray,
    free: np.ndarray,
    rows: int,
    screen_m: float,
    keep: ClearanceRows | None = None,
) -> ClearanceRows:
    """The clearance rows for the trajectory ``T`` (N, 4, 4) of the tool whose points are ``points`` (P, 3)
    (function frame): at each step where ``free`` (N,) is True, the ``rows`` (point, box) pairs nearest
    their inflated box among those within ``screen_m`` of it, each on the face it is farthest beyond.
    Rows of ``keep`` (an earlier round's) fill the slots left, on their earlier faces, so a round adds what
    the last solution came near without dropping what held it off while there is room."""
    n_steps, n_points = len(T), len(points)
    x = tool_points_at(T, points)
    steps = np.arange(n_steps)
    gaps, faces = [], []
    for box in boxes:
        sep = box.face_separation(x) - box.clearance_m  # (N, P, 6)
        if box.grounded:
            sep[..., 5] = -np.inf  # its underside lies on the support: nothing passes beneath it
        face = np.argmax(sep, axis=-1)
        gap = np.take_along_axis(sep, face[..., None], axis=-1)[..., 0]
        gap[~(free & box.active(steps))] = np.inf
        gaps.append(gap)
        faces.append(face)
    gap = np.concatenate(gaps, axis=1) if boxes else np.full((n_steps, 0), np.inf)  # (N, B * P)
    face = np.concatenate(faces, axis=1) if boxes else np.zeros((n_steps, 0), int)
    normals = [b.face_normals() for b in boxes]
    offsets = [b.face_offsets() for b in boxes]
    out = ClearanceRows(
        np.zeros((n_steps, rows, 3)),
        np.zeros((n_steps, rows, 3)),
        -np.ones((n_steps, rows)),
        -np.ones((n_steps, rows), int),
    )
    # Per step the nearest pairs first (a stable sort: ties in the order of boxes, then points), those within
    # the screen distance, at most ``rows`` of them.
    nearest = np.argsort(gap, axis=1, kind="stable")[:, :rows]  # (N, <= rows)
    used = np.take_along_axis(gap, nearest, axis=1) < screen_m
    t_, slot_ = np.nonzero(used)
    k = nearest[t_, slot_]
    b_, j_ = np.divmod(k, n_points)
    f_ = face[t_, k]
    if len(k):
        out.c[t_, slot_] = points[j_]
        out.n[t_, slot_] = np.concatenate(normals)[6 * b_ + f_]
        out.d[t_, slot_] = np.concatenate(offsets)[6 * b_ + f_]
        out.box[t_, slot_] = b_
    if keep is None:
        return out
    filled = used.sum(axis=1)
    for t in np.flatnonzero(np.any(keep.box >= 0, axis=1) & (filled < rows)):
        slot = int(filled[t])
        taken = set(zip(b_[t_ == t].tolist(), j_[t_ == t].tolist(), strict=True))
        for r in np.flatnonzero(keep.box[t] >= 0):
            j = int(np.flatnonzero(np.all(points == keep.c[t, r], axis=1))[0])
            if slot >= rows or (int(keep.box[t, r]), j) in taken:
                continue
            out.c[t, slot], out.n[t, slot], out.d[t, slot] = keep.c[t, r], keep.n[t, r], keep.d[t, r]
            out.box[t, slot] = keep.box[t, r]
            slot += 1
    return out
