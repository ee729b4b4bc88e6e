"""The pour judge: what leaves the tool lands in the target container, and a real share of it.

The particles start in the tool's vessel, whose only way out is its function part (a mug's mouth, a
bottle's neck, a teapot's spout under its lid), so every particle that leaves it was poured by it. At the
end each particle is in the target (inside its cavity, up to 1 cm above its rim, and not still inside the
tool, which may hang in it), still in the tool, or spilled (anywhere else). A person calls it a pour when
what came out went into the container, not beside it, and when it was more than a trickle; how much of the
vessel empties is a matter of how full it is and how far it is tipped (a bottle's shoulder keeps some back,
a teapot's spout more). So the judge has two conditions:

- poured: >= POUR_MIN_FRACTION of the vessel's particles end in the target;
- on target: of those that left the tool, at most POUR_MAX_SPILL are spilled.

Each figure's margin can reach 2x by pouring well: a bar on the poured fraction as high as 0.5 could not
(2x is every particle, and a bottle keeps 6-16 % back), while a pour that put half in and half on the table
passed it. The expert, layouts 0-2 at dt 2 ms: the bottle pours 76-85 % and spills 6-9 % of what left it; a
pour 5 cm to the side (the ``shift`` control) puts 20-29 % in and spills 70-77 % of what left.
"""

from __future__ import annotations

from mftool.log.convert import metric
from mftool.sim.cavity import cavity, in_cavity
from mftool.sim.judges.trace import Observer, Verdict

POUR_MIN_FRACTION = 0.25
POUR_MAX_SPILL = 0.25
#: The metrics the verdict compares with a threshold, and each threshold (a verdict's margin is their ratio).
THRESHOLDS = {"transferred_fraction": POUR_MIN_FRACTION}
#: The metrics the verdict bounds from above, and each bound (a verdict's margin is bound over figure).
CEILINGS = {"spilled_share": POUR_MAX_SPILL}


class Judge(Observer):
    def verdict(self) -> Verdict:
        w = self.world
        p = w.particle_positions()
        if cavity(w.target_model) is None or len(p) == 0:
            return False, "the target has no container to pour into", []
        in_tool = in_cavity(w.tool_model, w.tool_pose(), p, 0.002, 0.005)
        inside = in_cavity(w.target_model, w.T_base_from_target, p, 0.0, 0.01) & ~in_tool
        left, poured = int((~in_tool).sum()), int(inside.sum())
        frac = poured / len(p)
        spill = (left - poured) / left if left else 0.0
        reason = (
            f"{poured} of {len(p)} particles ({frac:.0%}) ended in the {w.target_model.name} and"
            f" {left - poured} beside it ({spill:.0%} of the {left} that left the {w.tool_model.name})"
        )
        metrics = [
            metric("transferred_fraction", frac, "1"),
            metric("transferred", poured, "count"),
            metric("spilled_share", spill, "1"),
            metric("spilled", left - poured, "count"),
        ]
        return frac >= POUR_MIN_FRACTION and spill <= POUR_MAX_SPILL, reason, metrics
