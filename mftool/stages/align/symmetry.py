"""Symmetry repositioning (paper appendix C): a target that looks the same turned about its up axis lets the
demonstration be turned with it, so the test tool approaches from its own side.

Both target frames are built the same way (z up from the support, x the largest spread), so a bowl's x is
wherever its points' spread happened to put it, and a board's x is its long side with either sign: the
demo's keyframe is known only up to the target's symmetry, a turn about z: any turn for a target of
revolution, a half turn for any other. A function that acts at one point from above (pound) keeps under any
turn whatever the target. :func:`target_symmetry` reads the symmetry and its axis off the function and the
target's points, :func:`repositioning` picks the symmetry rotation R_sym about the target's z that
turns the side the demo tool's hand lies on at the keyframe (:func:`hand_side`) toward the side the test
tool rests on (its function point q_func^0 seen from the target's axis), and the keyframe's goal is turned
by it about the target's axis (the demo target's axis carried onto the scene target's): the robot's hand
stays on its own side of the target.
"""

from __future__ import annotations

import numpy as np

from mftool.geometry import so3
from mftool.geometry.function_frame import FunctionFrame

#: The order of a target symmetric under every turn about its z axis (a bowl, a plate, a tub).
REVOLUTION = 0
#: Functions that act at one point from above (a hammer's face onto a nail's head): any turn about the
#: target's up axis keeps them, whatever the rest of the target looks like (a nail block is a box).
POINT_FUNCTIONS = ("pound",)
#: Angular sectors the outline of the target's top (what lies within TOP_BAND_M of its highest points: a
#: bowl's rim, a board's top face, clear of the flying pixels along its sides) is read in; a target is of
#: revolution when at least ROUND_SECTORS of them see it and its radius' 80th percentile over them is within
#: ROUND_RATIO of its 20th.
SECTORS = 24
TOP_BAND_M = 0.015
ROUND_SECTORS = 16
ROUND_RATIO = 1.15


def outline_radii(xy: np.ndarray) -> np.ndarray:
    """The outline's radius (m, the 90th percentile of the points' radii) of the points ``xy`` (P, 2) in each
    of SECTORS angular sectors about the origin; NaN in a sector with fewer than 3 points."""
    sector = ((np.arctan2(xy[:, 1], xy[:, 0]) + np.pi) / (2 * np.pi) * SECTORS).astype(int) % SECTORS
    r = np.linalg.norm(xy, axis=1)
    return np.array(
        [np.percentile(r[sector == s], 90) if np.sum(sector == s) >= 3 else np.nan for s in range(SECTORS)]
    )


def top_xy(target_points: np.ndarray) -> np.ndarray:
    """The horizontal positions (K, 2) of the target's top: its finite points (P, 3) within TOP_BAND_M of
    its highest (the 99th percentile of their heights)."""
    p = np.asarray(target_points, dtype=float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    return p[p[:, 2] >= np.percentile(p[:, 2], 99) - TOP_BAND_M, :2]


def circle_centre(xy: np.ndarray) -> np.ndarray:
    """The centre (2,) of the circle fitted to points ``xy`` (K, 2), K >= 3, by linear least squares (Kasa's
    fit: it needs no start and takes an arc as well as a ring)."""
    A = np.column_stack([2.0 * xy, np.ones(len(xy))])
    sol, *_ = np.linalg.lstsq(A, np.sum(xy**2, axis=1), rcond=None)
    return sol[:2]


def _round_about(xy: np.ndarray, centre: np.ndarray) -> bool:
    radii = outline_radii(xy - centre)
    radii = radii[np.isfinite(radii)]
    return len(radii) >= ROUND_SECTORS and np.percentile(radii, 80) <= ROUND_RATIO * np.percentile(radii, 20)


def target_symmetry(target_points: np.ndarray, function: str = "") -> tuple[int, np.ndarray]:
    """How the target with points ``target_points`` (P, 3) (target frame) repeats about a vertical axis for
    ``function``, and where that axis is, (order, axis_xy (2,)): REVOLUTION about the centre of the circle its
    top's outline makes, when it makes one (a bowl's rim: one view's target frame may sit centimetres off
    it); REVOLUTION about its top's middle for one of POINT_FUNCTIONS; else 2 about the frame's z axis. Two,
    because the target frame itself knows its x axis only up to its sign (the largest spread has two ends):
    a board, a block or a tray is the same turned half a turn, and for a target that is not, one view cannot
    tell its ends apart either (pass ``--symmetry none`` to keep the demo's side)."""
    p = np.asarray(target_points, dtype=float).reshape(-1, 3)
    top = top_xy(p)
    if len(p) >= 3 * SECTORS and len(top) >= 3:
        centre = circle_centre(top)
        if _round_about(top, centre):
            return REVOLUTION, centre
    if function in POINT_FUNCTIONS and len(top):
        return REVOLUTION, np.median(top, axis=0)
    return 2, np.zeros(2)


#: A function point this far (m) from the target's axis at the keyframe marks the hand's side: a person works
#: on the near side of a target (a spoon dug in beside the near wall, a brush set down behind the crumbs).
OFF_AXIS_M = 0.03
#: Else the tool's hand side (u - v)/2 does, where its horizontal part is at least this long.
MIN_HORIZONTAL = 0.2


def _horizontal(d: np.ndarray, shortest: float) -> np.ndarray | None:
    h = np.array([d[0], d[1], 0.0])  # d: (2,) or (3,)
    return h / np.linalg.norm(h) if np.linalg.norm(h) >= shortest else None


def hand_side(frame: FunctionFrame, axis_xy: np.ndarray) -> np.ndarray:
    """The horizontal direction (3,) toward the side of the target the hand works from, read off a keyframe's
    function frame Pi (fields (3,), target frame) and the target's vertical axis at ``axis_xy`` (2,): the
    side of the axis the function point is on when it is OFF_AXIS_M off it, else toward the grasp and away
    from the working end, (u - v)/2; zero when neither says."""
    side = _horizontal(np.asarray(frame.origin, float)[:2] - axis_xy, OFF_AXIS_M)
    if side is None:
        back = (np.asarray(frame.u, float) - np.asarray(frame.v, float)) / 2.0
        side = _horizontal(back, MIN_HORIZONTAL)
    return np.zeros(3) if side is None else side


def repositioning(order: int, demo_side: np.ndarray, test_side: np.ndarray) -> np.ndarray:
    """R_sym (3, 3): the turn about z among the symmetry's (any for REVOLUTION, multiples of 2 pi / order
    otherwise) that brings the horizontal direction of ``demo_side`` (3,) closest to that of ``test_side``
    (3,). Identity for order 1 or when either is vertical."""
    a, b = (np.asarray(x, dtype=float)[:2] for x in (demo_side, test_side))
    if order == 1 or min(np.linalg.norm(a), np.linalg.norm(b)) < 1e-6:
        return np.eye(3)
    want = np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0])
    if order != REVOLUTION:
        step = 2 * np.pi / order
        want = step * np.round(want / step)
    return so3.exp(np.array([0.0, 0.0, want]))
