"""The MuJoCo world of a physics check: table, target, held tool, and the function's particles or nail.

The target stands still on the table (its geoms are fixed to the world), except a pound target's nail,
which sits on a vertical slide joint with a stiff spring and sticks or slips (``World.step``): the wood holds
it elastically against any push, and only a contact that begins as a strike (the tool arriving at
NAIL_SLIP_MPS or faster) lets it slide, as far as the strike's kinetic energy drives it against NAIL_SLIDE_N,
so each strike drives it in for good by its own energy and a push or a tap leaves it. A cut target's block (its interaction part) yields along the blade: the
tool's interaction part passes into it while every other part of the tool meets it as a solid and the board
under it stops the blade; the cut judge measures the kerf the edge sweeps. The tool is a free body of
realistic mass with gravity compensation, welded to a mocap body that follows the end effector; contacts
therefore see the tool's real velocity. Particles: beads in the tool for pour, a heap of small cubes in the
container for scoop, small cubes (crumbs) on the plate for brush. Settings follow the measured ones (CG
solver, implicitfast, pyramidal cone, contact time constant 2 dt).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mftool.errors import InputError
from mftool.geometry import se3, so3
from mftool.log._generated.sim_scene_pb2 import SimScene
from mftool.log.convert import from_pose
from mftool.sim.assets import Geom, ObjectModel, build, physics_geoms
from mftool.sim.cavity import cavity

#: Particle setup per function: (count, radius m, mass kg).
PARTICLES = {"pour": (80, 0.0035, 0.0006), "scoop": (200, 0.0035, 0.0004), "brush": (30, 0.003, 0.0003)}
#: Particle geometry and contact: pour particles are beads; scoop particles 7 mm cubes that heap like
#: diced food (friction 0.5: a bowl pushed into the mound sinks in rather than jamming); brush crumbs
#: 6 mm cubes that slide rather than roll.
PARTICLE_SHAPE = {"scoop": 'type="box" size="{r} {r} {r}"', "brush": 'type="box" size="{r} {r} {r}"'}
CONTACT = {"scoop": 'friction="0.5 0.005 0.0001"'}
#: The scoop heap: a mound on the middle of the container's floor, this wide and this tall (m); narrow enough
#: that a scoop 5 cm off to the side (a negative control) barely grazes it.
SCOOP_HEAP_RADIUS_M = 0.035
SCOOP_HEAP_HEIGHT_M = 0.038
BRUSH_CRUMBS_RADIUS_M = 0.024
#: Contact of the tool's interaction part per function. Bristles and sponges are compliant: MuJoCo's default
#: contact softness (time constant 20 ms) instead of 2 dt, so a crumb caught under the face is pressed into it
#: rather than shot out at metres per second. Diced food is soft too: a deep cup (a ladle's, a measuring
#: scoop's) has no room beside the heap and is set down on its edge, and with the rigid contact the cubes
#: caught under it were shot out (up to 23 cm above the floor, the ladle on layout 1) and the heap scattered
#: before the drag; softly pressed, they stay, and the measuring scoop holds 23-38 cubes (was 6-17).
TOOL_CONTACT = {"brush": ' solref="0.02 1"', "scoop": ' solref="0.02 1"'}
#: Collision bits: the nail passes through its block (it sits in a hole) but meets the tool.
NAIL_COLLISION = ' contype="2" conaffinity="2"'
TOOL_COLLISION = ' contype="3" conaffinity="3"'
NAIL_STIFFNESS_N_PER_M = 20000.0
#: The nail's moving mass (kg): heavy enough for its stiff spring to stay stable at the largest time step.
NAIL_MASS_KG = 0.05
NAIL_YIELD_N = 15.0
#: The nail slides only under a contact that began with the tool moving toward it this fast (m/s): an impact
#: drives it, a push does not.
NAIL_SLIP_MPS = 0.1
#: The wood's resistance to a sliding nail (N): a strike drives it (kinetic energy) / this far.
NAIL_SLIDE_N = 40.0
#: A strike lasts through bounces shorter than this (s).
NAIL_BOUNCE_S = 0.02
#: Collision bits for cut: the block being cut (the target's interaction part) lets the blade (the tool's
#: interaction part) through, along its path, and stops every other part of the tool; the board under it
#: stops the blade too.
CUT_BLOCK_COLLISION = ' contype="2" conaffinity="2"'
BLADE_COLLISION = ' contype="5" conaffinity="5"'


@dataclass(frozen=True)
class PhysicsConfig:
    """Simulation settings. ``dt_s`` time step (s; 0.004 is enough for fast tests); ``particles`` overrides
    the particle count (None = the function's default); ``seed`` jitters particle start positions."""

    dt_s: float = 0.002
    particles: int | None = None
    seed: int = 0


@dataclass
class World:
    """A built simulation: the model, its data, and the ids a check needs."""

    model: mujoco.MjModel
    data: mujoco.MjData
    tool_body: int
    mocap: int
    tool_geoms: dict[str, list[int]]
    target_geoms: dict[str, list[int]]
    particle_bodies: np.ndarray
    particle_geoms: np.ndarray
    nail_joint: int
    T_base_from_target: np.ndarray
    tool_model: ObjectModel
    target_model: ObjectModel
    nail_driven_to: float = 0.0  # the nail joint's deepest yielded position (m, <= 0)
    nail_apart_s: float = float("inf")  # how long the tool has not touched the nail
    nail_slide_to: float = 0.0  # how deep the present strike's energy can drive the nail (m, <= 0)

    def set_ee(self, T_base_from_ee: np.ndarray) -> None:
        """Move the mocap end effector to ``T_base_from_ee`` (4, 4)."""
        self.data.mocap_pos[self.mocap] = T_base_from_ee[:3, 3]
        self.data.mocap_quat[self.mocap] = _wxyz(T_base_from_ee[:3, :3])

    def step(self) -> None:
        """One time step. The nail sticks and slips: the wood holds it elastically on its spring (static
        friction: a push, however slow or hard, only bends it, and it springs back) unless the tool struck
        it, its contact with the nail head starting at NAIL_SLIP_MPS or faster toward it. A strike's kinetic
        energy (the tool's mass, its speed at contact) is then spent driving the nail against the wood's
        sliding resistance NAIL_SLIDE_N: the nail slides (its spring's rest position follows it down, the
        spring pushing back with NAIL_YIELD_N) until it has gone that far, the contact ends (bounces shorter
        than NAIL_BOUNCE_S do not end it) or it stops; what the arm pushes after the impact does not drive it.
        Once released (moving up again) the rest position drops to the deepest point it slid to, so a strike
        drives it in for good."""
        approach = self._approach_mps() if self.nail_joint >= 0 else 0.0
        mujoco.mj_step(self.model, self.data)
        if self.nail_joint < 0:
            return
        touching = self._tool_on_nail()
        if touching and self.nail_apart_s >= NAIL_BOUNCE_S and approach >= NAIL_SLIP_MPS:
            energy_j = 0.5 * self.model.body_mass[self.tool_body] * approach**2
            self.nail_slide_to = self.nail_driven_to - energy_j / NAIL_SLIDE_N
        self.nail_apart_s = 0.0 if touching else self.nail_apart_s + self.model.opt.timestep
        if self.nail_apart_s >= NAIL_BOUNCE_S:
            self.nail_slide_to = self.nail_driven_to
        adr = self.model.jnt_qposadr[self.nail_joint]
        q, rest = self.data.qpos[adr], self.model.qpos_spring[adr]
        v = self.data.qvel[self.model.jnt_dofadr[self.nail_joint]]
        sliding = q > self.nail_slide_to and q + NAIL_YIELD_N / NAIL_STIFFNESS_N_PER_M < rest
        if sliding:
            self.model.qpos_spring[adr] = q + NAIL_YIELD_N / NAIL_STIFFNESS_N_PER_M
            self.nail_driven_to = min(self.nail_driven_to, float(q))
        elif q <= self.nail_slide_to < self.nail_driven_to:  # the strike's energy is spent: it sticks there
            self.nail_driven_to = self.nail_slide_to
            self.model.qpos_spring[adr] = self.nail_slide_to
        elif v > 0:
            self.model.qpos_spring[adr] = min(rest, self.nail_driven_to)

    def _tool_on_nail(self) -> bool:
        """Whether any tool geom touches the nail now."""
        d, m = self.data, self.model
        b1, b2 = m.geom_bodyid[d.contact.geom1[: d.ncon]], m.geom_bodyid[d.contact.geom2[: d.ncon]]
        nail = m.jnt_bodyid[self.nail_joint]
        return bool(np.any(((b1 == nail) & (b2 == self.tool_body)) | ((b2 == nail) & (b1 == self.tool_body))))

    def _approach_mps(self) -> float:
        """How fast the tool's point over the nail head moves down now (m/s)."""
        res = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self.tool_body, res, 0)
        nail = self.model.jnt_bodyid[self.nail_joint]
        r = self.data.xpos[nail] - self.data.xipos[self.tool_body]
        return float(-(res[3:] + np.cross(res[:3], r))[2])

    def tool_pose(self) -> np.ndarray:
        """T_base_from_tool (4, 4) now."""
        return se3.make(self.data.xmat[self.tool_body].reshape(3, 3), self.data.xpos[self.tool_body])

    def particle_positions(self) -> np.ndarray:
        """(P, 3) particle centres in the base frame."""
        return self.data.xpos[self.particle_bodies].copy()

    def nail_depth_m(self) -> float:
        """How far the nail has been driven down (m); 0 without a nail."""
        if self.nail_joint < 0:
            return 0.0
        return float(-self.data.qpos[self.model.jnt_qposadr[self.nail_joint]])

    def nail_set_m(self) -> float:
        """How far the nail has been driven in for good (m): the deepest point it slid to; 0 without a
        nail."""
        return -self.nail_driven_to

    def geoms_of(self, role: str, part: str) -> list[int]:
        """Geom ids of ``part`` of the tool or the target."""
        return (self.tool_geoms if role == "tool" else self.target_geoms).get(part, [])


def _wxyz(R: np.ndarray) -> np.ndarray:
    x, y, z, w = so3.to_quat(R)
    return np.array([w, x, y, z])


def _fmt(values: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.asarray(values, dtype=float).reshape(-1))


def _pose_attr(T: np.ndarray) -> str:
    return f'pos="{_fmt(T[:3, 3])}" quat="{_fmt(_wxyz(T[:3, :3]))}"'


def _geom_volume(g: Geom) -> float:
    s = g.size
    if g.shape == "box":
        return 8 * s[0] * s[1] * s[2]
    if g.shape == "cylinder":
        return np.pi * s[0] ** 2 * 2 * s[1]
    if g.shape == "capsule":
        return np.pi * s[0] ** 2 * 2 * s[1] + 4 / 3 * np.pi * s[0] ** 3
    if g.shape == "sphere":
        return 4 / 3 * np.pi * s[0] ** 3
    v = g.vertices
    return float(np.prod(v.max(axis=0) - v.min(axis=0))) * 0.5


class _Xml:
    """Collects assets, bodies and geom names while the model is written."""

    def __init__(self) -> None:
        self.assets: list[str] = []
        self.names: list[tuple[str, str, str]] = []  # (geom name, role, part)

    def geoms(
        self,
        geoms: list[Geom],
        role: str,
        T_body_from_obj: np.ndarray,
        mass_kg: float = 0.0,
        extra: str = "",
        part_extra: dict[str, str] | None = None,
    ) -> str:
        vols = np.array([_geom_volume(g) for g in geoms])
        out = []
        for i, g in enumerate(geoms):
            attrs = (part_extra or {}).get(g.part, extra)  # a part's own attributes replace the common ones
            name = f"{role}_{len(self.names)}"
            self.names.append((name, role, g.part))
            T = T_body_from_obj @ g.T_obj_from_geom
            mass = f' mass="{mass_kg * vols[i] / vols.sum():.9g}"' if mass_kg > 0 else ""
            if g.shape == "mesh":
                self.assets.append(f'<mesh name="m_{name}" vertex="{_fmt(g.vertices)}"/>')
                shape = f'type="mesh" mesh="m_{name}"'
            else:
                shape = f'type="{g.shape}" size="{_fmt(g.size)}"'
            out.append(f'<geom name="{name}" {shape} {_pose_attr(T)}{mass}{attrs}/>')
        return "\n".join(out)


def _fill(
    cav: tuple[np.ndarray, float, float, float],
    n: int,
    r: float,
    rng: np.random.Generator,
    heap: tuple[np.ndarray, float, float] | None = None,
) -> np.ndarray:
    """Up to ``n`` sphere centres (n, 3) in the object frame, layer by layer on a jittered grid inside the
    cavity from its floor up; ``heap`` = (centre (3,) in the object frame, radius m, height m) piles them in a
    cone."""
    T, r_in, z0, z1 = cav
    step = 2 * r + 0.0012
    g = np.arange(-r_in, r_in + 1e-9, step)
    xy = np.array([(x, y) for x in g for y in g if np.hypot(x, y) <= r_in - r - 0.001])
    layers = max(1, int((z1 - z0 - r) // step))
    z = z0 + r + 0.001 + step * np.arange(layers)
    keep = [np.ones(len(xy), bool)] * layers
    if heap is not None:  # a cone: each layer's radius shrinks to zero at the heap's height
        c, radius, height = se3.apply(se3.inverse(T), heap[0]), heap[1], heap[2]
        d = np.hypot(xy[:, 0] - c[0], xy[:, 1] - c[1])
        keep = [d <= radius * (1 - (zk - z0) / height) for zk in z]
    pts = np.concatenate([np.c_[xy[k], np.full(k.sum(), zk)] for k, zk in zip(keep, z, strict=True)])[:n]
    pts[:, :2] += rng.uniform(-0.0004, 0.0004, size=(len(pts), 2))
    return se3.apply(T, pts)


def particle_start(
    function: str, tool: ObjectModel, target: ObjectModel, config: PhysicsConfig
) -> tuple[str, np.ndarray, float, float]:
    """Where the function's particles start: (owner "tool" | "target", centres (P, 3) in the owner's
    frame, radius m, mass kg each). No particles for cut and pound."""
    if function not in PARTICLES:
        return "", np.zeros((0, 3)), 0.0, 0.0
    n, r, m = PARTICLES[function]
    n = n if config.particles is None else config.particles
    rng = np.random.default_rng(config.seed)
    if function == "brush":  # crumbs on a jittered grid in a disc around the interaction point
        step = 2 * r + 0.0015
        g = np.arange(-BRUSH_CRUMBS_RADIUS_M, BRUSH_CRUMBS_RADIUS_M + 1e-9, step)
        xy = np.array([(x, y) for x in g for y in g if np.hypot(x, y) <= BRUSH_CRUMBS_RADIUS_M])[:n]
        xy += rng.uniform(-0.0008, 0.0008, size=xy.shape)
        pts = target.keypoints["interaction"] + np.c_[xy, np.full(len(xy), r + 0.0005)]
        return "target", pts, r, m
    owner = tool if function == "pour" else target
    cav = cavity(owner)
    if cav is None:
        return owner.role, np.zeros((0, 3)), r, m
    heap = None
    if function == "scoop":  # a mound under the interaction point (the motion scoops there), clear of the
        # wall: layers up to SCOOP_HEAP_HEIGHT_M, narrowing by a third to the top (a cone 3x as tall)
        radius = min(cav[1] - 0.005, SCOOP_HEAP_RADIUS_M)
        heap = (target.keypoints["interaction"], radius, 3.0 * SCOOP_HEAP_HEIGHT_M)
        cav = (cav[0], cav[1], cav[2], cav[2] + SCOOP_HEAP_HEIGHT_M)
    return owner.role, _fill(cav, n, r, rng, heap), r, m


def _nail_parts(target: ObjectModel) -> set[str]:
    """Parts that move with the nail: those named nail*, or the interaction part."""
    named = {p.name for p in target.parts if p.name.startswith("nail")}
    return named or {target.interaction_part}


def build_world(
    function: str,
    tool: ObjectModel,
    target: ObjectModel,
    T_base_from_tool0: np.ndarray,
    T_base_from_target: np.ndarray,
    T_base_from_ee0: np.ndarray,
    config: PhysicsConfig,
) -> World:
    """The MuJoCo world for one check, with the tool held at its start pose by the end effector."""
    x = _Xml()
    dt = config.dt_s
    tgt_geoms = physics_geoms(target)
    nail = _nail_parts(target) if function == "pound" else set()
    fixed = [g for g in tgt_geoms if g.part not in nail]
    moving = [g for g in tgt_geoms if g.part in nail]
    nail_body = ""
    if moving:
        nail_body = (
            '<body name="nail" pos="0 0 0">'
            f'<joint name="nail" type="slide" axis="0 0 1" stiffness="{NAIL_STIFFNESS_N_PER_M}" '
            f'damping="30" range="-0.05 0.005" limited="true"/>'
            f"{x.geoms(moving, 'target', np.eye(4), NAIL_MASS_KG, NAIL_COLLISION)}</body>"
        )
    tool_part = (
        {tool.interaction_part: TOOL_COLLISION + TOOL_CONTACT[function]} if function in TOOL_CONTACT else {}
    )
    target_part = {}
    if function == "cut":
        tool_part = {tool.interaction_part: BLADE_COLLISION}
        target_part = {target.interaction_part: CUT_BLOCK_COLLISION}
    owner, pts, r, m = particle_start(function, tool, target, config)
    T_owner = T_base_from_tool0 if owner == "tool" else T_base_from_target
    particles = []
    contact = CONTACT.get(function, 'friction="0.6 0.005 0.0001"')
    for i, p in enumerate(se3.apply(T_owner, pts) if len(pts) else []):
        shape = PARTICLE_SHAPE.get(function, 'type="sphere" size="{r}"').format(r=r)
        particles.append(
            f'<body name="p{i}" pos="{_fmt(p)}"><freejoint/>'
            f'<geom name="particle_{i}" {shape} mass="{m}" {contact}/></body>'
        )
    xml = f"""<mujoco model="mftool_check">
<option timestep="{dt}" solver="CG" integrator="implicitfast" cone="pyramidal" iterations="50" tolerance="1e-6"/>
<default><geom solref="{2 * dt:.6g} 1" friction="0.8 0.005 0.0001" condim="3"/></default>
<asset>@ASSETS@</asset>
<worldbody>
<geom name="table" type="plane" size="2 2 0.1" pos="0 0 0"/>
<body name="target" {_pose_attr(T_base_from_target)}>
{x.geoms(fixed, "target", np.eye(4), part_extra=target_part)}
{nail_body}
</body>
<body name="tool" {_pose_attr(T_base_from_tool0)} gravcomp="1"><freejoint/>
{x.geoms(physics_geoms(tool), "tool", np.eye(4), tool.mass_kg, TOOL_COLLISION, tool_part)}
</body>
<body name="ee" mocap="true" {_pose_attr(T_base_from_ee0)}/>
{"".join(particles)}
</worldbody>
<equality><weld body1="ee" body2="tool" solref="{max(0.004, 2 * dt):.6g} 1"/></equality>
</mujoco>"""
    xml = xml.replace("@ASSETS@", "".join(x.assets))
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    tool_geoms: dict[str, list[int]] = {}
    target_geoms: dict[str, list[int]] = {}
    for name, role, part in x.names:
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        (tool_geoms if role == "tool" else target_geoms).setdefault(part, []).append(gid)
    n = len(particles)
    bodies = np.array(
        [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"p{i}") for i in range(n)], dtype=int
    )
    pgeoms = np.array(
        [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"particle_{i}") for i in range(n)], dtype=int
    )
    return World(
        model=model,
        data=data,
        tool_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "tool"),
        mocap=int(model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ee")]),
        tool_geoms=tool_geoms,
        target_geoms=target_geoms,
        particle_bodies=bodies,
        particle_geoms=pgeoms,
        nail_joint=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "nail") if moving else -1,
        T_base_from_target=np.asarray(T_base_from_target, dtype=float),
        tool_model=tool,
        target_model=target,
    )


def scene_layout(scene: SimScene) -> tuple[ObjectModel, ObjectModel, np.ndarray, np.ndarray]:
    """The tool and target of a /gt/scene message, built from their names and shape seeds, with their poses
    at frame 0: (tool, target, T_frame_from_tool (4, 4), T_frame_from_target (4, 4)) in ``scene.frame_id``."""
    found: dict[str, tuple[ObjectModel, np.ndarray]] = {}
    for obj in scene.objects:
        if obj.role in ("tool", "target") and obj.role not in found:
            found[obj.role] = (build(obj.name, obj.shape_seed), from_pose(obj.pose))
    missing = [r for r in ("tool", "target") if r not in found]
    if missing:
        raise InputError(f"/gt/scene: no object with role {' or '.join(missing)}")
    (tool, T_tool), (target, T_target) = found["tool"], found["target"]
    return tool, target, T_tool, T_target
