"""The cavity of a container (a mug's body, a bowl, a spoon's bowl): where particles are held, and which
points lie inside it. The expert's motions, the physics world and the judges all read it from here."""

from __future__ import annotations

import numpy as np

from mftool.geometry import se3
from mftool.sim.assets import ObjectModel, Part


def container(model: ObjectModel) -> Part | None:
    """The largest tube with a bottom: the cavity that holds particles (a mug's body, a container)."""
    tubes = [p for p in model.parts if p.shape == "tube" and p.size[3] > 0.5]
    return max(tubes, key=lambda p: p.size[0] ** 2 * p.size[2], default=None)


def cavity(model: ObjectModel) -> tuple[np.ndarray, float, float, float] | None:
    """The particle-holding cavity of ``model``: (T_obj_from_part (4, 4), inner radius, z of the inner
    bottom, z of the rim) in the part frame (m), or None when it has no tube with a bottom."""
    part = container(model)
    if part is None:
        return None
    r_out, wall, hh, _ = part.size
    return part.T_obj_from_part, r_out - wall, -hh + wall, hh


def in_cavity(
    model: ObjectModel, T_base_from_obj: np.ndarray, p: np.ndarray, widen_m: float, above_rim_m: float
) -> np.ndarray:
    """(P,) True for points (P, 3) in the base frame inside ``model``'s cavity (the object at
    ``T_base_from_obj`` (4, 4)), its radius widened by ``widen_m`` and up to ``above_rim_m`` above its rim;
    all False for a model without one."""
    cav = cavity(model)
    if cav is None:
        return np.zeros(len(p), bool)
    T, r_in, z0, z1 = cav
    q = se3.apply(se3.inverse(T_base_from_obj @ T), p)
    return (
        (np.hypot(q[:, 0], q[:, 1]) < r_in + widen_m) & (q[:, 2] > z0 - 0.005) & (q[:, 2] < z1 + above_rim_m)
    )
