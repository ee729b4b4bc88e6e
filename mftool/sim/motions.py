"""Scripted function motions: how a tool moves to use its function on a target, for all five functions.

A motion is a chain of keyframe poses joined by minimum-jerk segments. Each keyframe fixes the tool's
rotation and the world position of its function point p_func; between keyframes p_func moves on a straight
line and the rotation on the geodesic, both with the same minimum-jerk time law, so a tilt pivots about
p_func (a mug pours over its lip, a knife saws along its edge). Keyframes are placed from the tool's
keypoints and shape (how far it reaches below p_func, so it clears a container's rim) and the target's
"interaction" keypoint, cavity and axes, so the same script drives every tool of a function.

The holding orientation faces the tool's long axis (+x, handle toward the functional end) horizontally
from the tool's start toward the target (for cut: across the target's long axis), with the tool's +z up.
Each function then adds its own tilt about the tool's side axis (+y; a positive angle lowers the
functional end).

The robot path keeps fixed segment durations (the expert then slows it to the arm's limits:
mftool.sim.retime). A human demo is time-scaled instead: each segment lasts as
long as a :class:`HumanPace` (peak tool speed, peak rotation rate, drawn per demo from careful to brisk
human ranges) needs for its distance and rotation, pauses are scaled by the pace, and the clearances above
targets are those of a person (a few centimetres, not a robot's safety margins).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from mftool.errors import ConfigError
from mftool.functions import FUNCTIONS
from mftool.geometry import se3, so3
from mftool.sim.assets import ObjectModel, parts_mesh, render_mesh
from mftool.sim.cavity import cavity
from mftool.sim.meshes import edge_samples
from mftool.sim.physics import BRUSH_CRUMBS_RADIUS_M

PHASES = ("rest", "approach", "grasp", "transport", "function", "retreat")
UP = np.array([0.0, 0.0, 1.0])

#: Human demos: the ranges a demo's pace is drawn from, careful (briskness 0) to brisk (1): the peak speed of
#: the tool (m/s) and its peak rotation rate (deg/s) on a move, and a factor on pauses. A careful real demo
#: (Azure Kinect pour) peaked at 0.11 m/s and tilted at up to 35 deg/s.
HUMAN_SPEED_MPS = (0.14, 0.35)
HUMAN_TURN_DPS = (42.0, 90.0)
HUMAN_HOLD = (1.0, 0.6)
#: Once the work is done (tilting back, carrying back, setting down) a person moves this much faster; a tool
#: carried to or from the target turns this much faster than the pace's rate (which is a pour's tilt rate):
#: a wrist turns a knife picked up flat onto its edge in about a second.
HUMAN_RETURN_FACTOR = 2.0
HUMAN_CARRY_TURN_FACTOR = 2.0
#: A human move lasts at least this long (s); each move's limits are the pace's times a factor drawn in
#: HUMAN_MOVE_SPREAD, so moves within a demo vary a little and never exceed the pace.
HUMAN_MIN_MOVE_S = 0.3
HUMAN_MOVE_SPREAD = (0.85, 1.0)
#: Human clearances above a target are the robot's times this (a person lifts a few centimetres), and how
#: much of a lift-and-carry move the lift leads by (see _Key.rise).
HUMAN_CLEARANCE = 0.35
HUMAN_RISE = 0.25
#: The pour's tilt for a human demo (degrees, for a wide mouth): see :func:`function_motion`.
HUMAN_POUR_DEG = (95.0, 105.0)


@dataclass(frozen=True)
class Motion:
    """A tool trajectory in the world frame, one sample per frame.

    ``t_s`` (N,) seconds from the first frame; ``T_world_from_tool`` (N, 4, 4); ``phase`` (N,) labels from
    PHASES; ``keyframes`` maps "t_0", "t_g", "t_f", "t_end" to frame indices (t_0 < t_g < t_f < t_end).
    """

    t_s: np.ndarray
    T_world_from_tool: np.ndarray
    phase: tuple[str, ...]
    keyframes: dict[str, int]


@dataclass(frozen=True)
class HumanPace:
    """How briskly a person moves a tool: the peak speed (m/s) of its function point and of its centre and
    the peak rate of its rotation (deg/s) on a move, and a factor on pauses (1: careful)."""

    speed_mps: float
    turn_dps: float
    hold: float


def human_pace(briskness: float) -> HumanPace:
    """The pace at ``briskness`` in [0, 1]: 0 a careful demo like the real one, 1 a brisk one (each limit
    interpolated in its HUMAN_* range)."""
    b = float(np.clip(briskness, 0.0, 1.0))
    v, w, h = (lo + b * (hi - lo) for lo, hi in (HUMAN_SPEED_MPS, HUMAN_TURN_DPS, HUMAN_HOLD))
    return HumanPace(v, w, h)


@dataclass(frozen=True)
class _Key:
    """The pose reached at the end of a segment: tool rotation R (3, 3) and p_func in the world (3,).
    ``rise`` blends a vertical move with the rest as a person does: > 0, the height changes over the first
    1 - rise of the segment and the rest (horizontal, rotation) over its last 1 - rise (lift, then carry);
    < 0, the rest first and the height last (carry, then set down); 0, all together."""

    R: np.ndarray
    p: np.ndarray
    dur_s: float
    phase: str
    label: str | None = None
    rise: float = 0.0


def min_jerk_move(
    R_a: np.ndarray, p_a: np.ndarray, R_b: np.ndarray, p_b: np.ndarray, tau: np.ndarray
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Rotations [(3, 3)] and points [(3,)] of a minimum-jerk move from (R_a, p_a) to (R_b, p_b), from rest
    to rest, at the times ``tau`` (n,) in [0, 1]: the point on the line, the rotation on the geodesic."""
    w = so3.log(R_a.T @ R_b)
    s = min_jerk(tau)
    return [R_a @ so3.exp(si * w) for si in s], [p_a + si * (p_b - p_a) for si in s]


def _segment(R_prev: np.ndarray, p_prev: np.ndarray, key: _Key, tau: np.ndarray):
    """Rotations (n, 3, 3) and p_func (n, 3) along the segment from (R_prev, p_prev) to ``key`` at the
    times ``tau`` (n,) in [0, 1], on the minimum-jerk law (see _Key.rise)."""
    if key.rise == 0.0:
        return min_jerk_move(R_prev, p_prev, key.R, key.p, tau)
    w = so3.log(R_prev.T @ key.R)
    lead = 1.0 - abs(key.rise)
    first, last = min_jerk(tau / lead), min_jerk((tau - abs(key.rise)) / lead)
    s_z, s = (first, last) if key.rise > 0 else (last, first)
    d = key.p - p_prev
    ps = [
        p_prev + si * np.array([d[0], d[1], 0.0]) + zi * np.array([0.0, 0.0, d[2]])
        for si, zi in zip(s, s_z, strict=True)
    ]
    return [R_prev @ so3.exp(si * w) for si in s], ps


@dataclass
class _Script:
    """Keyframes in order, starting from the tool's start pose. With a ``pace`` (a human demo) the durations
    given are replaced by time-scaled ones (:meth:`to`), the speed limit holding for p_func and for the
    tool's centre (its frame origin, at -``f`` from p_func in the tool frame)."""

    R0: np.ndarray
    p0: np.ndarray
    keys: list[_Key] = field(default_factory=list)
    pace: HumanPace | None = None
    f: np.ndarray | None = None
    rng: np.random.Generator | None = None

    @property
    def R(self) -> np.ndarray:
        return self.keys[-1].R if self.keys else self.R0

    @property
    def p(self) -> np.ndarray:
        return self.keys[-1].p if self.keys else self.p0

    def to(
        self,
        R: np.ndarray,
        p: np.ndarray,
        dur_s: float,
        phase: str,
        label: str | None = None,
        *,
        paced: bool = True,
        min_s: float = 0.0,
        rise: float = 0.0,
        pause: bool = False,
        back: bool | None = None,
    ) -> None:
        """Append a move to (R (3, 3), p (3,)) lasting ``dur_s``; in a paced script a ``paced`` move lasts
        as long as the pace needs (at least ``min_s``; a move ``back`` after the work, by default one in the
        retreat phase, HUMAN_RETURN_FACTOR faster) and a pause ``dur_s`` times the pace's hold factor."""
        key = _Key(np.asarray(R, dtype=float), np.asarray(p, dtype=float), dur_s, phase, label, rise)
        if self.pace is not None and paced:
            still = np.allclose(key.p, self.p, atol=1e-9) and np.allclose(key.R, self.R, atol=1e-9)
            if still and pause:
                key = dataclasses.replace(key, dur_s=dur_s * self.pace.hold)
            elif still:  # already there (a human path joins two robot keys): no stop
                if label is None:
                    return
                key = dataclasses.replace(key, dur_s=0.0)
            else:
                factor = HUMAN_RETURN_FACTOR if (phase == "retreat" if back is None else back) else 1.0
                turn = HUMAN_CARRY_TURN_FACTOR if phase in ("transport", "retreat") else 1.0
                key = dataclasses.replace(key, dur_s=self._paced_s(key, min_s, factor, turn))
        self.keys.append(key)

    def _paced_s(self, key: _Key, min_s: float, factor: float, turn_factor: float) -> float:
        """The duration (s) of a human move to ``key``: the shortest at which p_func and the tool's centre
        stay under the pace's speed and the rotation under its rate (each limit scaled by a factor drawn in
        HUMAN_MOVE_SPREAD), at least HUMAN_MIN_MOVE_S and ``min_s``; ``factor`` multiplies both limits,
        ``turn_factor`` the rotation's too."""
        tau = np.linspace(0.0, 1.0, 201)
        Rs, ps = (np.array(x) for x in _segment(self.R, self.p, key, tau))
        centre = ps - np.einsum("nij,j->ni", Rs, self.f)
        step = max(np.linalg.norm(np.diff(x, axis=0), axis=1).max() for x in (ps, centre)) * 200
        turn = np.linalg.norm(so3.log(np.einsum("nji,njk->nik", Rs[:-1], Rs[1:])), axis=-1).max() * 200
        v, w = (self.rng.uniform(*HUMAN_MOVE_SPREAD) for _ in range(2))
        v_mps = factor * v * self.pace.speed_mps
        w_rps = factor * turn_factor * w * np.deg2rad(self.pace.turn_dps)
        need = max(step / v_mps, turn / w_rps)
        return float(max(HUMAN_MIN_MOVE_S, min_s, need))

    def hold(self, dur_s: float, phase: str, label: str | None = None) -> None:
        self.to(self.R, self.p, dur_s, phase, label, pause=True)


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk time law s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 for tau in [0, 1], shape preserved."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def tilt(R: np.ndarray, angle_rad: float) -> np.ndarray:
    """``R`` (3, 3) rotated about its own side axis (+y): a positive angle lowers the tool's +x end."""
    return R @ so3.exp(np.array([0.0, angle_rad, 0.0]))


def holding_rotation(heading: np.ndarray) -> np.ndarray:
    """Tool rotation (3, 3) with +x along the horizontal ``heading`` (3,) and +z up."""
    h = np.array([heading[0], heading[1], 0.0])
    n = np.linalg.norm(h)
    h = np.array([1.0, 0.0, 0.0]) if n < 1e-9 else h / n
    return np.stack([h, np.cross(UP, h), UP], axis=-1)


def _sample(script: _Script, fps: float, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str], dict]:
    """Sample the script at ``fps``: times (N,), tool poses (N, 4, 4), phases and labelled frame indices."""
    Rs, ps, phases, labels = [script.R0], [script.p0], [script.keys[0].phase], {}
    R_prev, p_prev = script.R0, script.p0
    for key in script.keys:
        n = max(1, round(key.dur_s * fps))
        R_seg, p_seg = _segment(R_prev, p_prev, key, np.arange(1, n + 1) / n)
        Rs += R_seg
        ps += p_seg
        phases += [key.phase] * n
        if key.label is not None:
            labels[key.label] = len(ps) - 1
        R_prev, p_prev = key.R, key.p
    R, p = np.array(Rs), np.array(ps)
    T = se3.make(R, p - np.einsum("nij,j->ni", R, f))
    return np.arange(len(ps)) / fps, T, phases, labels


def _dam_deg(tool: ObjectModel) -> float:
    """Extra pouring tilt (degrees) for a tool whose opening is narrower than its cavity: three times the angle
    of the shoulder, from the top of the cavity's wall in to p_func (0 for a mug's rim or a spout beyond the
    wall, 30-45 for a bottle's neck), so that the shoulder slopes down to the mouth."""
    cav = cavity(tool)
    if cav is None:
        return 0.0
    T, r_in, _, z1 = cav
    q = se3.apply(se3.inverse(T), tool.keypoints["function"])
    dam = max(0.0, r_in - np.hypot(q[0], q[1]))
    return float(3.0 * np.degrees(np.arctan2(dam, max(q[2] - z1, 1e-3))))


def _jitter(rng: np.random.Generator, human: bool, lo: float = 0.85, hi: float = 1.2) -> float:
    """A seeded factor for human-like variation (1.0 for the robot, which repeats exactly)."""
    return float(rng.uniform(lo, hi)) if human else 1.0


#: Pound: the tilt a strike winds up by (degrees, the head raised) and how far below the nail's head it aims
#: (m), for a person and for the robot. The robot strikes straight down and aims deeper: a tilt would spend the
#: arm's turn-rate limit and slow the strike, and a minimum-jerk strike slows to a stop at its aim, so a deeper
#: aim meets the nail while still fast.
POUND_STRIKE = {"human": (30.0, 0.01), "robot": (0.0, 0.03)}
#: Pound: how many strikes a person and the robot make. The robot strikes 4 times, twice the judge's
#: POUND_MIN_STRIKES (mftool.sim.judges.pound), so its verdict has a 2x margin on the strike count.
POUND_STRIKES = {"human": 3, "robot": 4}


@dataclass(frozen=True)
class _Setting:
    """What a function script needs: the tool's render vertices relative to p_func (V, 3) in the tool frame,
    the target's interaction point p_goal (3,) in the world, and the target's cavity in the world: its axis
    point ``cav_xy`` (2,), inner radius, inner floor and rim heights (m); no cavity: radius 0, floor and rim
    at p_goal's height."""

    verts: np.ndarray
    p_goal: np.ndarray
    cav_xy: np.ndarray
    r_in: float
    floor_z: float
    rim_z: float
    tool_dam_deg: float = 0.0
    saw: tuple[float, float, int] | None = None

    def front(self) -> float:
        """How far the tool's working face (what lies within 1 cm of its lowest point, held upright) reaches
        ahead of p_func along the tool's +x (m)."""
        low = self.verts[:, 2] < self.verts[:, 2].min() + 0.01
        return float(max(0.0, self.verts[low, 0].max()))

    def lanes(self, half_width_m: float) -> np.ndarray:
        """Sideways offsets (m, along the tool's side axis +y, held upright) of side-by-side strokes that cover a
        strip 2 ``half_width_m`` wide centred on p_func with the working face (see :meth:`front`): the strip's
        width in face widths, to the nearest whole number (a face a little narrower than the strip still
        sweeps what lies at its edges), spread so the outer strokes reach the strip's edges."""
        low = self.verts[:, 2] < self.verts[:, 2].min() + 0.01
        width = float(np.ptp(self.verts[low, 1]))
        n = max(1, round(2.0 * half_width_m / width))
        return np.linspace(-1.0, 1.0, n) * (half_width_m - width / 2.0) if n > 1 else np.zeros(1)

    def lowest(self, R: np.ndarray) -> float:
        """How far the tool reaches below p_func (m) when rotated by R."""
        return float(-(self.verts @ R[2]).min())

    def inside_height(self, R: np.ndarray, p: np.ndarray, margin_m: float) -> float:
        """The lowest height of p_func at horizontal position ``p`` (3,) with rotation R at which the tool
        clears the cavity: above its floor inside the wall, above its rim outside."""
        w = self.verts @ R.T
        r = np.hypot(*(w[:, :2] + p[:2] - self.cav_xy).T)
        inside = r < self.r_in - margin_m
        z_in = self.floor_z - w[inside, 2].min() if inside.any() else -np.inf
        z_out = self.rim_z - w[~inside, 2].min() if (~inside).any() else -np.inf
        return float(max(z_in, z_out) + margin_m)


#: Brush: how far the face's front edge is set into the surface (m), for a person and for the robot. The
#: robot presses deeper: bristles and sponges are compliant (see ``mftool.sim.physics.TOOL_CONTACT``), and
#: set 1 mm in, a long-handled brush held far from its face tips up in the hand under the surface's push and
#: slides in contact for under half its strokes (long_brush: 8 cm of 19 at dt 2 ms; 3 mm in: 13 cm).
BRUSH_PRESS_M = {"human": 0.001, "robot": 0.003}
#: Brush: whether the strokes cover the crumbs side by side (:meth:`_Setting.lanes`). A person brushes once;
#: the robot adds a stroke beside it where the face is much narrower than the crumbs (long_brush: 2.7 cm of
#: 4.8), whose single stroke moved 58-77 % of them, under twice the judge's 40 %.
BRUSH_LANES = {"human": False, "robot": True}


#: The scoop: the bowl's forward tilt while it drags along the floor (on its side, its mouth facing the way
#: it moves), how far short of the far wall the drag stops (m), the drag speed (m/s), and the tilt it is
#: lifted out at (slightly tipped back, toward the handle, so what it holds stays in).
SCOOP_DIG_DEG = 90.0
SCOOP_FRONT_GAP_M = 0.01
SCOOP_DRAG_MPS = 0.07
SCOOP_LIFT_DEG = -5.0
#: The robot's cut: how deep the edge presses into the block (m), the longest saw stroke (m) and how far the
#: edge saws along itself in all (m).
CUT_PRESS_M = 0.012
CUT_SAW_AMPLITUDE_M = 0.03
CUT_SAW_M = 0.12


def _clear_angle(st: _Setting, R_hold: np.ndarray, p: np.ndarray, z: float, lo: float, hi: float) -> float:
    """The smallest tilt (degrees, from ``lo`` below ``hi`` in 2.5-degree steps) at which the tool, p_func at
    the horizontal position of ``p`` (3,) and height ``z``, clears the cavity; ``hi`` when none does."""
    for angle_deg in np.arange(lo, hi, 2.5):
        if st.inside_height(tilt(R_hold, np.deg2rad(angle_deg)), p, 0.003) <= z:
            return float(angle_deg)
    return hi


def _scoop_drag(st: _Setting, R_hold: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the bowl drags through the heap, as a shovel: (R (3, 3), p_func at the start (3,) and at the end
    (3,)). Tipped forward SCOOP_DIG_DEG, it goes down beside the near wall with its lip 3 mm above the floor
    and drags to SCOOP_FRONT_GAP_M short of the far wall, so the heap pours into its mouth. A tool that does
    not fit the cavity tipped so (a user's) drags from the middle, as low as it clears the rim."""
    h, p_goal = R_hold[:, 0], st.p_goal
    R_dig = tilt(R_hold, np.deg2rad(SCOOP_DIG_DEG))
    z_dig = st.floor_z + st.lowest(R_dig) + 0.003
    offsets = np.arange(-st.r_in, st.r_in, 0.0025)
    reach = [o for o in offsets if st.inside_height(R_dig, p_goal + h * o, 0.003) <= z_dig + 1e-6]
    back, front = (reach[0], max(reach[0], reach[-1] - SCOOP_FRONT_GAP_M)) if reach else (0.0, 0.0)
    z = max(z_dig, st.inside_height(R_dig, p_goal + h * back, 0.003))
    p_back, p_front = (p_goal + h * o + UP * (z - p_goal[2]) for o in (back, front))
    return R_dig, p_back, p_front


def _scoop_keys(s: _Script, R_hold: np.ndarray, st: _Setting, speed: float, clear: float) -> None:
    """Append the scoop: down into the dish beside the heap (t_f), dragged through it
    (:func:`_scoop_drag`), then tipped back toward level while it rises, as far as the handle clears the rim
    at each height, and lifted out (``clear`` scales the heights above the rim)."""
    R_dig, p_back, p_front = _scoop_drag(st, R_hold)
    s.to(R_dig, p_back + UP * 0.06 * clear, 1.0 * speed, "transport")
    s.to(R_dig, p_back, 0.6 * speed, "function", "t_f")
    drag_s = max(0.3, float(np.linalg.norm(p_front - p_back)) / SCOOP_DRAG_MPS)
    s.to(R_dig, p_front, drag_s * speed, "function", min_s=drag_s)
    p = s.p.copy()
    R_lift = tilt(R_hold, np.deg2rad(SCOOP_LIFT_DEG))
    a = SCOOP_DIG_DEG
    top = max(st.rim_z + 0.02 * clear + st.lowest(R_lift), p[2] + 0.03)
    for z in np.linspace(p[2], top, 6)[1:]:
        a = _clear_angle(st, R_hold, p, z, SCOOP_LIFT_DEG, a)
        s.to(tilt(R_hold, np.deg2rad(a)), np.array([p[0], p[1], z]), 0.3 * speed, "function")
    s.to(R_lift, s.p + UP * 0.04 * clear, 0.6 * speed, "function")
    s.hold(0.5 * speed, "retreat")


def _robot_saw(tool: ObjectModel, target: ObjectModel, f: np.ndarray) -> tuple[float, float, int]:
    """The robot's cut: (press depth m, saw amplitude m, saw cycles). The edge presses CUT_PRESS_M into
    the block and saws +a, -2a, +a per cycle, CUT_SAW_M of travel in all, with the amplitude a (at most
    CUT_SAW_AMPLITUDE_M) small enough that no other part of the tool low enough to meet the block (the
    handle of a short knife) comes over it: the block's half width across the target (its side axis) plus
    3 mm clear of it."""
    mesh = render_mesh(tool)
    blade = [i for i, p in enumerate(tool.parts) if p.name == tool.interaction_part]
    other = np.unique(mesh.faces[~np.isin(mesh.face_part, blade)])
    v = mesh.vertices[other] - f
    low = v[v[:, 2] < CUT_PRESS_M + 0.003]
    block = target.part(target.interaction_part)
    bv = parts_mesh([block], (0,)).vertices - target.keypoints["interaction"]
    half = float(np.abs(bv @ target.axes[:, 2]).max())
    room = float(np.abs(low[:, 0]).min()) - half - 0.003 if len(low) else CUT_SAW_AMPLITUDE_M
    a = float(np.clip(room, 0.005, CUT_SAW_AMPLITUDE_M))
    return CUT_PRESS_M, a, int(np.ceil(CUT_SAW_M / (4.0 * a) - 1e-9))


def _function_keys(
    function: str,
    s: _Script,
    R_hold: np.ndarray,
    st: _Setting,
    var: dict[str, float],
    speed: float,
    clear: float = 1.0,
) -> None:
    """Append the function's keyframes (transport end, function, retreat) to ``s``; ``clear`` scales the
    heights the tool keeps above the target on its way in and out (1 for the robot)."""
    h, p_goal = R_hold[:, 0], st.p_goal
    if function == "pour":
        # Lip over the bowl, high enough that the upright tool clears the rim; tilt about the side axis
        # (105 degrees for a wide mouth, more for a narrow one: a bottle's shoulder dams the flow) while the
        # lip comes down to 3 cm above the rim (a short drop: few particles bounce out of the bowl), as far
        # as the tilted tool clears it; hold while it empties, tilt back.
        R_pour = tilt(
            R_hold, np.deg2rad(var.get("pour_deg", 105.0 * var["angle"]) + st.tool_dam_deg * var["angle"])
        )
        p_pour = p_goal + UP * 0.03 * var["height"]
        p_up = p_pour.copy()
        p_up[2] = max(p_pour[2], st.rim_z + 0.01 + st.lowest(R_hold))
        p_pour[2] = max(p_pour[2], st.rim_z + 0.01 + st.lowest(R_pour))
        s.to(R_hold, p_up + UP * 0.05 * clear, 1.0 * speed, "transport")
        s.to(R_hold, p_up, 0.5 * speed, "transport")
        s.to(R_pour, p_pour, 1.0 * speed, "function", "t_f")
        s.hold(0.8 * speed, "function")
        s.to(R_hold, p_up, 0.8 * speed, "function", back=True)
        s.to(R_hold, p_up + UP * 0.10 * clear, 0.7 * speed, "retreat")
    elif function == "cut":
        # Edge down onto the block from above, press in, saw back and forth along the edge, lift off: a
        # person presses a few millimetres and saws once; the robot (st.saw) as set by :func:`_robot_saw`.
        press, stroke, cycles = st.saw or (0.004, 0.03 * var["amplitude"], 1)
        pace = stroke / 0.03
        s.to(R_hold, p_goal + UP * 0.08 * clear, 1.0 * speed, "transport")
        s.to(R_hold, p_goal + UP * 0.01, 0.6 * speed, "transport")
        s.to(R_hold, p_goal - UP * press, 0.4 * speed, "function", "t_f")
        for _ in range(cycles):
            s.to(R_hold, s.p + h * stroke, max(0.15, 0.4 * pace) * speed, "function")
            s.to(R_hold, s.p - 2 * h * stroke, max(0.2, 0.6 * pace) * speed, "function")
            s.to(R_hold, s.p + h * stroke, max(0.15, 0.4 * pace) * speed, "function")
        s.to(R_hold, s.p + UP * 0.10 * clear, 0.7 * speed, "retreat")
    elif function == "scoop":
        _scoop_keys(s, R_hold, st, speed, clear)
    elif function == "brush":
        # Bristle face onto the surface behind the crumbs, forward, a short back stroke, forward through them.
        # The strokes are placed by the face's front edge: it is set down a stroke behind p_goal (a face set
        # down on crumbs would crush them) and ends 1.2 strokes past it, so the crumbs stay on the plate.
        # With var["brush_lanes"] (BRUSH_LANES) the same strokes repeat side by side across the crumbs.
        stroke = 0.05 * var["amplitude"]
        edge = h * st.front() + UP * var["brush_press_m"]  # the face's front edge, pressed in, to p_func
        above = UP * (var["brush_press_m"] + 0.06 * clear)  # the edge 6 cm (robot) above the surface
        lanes = st.lanes(BRUSH_CRUMBS_RADIUS_M) if var["brush_lanes"] else np.zeros(1)
        for i, offset in enumerate(lanes):
            p_lane = p_goal + R_hold[:, 1] * offset
            s.to(R_hold, p_lane - h * stroke - edge + above, 1.0 * speed, "function" if i else "transport")
            s.to(R_hold, p_lane - h * stroke - edge, 0.5 * speed, "function", None if i else "t_f")
            s.to(R_hold, p_lane + h * stroke * 0.6 - edge, 0.6 * speed, "function")
            s.to(R_hold, p_lane - h * stroke * 0.2 - edge, 0.4 * speed, "function")
            s.to(R_hold, p_lane + h * stroke * 1.2 - edge, 0.7 * speed, "function")
            last = i == len(lanes) - 1
            s.to(R_hold, s.p + UP * 0.08 * clear, 0.6 * speed, "retreat" if last else "function")
    elif function == "pound":
        # Raise the head and strike the nail head with the striking face, var["strikes"] times (see
        # POUND_STRIKES), driving it in (a strike is as fast for a person as for the robot: it is not paced).
        R_up = tilt(R_hold, -np.deg2rad(var["wind_up_deg"] * var["angle"]))
        s.to(R_hold, p_goal + UP * 0.08 * clear, 1.0 * speed, "transport")
        for i in range(int(var["strikes"])):
            s.to(R_up, p_goal + UP * 0.12 * var["height"], 0.35 * speed, "function")
            p_hit = p_goal - UP * (var["aim_below_m"] + 0.006 * i)
            s.to(R_hold, p_hit, 0.12, "function", "t_f" if i == 0 else None, paced=False)
            s.hold(0.1, "function")
        s.to(R_hold, p_goal + UP * 0.10 * clear, 0.6 * speed, "retreat")
    else:
        raise ConfigError(f"unknown function {function!r}; known: {', '.join(FUNCTIONS)}")


def function_motion(
    function: str,
    tool: ObjectModel,
    target: ObjectModel,
    T_world_from_tool0: np.ndarray,
    T_world_from_target: np.ndarray,
    *,
    rng: np.random.Generator,
    fps: float,
    human: bool,
    pace: HumanPace | None = None,
    heading: np.ndarray | None = None,
) -> Motion:
    """The tool's motion for ``function`` on ``target``, sampled at ``fps`` frames per second.

    ``tool`` and ``target`` are mftool.sim.assets.ObjectModel; poses are (4, 4) in the world frame (table top
    z = 0). ``human=True`` gives demo timing: the tool rests while a hand reaches and grasps it (phases rest,
    approach, grasp), then transport, function, retreat back to its start pose; timing, heights, angles and
    stroke lengths vary with ``rng``; the tool's +x faces the horizontal ``heading`` (3,) while in use
    (None: from its start toward the target; cut takes the sign of the target's side axis nearest it),
    each move is time-scaled to ``pace`` (None: drawn from ``rng``), the tool
    lifted just clear of the target, and a pour tilts by HUMAN_POUR_DEG: past level, unlike the real
    recording's 66 degrees, as a person tips a mug that holds only a layer at its bottom (the simulated
    beads stay in below 90 degrees: at 85 one of 80 reached the bowl, at 95 78 did; at 70 and 80 none of 80
    did, and at 75 none of 250 or 400 either, so a fuller mug does not pour at the real 66 degrees).
    ``human=False`` gives the oracle's robot path: it starts at the grasp (a short grasp phase), with fixed
    timing, so the same inputs give the same motion.
    """
    if function not in FUNCTIONS:
        raise ConfigError(f"unknown function {function!r}; known: {', '.join(FUNCTIONS)}")
    T0 = np.asarray(T_world_from_tool0, dtype=float)
    f = np.asarray(tool.keypoints["function"], dtype=float)
    p_goal = se3.apply(np.asarray(T_world_from_target, dtype=float), target.keypoints["interaction"])
    R0, p0 = T0[:3, :3], se3.apply(T0, f)
    cav = cavity(target)
    if cav is None:
        cav_geom = (p_goal[:2], 0.0, p_goal[2], p_goal[2])
    else:
        T_cav = T_world_from_target @ cav[0]
        cav_geom = (
            T_cav[:2, 3],
            cav[1],
            float(se3.apply(T_cav, [0, 0, cav[2]])[2]),
            float(se3.apply(T_cav, [0, 0, cav[3]])[2]),
        )
    saw = _robot_saw(tool, target, f) if function == "cut" and not human else None
    st = _Setting(edge_samples(render_mesh(tool)) - f, p_goal, *cav_geom, _dam_deg(tool), saw)
    var = {k: _jitter(rng, human, 0.9, 1.1) for k in ("height", "angle", "amplitude")}
    speed = _jitter(rng, human) * (1.0 if human else 0.8)
    var["wind_up_deg"], var["aim_below_m"] = POUND_STRIKE["human" if human else "robot"]
    var["strikes"] = POUND_STRIKES["human" if human else "robot"]
    var["brush_press_m"] = BRUSH_PRESS_M["human" if human else "robot"]
    var["brush_lanes"] = BRUSH_LANES["human" if human else "robot"]

    s = _Script(R0, p0)
    if human:
        var["pour_deg"] = float(rng.uniform(*HUMAN_POUR_DEG))
        s.pace = human_pace(float(rng.uniform())) if pace is None else pace
        s.f, s.rng = f, rng
        s.hold(_jitter(rng, human, 0.3, 0.6), "rest")
        s.hold(_jitter(rng, human, 0.9, 1.4), "approach")
        s.hold(_jitter(rng, human, 0.3, 0.5), "grasp", "t_g")
    else:
        s.hold(0.3, "grasp", "t_g")
    heading = p_goal - p0 if heading is None else np.asarray(heading, dtype=float)
    if function == "cut":  # slice across the target's long axis, from the tool's side
        side = se3.rotate(T_world_from_target, target.axes[:, 2])
        heading = side if side @ heading >= 0 else -side
    R_hold = holding_rotation(heading)
    if human:
        # Lift and carry in one blended move to just above the function's first keyframe, clear of the
        # target's rim; at the end carry back and set down in one.
        dry = _Script(R_hold, p_goal)
        _function_keys(function, dry, R_hold, st, var, speed, HUMAN_CLEARANCE)
        first = dry.keys[0]
        z = max(first.p[2], st.rim_z + 0.015 + st.lowest(first.R))
        s.to(first.R, np.array([first.p[0], first.p[1], z]), 1.0, "transport", rise=HUMAN_RISE)
        _function_keys(function, s, R_hold, st, var, speed, HUMAN_CLEARANCE)
        s.to(R0, p0, 1.2, "retreat", rise=-HUMAN_RISE)
        s.hold(_jitter(rng, human, 0.2, 0.4), "retreat")
    else:
        lift = UP * 0.12 * var["height"]
        s.to(R0, p0 + lift, 0.6 * speed, "transport")
        s.to(R_hold, p_goal + lift + UP * 0.06, 1.2 * speed, "transport")
        _function_keys(function, s, R_hold, st, var, speed)

    t_s, T, phases, labels = _sample(s, fps, f)
    keyframes = {"t_0": 0, "t_g": labels["t_g"], "t_f": labels["t_f"], "t_end": len(t_s) - 1}
    return Motion(t_s, T, tuple(phases), keyframes)
