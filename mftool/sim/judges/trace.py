"""What every judge sees of a physics run, and the helpers the judges share.

A judge is an :class:`Observer`: built on the world before the run, shown each physics step as a
:class:`Step` (the held tool's pose and its function point's motion), and asked for a verdict at the end.
It reads the world's state (contacts, particles, the nail) itself, since each function looks at different
things.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.log._generated.success_pb2 import Metric
from mftool.sim.physics import World

#: The tool's up axis within this angle of the world's up: "held upright" (an edge down, a face down).
MAX_TILT_DEG = 35.0

#: (success, reason, metrics): what a judge decides.
Verdict = tuple[bool, str, list[Metric]]


@dataclass(frozen=True)
class Step:
    """One physics step as the judges see it: ``t_s`` the time reached (s), ``dt_s`` the step (s),
    ``T_tool`` = T_base_from_tool (4, 4) after the step, the function point ``p_func`` (3,) after it,
    ``d_func`` (3,) how far p_func moved during the step (m), and ``v_before`` (3,) its velocity over the
    step before (m/s): the speed just before an impact that this step's contact shows."""

    t_s: float
    dt_s: float
    T_tool: np.ndarray
    p_func: np.ndarray
    d_func: np.ndarray
    v_before: np.ndarray


class Observer:
    """The base of every function's judge: ``observe`` after each physics step, ``verdict`` at the end."""

    def __init__(self, world: World) -> None:
        self.world = world

    def observe(self, step: Step) -> None:
        """Record what this step shows (nothing, by default: the outcome is read at the end)."""

    def verdict(self) -> Verdict:
        """The judgement, from what was observed and the world's final state."""
        raise NotImplementedError


def tilt_deg(T_base_from_tool: np.ndarray) -> float:
    """Angle between the tool's up axis (+z) and the world's up, in degrees."""
    return float(np.degrees(np.arccos(np.clip(T_base_from_tool[2, 2], -1.0, 1.0))))


def geom_mask(world: World, geoms: list[int]) -> np.ndarray:
    """(ngeom,) True for the geoms ``geoms``: the form the contact tests take (a lookup, not a search)."""
    mask = np.zeros(world.model.ngeom, bool)
    mask[np.asarray(geoms, dtype=int)] = True
    return mask


def tool_parts(world: World, *, function_part: bool) -> np.ndarray:
    """(ngeom,) True for the geoms of the tool's interaction (function) part, or of all its other parts."""
    part = world.tool_model.interaction_part
    return geom_mask(
        world, [g for name, ids in world.tool_geoms.items() if (name == part) is function_part for g in ids]
    )


def contacts(world: World, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(ncon,) True for this step's contacts between a geom of mask ``a`` and one of mask ``b`` (ngeom,)."""
    d = world.data
    g1, g2 = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]
    return (a[g1] & b[g2]) | (a[g2] & b[g1])


def vertical_normal(world: World, hit: np.ndarray) -> bool:
    """Whether any of the contacts ``hit`` (ncon,) pushes along a normal within MAX_TILT_DEG of vertical."""
    normal_z = np.abs(world.data.contact.frame[: world.data.ncon, 2][hit])
    return bool(np.any(normal_z >= np.cos(np.radians(MAX_TILT_DEG))))


def touched_by(world: World, geoms: np.ndarray) -> np.ndarray:
    """(P,) True for the particles in contact with a geom of mask ``geoms`` (ngeom,) this step."""
    d = world.data
    g1, g2 = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]
    hit = np.zeros(world.model.ngeom, bool)
    hit[g2[geoms[g1]]] = True
    hit[g1[geoms[g2]]] = True
    return hit[world.particle_geoms]
