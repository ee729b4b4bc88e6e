"""Trajectory warping (paper appendix C): the demo's function frames Pi_H^t, adapted to the test scene.

1. Symmetry repositioning: Pi_H^t <- R_sym Pi_H^t, for a target symmetric under R_sym (a bowl under any turn
   about its axis), so the test tool may come from a more feasible side.
2. Pre-processing: Pi_align^t = R_align(theta) Pi_H^t, theta the angle between the initial function points
   p_func^0 and q_func^0 about one of the target frame's principal axes.
3. Transformation: Pi_warp^t = s Pi_align^t + t (positions scaled by s, rotations kept), with the
   translation t that puts the warped function point at the function keyframe onto Pi_func's origin.

Rotations turn about the target frame's origin (the frame every pose here is in).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.geometry import se3, so3

AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class WarpConfig:
    """``symmetry_deg``: R_sym, a turn about ``symmetry_axis`` (0: none); ``align_axis``: the principal axis
    R_align(theta) turns about, or None for no pre-processing rotation; ``scale``: s."""

    symmetry_deg: float = 0.0
    symmetry_axis: str = "z"
    align_axis: str | None = None
    scale: float = 1.0


def _axis(name: str) -> np.ndarray:
    if name not in AXES:
        raise ValueError(f"axis {name!r}: expected one of {', '.join(AXES)}")
    return np.eye(3)[AXES[name]]


def align_angle(p_func0: np.ndarray, q_func0: np.ndarray, axis: str) -> float:
    """theta (rad): the signed angle about ``axis`` from the demo's initial function point ``p_func0`` (3,)
    to the test tool's ``q_func0`` (3,), both seen from the target frame's origin; 0 when either lies on
    the axis."""
    a = _axis(axis)
    p, q = (np.asarray(v, dtype=float) - np.dot(v, a) * a for v in (p_func0, q_func0))
    if np.linalg.norm(p) < 1e-9 or np.linalg.norm(q) < 1e-9:
        return 0.0
    return float(np.arctan2(np.dot(np.cross(p, q), a), np.dot(p, q)))


def warp(
    T_demo: np.ndarray, q_func0: np.ndarray, T_func: np.ndarray, t_f: int, config: WarpConfig = WarpConfig()
) -> np.ndarray:
    """Pi_warp^t (N, 4, 4) from the demo's function frames ``T_demo`` (N, 4, 4) (origins p_func^t), the test
    tool's initial function point ``q_func0`` (3,), and the function keyframe ``T_func`` (4, 4) at ``t_f``."""
    T = np.asarray(T_demo, dtype=float)
    R_sym = so3.exp(np.radians(config.symmetry_deg) * _axis(config.symmetry_axis))
    T = se3.make(R_sym, np.zeros(3)) @ T
    if config.align_axis is not None:
        theta = align_angle(T[0, :3, 3], q_func0, config.align_axis)
        T = se3.make(so3.exp(theta * _axis(config.align_axis)), np.zeros(3)) @ T
    out = T.copy()
    out[:, :3, 3] = config.scale * T[:, :3, 3]
    out[:, :3, 3] += np.asarray(T_func, dtype=float)[:3, 3] - out[t_f, :3, 3]
    return out


def symmetry_turn(T_warp: np.ndarray, T_func: np.ndarray, t_f: int) -> np.ndarray:
    """The warped frames ``T_warp`` (N, 4, 4) turned about the vertical (the target frame's z) through the
    function keyframe ``T_func`` (4, 4) by the turn align gave it: (N, 4, 4), the function point at ``t_f``
    on Pi_func's origin.

    Align turns its goal by the target's symmetry (a nail's, a bowl's) before it refines it, so Pi_func
    differs from the warped demo's frame at t_f by D = R_func (R_warp^{t_f})^T: that turn about z and what
    the refinement changed. The twist of D about z (its swing-twist split) is the symmetry repositioning
    R_sym of appendix C, applied here to every frame, positions and orientations alike; the rest (a refined
    attitude) is :func:`keyframe_turn`'s."""
    T = np.asarray(T_warp, dtype=float)
    T_func = np.asarray(T_func, dtype=float)
    q = so3.to_quat(T_func[:3, :3] @ T[t_f, :3, :3].T)  # [x, y, z, w]
    Z = se3.make(so3.exp(np.array([0.0, 0.0, 2.0 * np.arctan2(q[2], q[3])])), np.zeros(3))
    pivot = se3.make(np.eye(3), T_func[:3, 3])
    return pivot @ Z @ se3.make(np.eye(3), -T[t_f, :3, 3]) @ T


def keyframe_turn(T_ref: np.ndarray, T_func: np.ndarray, t_f: int) -> np.ndarray:
    """The frames ``T_ref`` (N, 4, 4) with every orientation turned in the tool's own frame by the turn
    C = (R_ref^{t_f})^T R_func that carries the frame at ``t_f`` onto the function keyframe ``T_func``
    (4, 4): (N, 4, 4), positions kept. What align's refinement changed about the tool's attitude at t_f (a
    mallet's face turned down onto the nail where the hammer's frame tilted it) then holds at every frame,
    and each frame's rotation relative to the keyframe, R^t (R^{t_f})^T, is the demo's: the second and
    third strikes come down as the first, not at the demo's own tilt of a differently shaped tool."""
    T = np.asarray(T_ref, dtype=float).copy()
    C = T[t_f, :3, :3].T @ np.asarray(T_func, dtype=float)[:3, :3]
    T[:, :3, :3] = T[:, :3, :3] @ C
    return T
