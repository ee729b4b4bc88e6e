"""The pour judge: the particles that start in the tool end up in the target container.

A particle counts when it ends inside the target's cavity (up to 1 cm above its rim) and not still inside
the tool (which may hang in the container). The particles start in the tool's vessel, whose only way out is
its function part (a mug's mouth, a bottle's neck, a teapot's spout under its lid), so every particle that
reaches the container was poured by it. Success: >= POUR_MIN_FRACTION of them.
"""

from __future__ import annotations

from mftool.log.convert import metric
from mftool.sim.cavity import cavity, in_cavity
from mftool.sim.judges.trace import Observer, Verdict

POUR_MIN_FRACTION = 0.5
#: The metrics the verdict compares with a threshold, and each threshold (a verdict's margin is their ratio).
THRESHOLDS = {"transferred_fraction": POUR_MIN_FRACTION}


class Judge(Observer):
    def verdict(self) -> Verdict:
        w = self.world
        p = w.particle_positions()
        if cavity(w.target_model) is None or len(p) == 0:
            return False, "the target has no container to pour into", []
        inside = in_cavity(w.target_model, w.T_base_from_target, p, 0.0, 0.01)
        inside &= ~in_cavity(w.tool_model, w.tool_pose(), p, 0.002, 0.005)  # still in the tool
        frac = float(inside.mean())
        reason = f"{inside.sum()} of {len(p)} particles ({frac:.0%}) ended in the {w.target_model.name}"
        metrics = [metric("transferred_fraction", frac, "1"), metric("transferred", inside.sum(), "count")]
        return frac >= POUR_MIN_FRACTION, reason, metrics
