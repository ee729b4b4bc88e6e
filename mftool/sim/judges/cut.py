"""The cut judge: the edge moves into the target's material and strokes along through it, edge first.

The thing cut (the target's interaction part, a block of food) yields along the blade's path: the tool's
interaction part passes into it while the rest of the tool meets it as a solid (see ``mftool.sim.physics``).
The edge is the lowest points of the tool's interaction part (held upright); each step the judge finds how
deep the edge is below the block's top inside its footprint, and whether the edge leads: the tool upright
(edge down, within MAX_TILT_DEG) and the edge moving within the blade's plane (its motion across the blade,
along the tool's side axis, at most LEAD_MAX_ACROSS of its motion). Success: while the edge leads it reaches
>= CUT_MIN_DEPTH_M into the block, and it travels >= CUT_MIN_STROKE_M along itself (the tool's long axis)
while >= CUT_STROKE_DEPTH_M in.
"""

from __future__ import annotations

import numpy as np

from mftool.geometry import se3
from mftool.log.convert import metric
from mftool.sim import assets
from mftool.sim.judges.trace import MAX_TILT_DEG, Observer, Step, Verdict, tilt_deg
from mftool.sim.meshes import edge_samples
from mftool.sim.physics import World

CUT_MIN_DEPTH_M = 0.006
CUT_MIN_STROKE_M = 0.04
CUT_STROKE_DEPTH_M = 0.002
LEAD_MAX_ACROSS = 0.35
#: Points of the interaction part within this height of its lowest (tool frame) are its edge.
EDGE_BAND_M = 0.001
#: The metrics the verdict compares with a threshold, and each threshold (a verdict's margin is their ratio).
THRESHOLDS = {"cut_depth": CUT_MIN_DEPTH_M, "stroke_length": CUT_MIN_STROKE_M}


def edge_points(tool: assets.ObjectModel) -> np.ndarray:
    """The edge of ``tool``: points (E, 3) in the tool frame along its interaction part's lowest edges."""
    part = tool.part(tool.interaction_part)
    pts = edge_samples(assets.parts_mesh([part], (tool.shape_seed,)), step_m=0.003)
    return pts[pts[:, 2] <= pts[:, 2].min() + EDGE_BAND_M]


def part_box(model: assets.ObjectModel, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bounds of ``model``'s part ``name`` in its own frame: (T_obj_from_part (4, 4), lower (3,),
    upper (3,))."""
    part = model.part(name)
    v = se3.apply(se3.inverse(part.T_obj_from_part), assets.parts_mesh([part], (0,)).vertices)
    return part.T_obj_from_part, v.min(axis=0), v.max(axis=0)


class Judge(Observer):
    def __init__(self, world: World) -> None:
        super().__init__(world)
        self.edge = edge_points(world.tool_model)
        T, self.lo, self.hi = part_box(world.target_model, world.target_model.interaction_part)
        self.T_block_from_base = se3.inverse(world.T_base_from_target @ T)
        self.depth_m = 0.0
        self.stroke_m = 0.0
        self.in_s = 0.0

    def _depth(self, T_tool: np.ndarray) -> float:
        """How deep (m) the edge is below the block's top, inside its footprint (0 when out of it)."""
        q = se3.apply(self.T_block_from_base @ T_tool, self.edge)
        inside = np.all((q > self.lo) & (q < self.hi), axis=1)
        return float((self.hi[2] - q[inside, 2]).max()) if inside.any() else 0.0

    def observe(self, step: Step) -> None:
        depth = self._depth(step.T_tool)
        if depth > 0.0:
            self.in_s += step.dt_s
        d = step.d_func
        across = abs(float(d @ step.T_tool[:3, 1]))
        leads = tilt_deg(step.T_tool) <= MAX_TILT_DEG and across <= LEAD_MAX_ACROSS * float(np.linalg.norm(d))
        if not leads:
            return
        self.depth_m = max(self.depth_m, depth)
        if depth >= CUT_STROKE_DEPTH_M:
            self.stroke_m += abs(float(d @ step.T_tool[:3, 0]))

    def verdict(self) -> Verdict:
        ok = self.depth_m >= CUT_MIN_DEPTH_M and self.stroke_m >= CUT_MIN_STROKE_M
        name = self.world.target_model.interaction_part
        reason = (
            f"the edge went {self.depth_m * 1000:.1f} mm into the {name} edge first and stroked"
            f" {self.stroke_m * 100:.1f} cm along itself in it"
        )
        metrics = [
            metric("cut_depth", self.depth_m, "m"),
            metric("stroke_length", self.stroke_m, "m"),
            metric("time_in_material", self.in_s, "s"),
        ]
        return ok, reason, metrics
