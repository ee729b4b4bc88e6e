"""The three interaction primitives of function keyframe alignment (paper section 3.3), each an SE(3) motion of
the test tool, and their composition into Pi_func.

A :class:`Goal` holds what the keyframe must meet, in the scene's target frame: where the function point goes
(point: p_func^{t_f}), where the function axis points (axis: v_H^{t_f}) and the function plane's normal
(plane: n_H^{t_f}). The tool is rigid, so each primitive is a motion applied to the test tool at rest
(Pi_R^0): the axis primitive turns v_R^0 onto the goal's axis about q_func^0, the plane primitive then turns
about that axis until n_R lies on the goal's normal, and the point primitive carries q_func^0 onto the goal's
point. ``T_motion = T_point @ T_plane @ T_axis`` and ``Pi_func = T_motion Pi_R^0``. Pi_func's v and n are the
goal's; its u is the test tool's own grasp vector, carried.

Resampling (the refinement loop) draws a goal uniformly around the initial one in one primitive: the point in
a ball, the axis in a spherical cap. The plane's normal is swept over the full turn about the axis, nearest the
initial roll first (:func:`roll_deg`): a straight tool's demo normal u x v comes from nearly collinear
keypoints and says little about its roll, so the roll it needs may lie anywhere.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from mftool.geometry import se3, so3
from mftool.geometry.function_frame import FunctionFrame

PRIMITIVES = ("point", "axis", "plane")


@dataclass(frozen=True)
class Goal:
    """What the keyframe must meet, each (3,) in the target frame: ``point`` for q_func, unit ``axis`` for v,
    unit ``normal`` for n (orthogonal to ``axis``)."""

    point: np.ndarray
    axis: np.ndarray
    normal: np.ndarray

    @classmethod
    def of(cls, frame: FunctionFrame) -> Goal:
        """The goal a function frame sets: its origin, v and n (the demo's Pi_H^{t_f})."""
        return cls(*(np.asarray(x, dtype=float).reshape(3) for x in (frame.origin, frame.v, frame.n)))

    def moved(self, T: np.ndarray) -> Goal:
        """The goal moved by the rigid motion T (4, 4) (symmetry repositioning)."""
        return Goal(se3.apply(T, self.point), se3.rotate(T, self.axis), se3.rotate(T, self.normal))


def _about(R: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    """The rigid motion (4, 4) that turns by R (3, 3) about the point ``pivot`` (3,)."""
    return se3.make(R, pivot - R @ pivot)


def point_alignment(q_func: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Primitive 1 (4, 4): the translation carrying q_func (3,) onto ``point`` (3,)."""
    return se3.make(np.eye(3), np.asarray(point, float) - np.asarray(q_func, float))


def axis_alignment(v: np.ndarray, axis: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    """Primitive 2 (4, 4): the smallest rotation about ``pivot`` (3,) turning the function axis v (3,) onto
    ``axis`` (3,)."""
    return _about(so3.from_two_vectors(v, axis), np.asarray(pivot, float))


def plane_alignment(n: np.ndarray, normal: np.ndarray, axis: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    """Primitive 3 (4, 4): the rotation about the line through ``pivot`` (3,) along unit ``axis`` (3,)
    turning the plane normal n (3,) onto ``normal`` (3,), both taken orthogonal to ``axis``."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    flat = [np.asarray(x, float) - (np.asarray(x, float) @ a) * a for x in (n, normal)]
    angle = np.arctan2(np.cross(flat[0], flat[1]) @ a, flat[0] @ flat[1])
    return _about(so3.exp(angle * a), np.asarray(pivot, float))


def compose(pi_init: FunctionFrame, goal: Goal) -> tuple[np.ndarray, FunctionFrame]:
    """The tool's motion from rest to the keyframe, T_motion (4, 4) = T_point @ T_plane @ T_axis, and
    Pi_func = Pi_init moved by it. ``pi_init`` is Pi_R^0 (fields (3,))."""
    q = np.asarray(pi_init.origin, float)
    T_axis = axis_alignment(pi_init.v, goal.axis, q)
    n_turned = se3.rotate(T_axis, pi_init.n)
    T_plane = plane_alignment(n_turned, goal.normal, goal.axis, q)
    T = point_alignment(q, goal.point) @ T_plane @ T_axis
    return T, pi_init.transformed(T)


@dataclass(frozen=True)
class Spread:
    """How far around the initial goal a resampled one may lie: ``point_m`` (ball radius, m), ``axis_deg``
    (cap half-angle); the plane's normal sweeps the full turn about the axis in steps of ``plane_step_deg``
    (:func:`roll_deg`)."""

    point_m: float = 0.03
    axis_deg: float = 30.0
    plane_step_deg: float = 15.0

    def widened(self, factor: float) -> Spread:
        """This spread ``factor`` times as wide (the axis' cap at most a hemisphere; the plane's sweep, a full
        turn already, keeps its step)."""
        return Spread(self.point_m * factor, min(90.0, self.axis_deg * factor), self.plane_step_deg)


def _perpendicular(a: np.ndarray) -> np.ndarray:
    p = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    return p / np.linalg.norm(p)


def _van_der_corput(n: int) -> float:
    """The n-th point (n >= 0) of the base-2 van der Corput sequence in [0, 1): 0, 1/2, 1/4, 3/4, ..."""
    x, scale = 0.0, 0.5
    while n:
        n, bit = divmod(n, 2)
        x, scale = x + bit * scale, scale / 2.0
    return x


def roll_deg(index: int, step_deg: float) -> float:
    """The ``index``-th (>= 0) roll (degrees, in (-180, 180]) of the plane's sweep about the axis: the full
    turn in steps of ``step_deg``, ordered by distance from the initial roll (+step, -step, +2 step, ...,
    180), without the initial roll itself (candidate 0 has it). Each further pass shifts the grid back by the van
    der Corput sequence (half a step, then a quarter, ...), so a long sweep keeps filling the gaps."""
    half = max(1, round(180.0 / step_deg))
    per_pass = 2 * half - 1
    npass, k = divmod(index, per_pass)
    magnitude = (k // 2 + 1) * step_deg - _van_der_corput(npass) * step_deg
    return magnitude if k % 2 == 0 else -magnitude


def resample(
    goal: Goal, around: Goal, primitive: str, spread: Spread, rng: np.random.Generator, index: int = 0
) -> Goal:
    """``goal`` with its ``primitive`` ("point", "axis" or "plane") drawn around ``around``'s: uniformly, the
    point in a ball of ``spread.point_m`` and the axis in a cap of ``spread.axis_deg`` (the normal turned with
    it by the smallest rotation); the normal turned about the axis by the ``index``-th roll of the plane's
    sweep (:func:`roll_deg`, step ``spread.plane_step_deg``; ``index`` counts the plane's earlier draws)."""
    if primitive == "point":
        d = rng.normal(size=3)
        r = spread.point_m * rng.uniform() ** (1.0 / 3.0)
        return dataclasses.replace(goal, point=around.point + r * d / np.linalg.norm(d))
    if primitive == "axis":
        cos_max = np.cos(np.radians(spread.axis_deg))
        c, phi = rng.uniform(cos_max, 1.0), rng.uniform(0.0, 2.0 * np.pi)
        e1 = _perpendicular(around.axis)
        e2 = np.cross(around.axis, e1)
        s = np.sqrt(max(0.0, 1.0 - c * c))
        axis = c * around.axis + s * (np.cos(phi) * e1 + np.sin(phi) * e2)
        R = so3.from_two_vectors(goal.axis, axis)
        normal = R @ goal.normal
        normal -= (normal @ axis) * axis
        return dataclasses.replace(goal, axis=axis, normal=normal / np.linalg.norm(normal))
    if primitive == "plane":
        angle = np.radians(roll_deg(index, spread.plane_step_deg))
        normal = so3.exp(angle * goal.axis) @ around.normal
        normal -= (normal @ goal.axis) * goal.axis
        return dataclasses.replace(goal, normal=normal / np.linalg.norm(normal))
    raise ValueError(f"unknown primitive {primitive!r}; known: {', '.join(PRIMITIVES)}")
