"""The pour judge: the particles that start in the tool end up in the target container.

A particle counts when it ends inside the target's cavity (up to 1 cm above its rim) and not still inside
the tool (which may hang in the container) and no tool part but the function part touched it on the way.
The particles start in the tool's cavity, so they leave it through its function part (a mug's mouth, a
bottle's neck, a teapot's spout); one knocked out by another part (the handle, a lid) is not poured.
Success: >= POUR_MIN_FRACTION of them.
"""

from __future__ import annotations

import numpy as np

from mftool.sim.cavity import cavity, in_cavity
from mftool.sim.judges.trace import Observer, Step, Verdict, metric, tool_parts, touched_by
from mftool.sim.physics import World

POUR_MIN_FRACTION = 0.5


class Judge(Observer):
    def __init__(self, world: World) -> None:
        super().__init__(world)
        self.others = tool_parts(world, function_part=False)
        self.touched_other = np.zeros(len(world.particle_bodies), bool)

    def observe(self, step: Step) -> None:
        self.touched_other |= touched_by(self.world, self.others)

    def verdict(self) -> Verdict:
        w = self.world
        p = w.particle_positions()
        if cavity(w.target_model) is None or len(p) == 0:
            return False, "the target has no container to pour into", []
        inside = in_cavity(w.target_model, w.T_base_from_target, p, 0.0, 0.01)
        inside &= ~in_cavity(w.tool_model, w.tool_pose(), p, 0.002, 0.005)  # still in the tool
        poured = inside & ~self.touched_other
        frac = float(poured.mean())
        reason = (
            f"{poured.sum()} of {len(p)} particles ({frac:.0%}) were poured into the {w.target_model.name}"
        )
        if (inside & self.touched_other).any():
            reason += f" ({(inside & self.touched_other).sum()} more reached it off another part of the tool)"
        metrics = [
            metric("transferred_fraction", frac, "1"),
            metric("transferred", poured.sum(), "count"),
            metric("touched_by_other_parts", int(self.touched_other.sum()), "count"),
        ]
        return frac >= POUR_MIN_FRACTION, reason, metrics
