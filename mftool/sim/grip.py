"""The Franka Hand on a tool: which of the tool's material lies between its fingers, and inside them.

The hand is modelled simply, as :mod:`mftool.robot` gives its geometry: two box fingers in the end-effector
frame (+z the approach, +y the closing direction, origin midway between the finger pads), moving
symmetrically, as the Franka Hand's do. The hand comes in along +z, already open to its pre-grasp opening,
and closes: the first finger to meet the section pushes it toward the other until both touch, so the
fingers stop as far apart as the section is wide (``HeldSection.width_m``) and the tool ends up moved
along +y by ``-HeldSection.centre_m``.

The tool's material is its physics compound (``mftool.sim.assets.physics_geoms``: what MuJoCo collides
with), tested point by point on grids of GRID_M (across the fingers: GRID_Y_M).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay

from mftool.geometry import se3
from mftool.robot import FINGER_LENGTH_M, FINGER_THICKNESS_M, FINGER_WIDTH_M, PAD_LENGTH_M
from mftool.sim import assets

GRID_M = 0.002
GRID_Y_M = 0.001
#: How far across the fingers (each side of the centre) the held section is looked for (m): beyond the
#: hand's widest opening, so a section wider than the hand is measured as such (up to this much).
REACH_Y_M = 0.06
#: How far back along the approach the fingers' way in is checked for the tool's material (m).
APPROACH_M = 0.1


def _inside(g: assets.Geom, q: np.ndarray) -> np.ndarray:
    """(P,) True for points ``q`` (P, 3) in the geom's own frame that lie inside it."""
    if g.shape == "box":
        return np.all(np.abs(q) <= np.asarray(g.size), axis=1)
    if g.shape == "sphere":
        return np.linalg.norm(q, axis=1) <= g.size[0]
    if g.shape == "cylinder":
        return (np.hypot(q[:, 0], q[:, 1]) <= g.size[0]) & (np.abs(q[:, 2]) <= g.size[1])
    if g.shape == "capsule":
        axis = np.zeros_like(q)
        axis[:, 2] = np.clip(q[:, 2], -g.size[1], g.size[1])
        return np.linalg.norm(q - axis, axis=1) <= g.size[0]
    return Delaunay(g.vertices).find_simplex(q) >= 0  # a convex piece of a user mesh


def _radius(g: assets.Geom) -> float:
    """The radius of a sphere about the geom's origin that holds it."""
    if g.shape == "box":
        return float(np.linalg.norm(g.size))
    if g.shape == "cylinder":
        return float(np.hypot(*g.size[:2]))
    if g.shape in ("sphere", "capsule"):
        return float(sum(g.size[:2]))
    return float(np.linalg.norm(g.vertices, axis=1).max())


def material(model: assets.ObjectModel, p_obj: np.ndarray) -> np.ndarray:
    """Which parts of ``model`` hold each of the points ``p_obj`` (P, 3) in the object frame: (P, n_parts)
    booleans, columns in the order of ``model.parts`` (parts may overlap; no True in a row: no material)."""
    names = [p.name for p in model.parts]
    out = np.zeros((len(p_obj), len(names)), bool)
    for g in assets.physics_geoms(model):
        near = np.flatnonzero(np.linalg.norm(p_obj - g.T_obj_from_geom[:3, 3], axis=1) <= _radius(g))
        q = se3.apply(se3.inverse(g.T_obj_from_geom), p_obj[near])
        out[near[_inside(g, q)], names.index(g.part)] = True
    return out


def _grid(lo: np.ndarray, hi: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Points (P, 3) of the box [lo, hi] (3,) on a grid of ``step`` (3,), its faces included."""
    axes = [
        np.linspace(a, b, max(2, round(float(b - a) / float(s)) + 1))
        for a, b, s in zip(lo, hi, step, strict=True)
    ]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


@dataclass(frozen=True)
class HeldSection:
    """The tool's material between the pads: ``opening_m``, how far the hand must open to pass it (twice its
    largest distance from the centre plane, 0 when there is none); ``width_m``, how wide it is across the
    fingers (where they stop, 0 when there is none) and ``centre_m``, where its middle is along +y;
    ``parts`` (S, n_parts), which parts hold each of the S material points found there (see
    :func:`material`), and ``reaches_edge``: the section goes on beyond the search (REACH_Y_M), so
    ``opening_m`` and ``width_m`` are lower bounds."""

    opening_m: float
    width_m: float
    centre_m: float
    parts: np.ndarray
    reaches_edge: bool

    def share(self, part: int) -> float:
        """The fraction of the section's material in part ``part`` (0 for an empty section)."""
        return float(np.mean(self.parts[:, part])) if len(self.parts) else 0.0


def held_section(model: assets.ObjectModel, T_obj_from_ee: np.ndarray) -> HeldSection:
    """What the pads close on with the end effector at ``T_obj_from_ee`` (4, 4) in the object frame."""
    half = np.array([FINGER_WIDTH_M / 2, REACH_Y_M, PAD_LENGTH_M / 2])
    q = _grid(-half, half, np.array([GRID_M, GRID_Y_M, GRID_M]))
    parts = material(model, se3.apply(T_obj_from_ee, q))
    held = parts.any(axis=1)
    if not held.any():
        return HeldSection(0.0, 0.0, 0.0, parts[held], False)
    y = q[held, 1]
    far = float(np.abs(y).max())
    return HeldSection(
        2 * far,
        float(y.max() - y.min()),
        float(0.5 * (y.max() + y.min())),
        parts[held],
        bool(far >= REACH_Y_M - 1e-9),
    )


def finger_depth(model: assets.ObjectModel, T_obj_from_ee: np.ndarray, opening_m: float) -> tuple[float, int]:
    """How deep (m) the tool's material reaches into either finger past its inner face, with the fingers
    ``opening_m`` apart and the end effector at ``T_obj_from_ee`` (4, 4), or on the fingers' way there
    (they come in along the approach, APPROACH_M from behind, already open so); and the side (+1: the finger
    at +y, -1: at -y) where it reaches deepest. 0 when the fingers are clear of the tool."""
    w, tip = FINGER_WIDTH_M / 2, PAD_LENGTH_M / 2
    lo = np.array([-w, opening_m / 2, tip - FINGER_LENGTH_M - APPROACH_M])
    hi = np.array([w, opening_m / 2 + FINGER_THICKNESS_M, tip])
    q = _grid(lo, hi, np.full(3, GRID_M))
    q = np.concatenate([q, q * [1.0, -1.0, 1.0]])
    inside = material(model, se3.apply(T_obj_from_ee, q)).any(axis=1)
    if not inside.any():
        return 0.0, 1
    depth = np.abs(q[inside, 1]) - opening_m / 2
    deepest = int(np.argmax(depth))
    return float(depth[deepest]), 1 if q[inside][deepest, 1] > 0 else -1
