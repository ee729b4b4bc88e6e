"""The pound judge: strikes of the tool's striking face on the nail head, each judged on its own.

The nail sits in the wood with a static hold no steady push overcomes; it slides only while an impact
drives it faster than ``physics.NAIL_SLIP_MPS`` (see ``mftool.sim.physics``), so a slow push does not move it
and a tap too light does not either. A strike is a contact episode between the tool's interaction part and
the nail head (apart for at least STRIKE_GAP_S before it); it counts when the face meets the head from above
(contact normal and the tool's up axis within MAX_TILT_DEG of vertical), the face arrives at
>= POUND_MIN_SPEED_MPS, and the nail's permanent set grew by >= POUND_MIN_DRIVE_M from this strike's onset
to the next's. Success: >= POUND_MIN_STRIKES such strikes.
"""

from __future__ import annotations

from dataclasses import dataclass

from mftool.log.convert import metric
from mftool.sim.judges.trace import (
    MAX_TILT_DEG,
    Observer,
    Step,
    Verdict,
    contacts,
    geom_mask,
    tilt_deg,
    tool_parts,
    vertical_normal,
)
from mftool.sim.physics import World

POUND_MIN_SPEED_MPS = 0.12
POUND_MIN_DRIVE_M = 0.001
POUND_MIN_STRIKES = 2
STRIKE_GAP_S = 0.05
#: The metrics the verdict compares with a threshold, and each threshold (a verdict's margin is their ratio).
THRESHOLDS = {
    "driving_strikes": POUND_MIN_STRIKES,
    "slowest_driving_strike": POUND_MIN_SPEED_MPS,
    "min_strike_drive": POUND_MIN_DRIVE_M,
}


@dataclass
class _Strike:
    speed_mps: float  # the face's speed toward the nail just before contact
    set_m: float  # the nail's permanent set at onset
    face_down: bool = False
    drive_m: float = 0.0


class Judge(Observer):
    def __init__(self, world: World) -> None:
        super().__init__(world)
        self.head = tool_parts(world, function_part=True)
        self.nail = geom_mask(world, world.geoms_of("target", world.target_model.interaction_part))
        self.strikes: list[_Strike] = []
        self.apart_s = float("inf")

    def observe(self, step: Step) -> None:
        hit = contacts(self.world, self.head, self.nail)
        if not hit.any():
            self.apart_s += step.dt_s
            return
        if self.apart_s >= STRIKE_GAP_S:
            self.strikes.append(_Strike(float(-step.v_before[2]), self.world.nail_set_m()))
        if vertical_normal(self.world, hit) and tilt_deg(step.T_tool) <= MAX_TILT_DEG:
            self.strikes[-1].face_down = True
        self.apart_s = 0.0

    def verdict(self) -> Verdict:
        ends = [s.set_m for s in self.strikes[1:]] + [self.world.nail_set_m()] * bool(self.strikes)
        for s, end in zip(self.strikes, ends, strict=True):
            s.drive_m = end - s.set_m
        good = [
            s
            for s in self.strikes
            if s.face_down and s.speed_mps >= POUND_MIN_SPEED_MPS and s.drive_m >= POUND_MIN_DRIVE_M
        ]
        depth = self.world.nail_set_m()
        fastest = max((s.speed_mps for s in self.strikes), default=0.0)
        drives = ", ".join(f"{s.drive_m * 1000:.1f}" for s in self.strikes) or "none"
        reason = (
            f"{len(good)} of {len(self.strikes)} strikes drove the nail (mm per strike: {drives}; fastest"
            f" {fastest:.2f} m/s), {depth * 1000:.1f} mm in all"
        )
        metrics = [
            metric("strikes", len(self.strikes), "count"),
            metric("driving_strikes", len(good), "count"),
            metric("impact_speed", fastest, "m/s"),
            metric("slowest_driving_strike", min((s.speed_mps for s in good), default=0.0), "m/s"),
            metric("min_strike_drive", min((s.drive_m for s in good), default=0.0), "m"),
            metric("nail_displacement", depth, "m"),
        ]
        return len(good) >= POUND_MIN_STRIKES, reason, metrics
