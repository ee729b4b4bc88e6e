"""The scoop judge: after lifting, the tool's function part holds particles above the container's rim.

A particle counts when it lies within HELD_M of the surface of the tool's interaction part (the bowl of a
spoon, a ladle's cup; particles resting on the handle do not count) and more than 1 cm above the
container's rim. Success: >= SCOOP_MIN_PARTICLES of them.
"""

from __future__ import annotations

from mftool.geometry import se3
from mftool.log.convert import metric
from mftool.sim import assets
from mftool.sim.cavity import cavity
from mftool.sim.judges.trace import Observer, Verdict

#: A spoonful: at least this many 7 mm cubes held in the tool after lifting (a scoop 5 cm off the heap grazes
#: up to 3 of them). The expert's fewest over layouts 0-2 at dt 2 ms: spoon 29, soup_spoon 25, tablespoon 18,
#: scoop 23 (also at 1 ms), ladle 5 (also at 1 ms; 5-28: its 8 cm cup has no room beside the heap in the
#: tub and is set down on the heap's edge, then drags through its far half only).
SCOOP_MIN_PARTICLES = 5
HELD_M = 0.012
#: The metrics the verdict compares with a threshold, and each threshold (a verdict's margin is their ratio).
THRESHOLDS = {"held": SCOOP_MIN_PARTICLES}


class Judge(Observer):
    def verdict(self) -> Verdict:
        w = self.world
        p = w.particle_positions()
        cav = cavity(w.target_model)
        rim = (
            w.target_model.keypoints["interaction"] if cav is None else se3.apply(cav[0], [0.0, 0.0, cav[3]])
        )
        rim_z = float(se3.apply(w.T_base_from_target, rim)[2])
        q = se3.apply(se3.inverse(w.tool_pose()), p)
        on_part = assets.surface_distance(w.tool_model, q, part=w.tool_model.interaction_part) < HELD_M
        held = on_part & (p[:, 2] > rim_z + 0.01)
        part = w.tool_model.interaction_part
        reason = f"the tool's {part} holds {held.sum()} particles above the container after lifting"
        metrics = [metric("held", held.sum(), "count"), metric("held_fraction", held.mean(), "1")]
        return int(held.sum()) >= SCOOP_MIN_PARTICLES, reason, metrics
