"""The brush judge: the bristle face slides along the target's surface, and the crumbs it moves are moved
by that sliding.

Each step the face slides when the tool's interaction part touches the target's and the function point
moves across the surface at >= BRUSH_SLIDE_MPS; the judge sums how far it slides, and for each crumb how far
it moved during sliding steps. A crumb counts as brushed when it moved >= BRUSH_MOVED_M while the face slid,
ended within BRUSH_FLUNG_M of where it lay (a crumb thrown across the room was not brushed) and no other part
of the tool touched it. Success: the face slid >= BRUSH_MIN_SLIDE_M and >= BRUSH_MIN_MOVED of the crumbs
were brushed.
"""

from __future__ import annotations

import numpy as np

from mftool.log.convert import metric
from mftool.sim.judges.trace import (
    Observer,
    Step,
    Verdict,
    contacts,
    geom_mask,
    tool_parts,
    touched_by,
)
from mftool.sim.physics import World

BRUSH_MIN_SLIDE_M = 0.05
BRUSH_SLIDE_MPS = 0.01
BRUSH_MIN_MOVED = 0.4
BRUSH_MOVED_M = 0.01
BRUSH_FLUNG_M = 0.5
#: The metrics the verdict compares with a threshold, and each threshold (a verdict's margin is their ratio).
THRESHOLDS = {"slide_length": BRUSH_MIN_SLIDE_M, "moved_fraction": BRUSH_MIN_MOVED}


class Judge(Observer):
    def __init__(self, world: World) -> None:
        super().__init__(world)
        self.face = tool_parts(world, function_part=True)
        self.surface = geom_mask(world, world.geoms_of("target", world.target_model.interaction_part))
        self.others = tool_parts(world, function_part=False)
        self.p0 = world.particle_positions()
        self.p_prev = self.p0
        self.by_sliding = np.zeros((len(self.p0), 2))
        self.touched_other = np.zeros(len(self.p0), bool)
        self.slide_m = 0.0
        self.contact_s = 0.0

    def observe(self, step: Step) -> None:
        p = self.world.particle_positions()
        touching = bool(contacts(self.world, self.face, self.surface).any())
        across = float(np.hypot(*step.d_func[:2]))
        if touching:
            self.contact_s += step.dt_s
        if touching and across >= BRUSH_SLIDE_MPS * step.dt_s:
            self.slide_m += across
            self.by_sliding += (p - self.p_prev)[:, :2]
        self.touched_other |= touched_by(self.world, self.others)
        self.p_prev = p

    def verdict(self) -> Verdict:
        moved = np.hypot(*(self.world.particle_positions() - self.p0)[:, :2].T)
        by_sliding = np.hypot(*self.by_sliding.T)
        brushed = (by_sliding >= BRUSH_MOVED_M) & (moved < BRUSH_FLUNG_M) & ~self.touched_other
        frac = float(brushed.mean()) if len(brushed) else 0.0
        ok = self.slide_m >= BRUSH_MIN_SLIDE_M and frac >= BRUSH_MIN_MOVED
        reason = (
            f"the face slid {self.slide_m * 100:.1f} cm along the surface and moved {frac:.0%} of the crumbs"
            f" {BRUSH_MOVED_M * 100:.0f} cm or more by sliding"
        )
        metrics = [
            metric("slide_length", self.slide_m, "m"),
            metric("moved_fraction", frac, "1"),
            metric("median_displacement", float(np.median(moved)) if len(moved) else 0.0, "m"),
            metric("surface_contact", self.contact_s, "s"),
            metric("touched_by_other_parts", int(self.touched_other.sum()), "count"),
        ]
        return ok, reason, metrics
