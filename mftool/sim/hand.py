"""A human hand and arm wrapped around a handle: the grips, 21 MANO joints, and the posed hand with its skin.

The hand is posed in a *grip frame* G: origin on the axis of the gripped rod (the tool's handle near p_grasp),
+x along the rod toward the tool's functional end, +y from the rod toward the palm, +z = x cross y, the way
the fingers leave the palm before they curl round the rod. The forearm leaves the wrist along -z. A right
hand keeps the index finger toward +x; a left hand is the mirror image (x -> -x).

Grip styles: "power", the fist round a straight handle (knife, hammer, brush); "pinch", what
:func:`tool_grip` gives a mug's or teapot's loop handle, as the person in the real recording holds it: from
outside the handle, the fingers pointing at the body (+z from the bar into the loop), the index finger
through the top of the loop and round the bar, the others curled against the bar's outside below it, the
thumb on the handle's side beside the index finger, the back of the hand (+y) along the loop's normal;
"hook2" / "hook1", two (or one) fingers hooked through the loop from its side, the others curled under it,
the thumb on top (here +y points from the bar into the loop, the fingers pass through along +z).

Joints follow MANO order: wrist, thumb 1-4 (CMC, MCP, IP, tip), then index, middle, ring and pinky 1-4
(MCP, PIP, DIP, tip). Sizes are those of an adult hand (palm 9.5 cm long, middle finger 10 cm).

:func:`pose_hand` places the joints in the world and wraps them in the skin of :mod:`mftool.sim.skin`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.geometry import se3, so3
from mftool.sim import skin
from mftool.sim.assets import ObjectModel, RenderMesh
from mftool.sim.cavity import container

JOINT_NAMES = (
    "wrist",
    *(f"{finger}{i}" for finger in ("thumb", "index", "middle", "ring", "pinky") for i in range(1, 5)),
)
_PALM_LENGTH_M = 0.095
_PALM_THICKNESS_M = 0.026
# Per finger: offset of the MCP along the rod (m), phalanx lengths (m), radius (m).
_FINGERS = (
    (0.032, (0.045, 0.026, 0.022), 0.0085),
    (0.011, (0.048, 0.030, 0.023), 0.0088),
    (-0.010, (0.044, 0.028, 0.022), 0.0083),
    (-0.029, (0.035, 0.021, 0.019), 0.0075),
)
_THUMB_RADIUS_M = 0.0095
_FOREARM_M = 0.26
GRIP_STYLES = ("power", "hook1", "hook2", "pinch")
#: The steepest a pinching hand's forearm rises from the wrist (rad): the wrist bends beyond it.
_PINCH_FOREARM_RAD = np.deg2rad(30.0)
#: How far a pinching hand turns its back up toward the camera about its fingers (grip z, rad) while the
#: held object stands upright (a camera above the table sees the back of the hand, not its thumb side).
PINCH_ROLL_RAD = np.deg2rad(-80.0)
#: The same once the object is tipped 90 degrees or more (mftool.sim.demo blends between them).
PINCH_TIPPED_ROLL_RAD = np.deg2rad(30.0)
#: A finger's width as it passes through a loop handle (m): the loop's clear length fits this many.
_HOOK_FINGER_M = 0.018


@dataclass(frozen=True)
class Grip:
    """Where a hand holds an object: ``T_obj_from_grip`` (4, 4), the rod radius ``radius_m``, the grip
    ``style`` (GRIP_STYLES) and, for a hook grip, the loop's clear length along the bar ``span_m``."""

    T_obj_from_grip: np.ndarray
    radius_m: float
    style: str = "power"
    span_m: float = 0.0


@dataclass(frozen=True)
class HandPose:
    """A posed hand in the world: ``joints`` (21, 3) in MANO order, ``elbow`` (3,), and its ``mesh``
    (world coordinates, identity pose)."""

    joints: np.ndarray
    elbow: np.ndarray
    mesh: RenderMesh


def _axis_and_centre(part, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rod axis direction (3,) and the point on the axis (3,) nearest ``p`` (3,), in the part frame."""
    if part.shape == "box":
        axis = np.eye(3)[int(np.argmax(part.size))]
    elif part.shape == "ring" or part.shape == "tube":
        # Hold the ring's wall: the rod runs along the wall's tangent at p.
        radial = np.array([p[0], p[1], 0.0])
        radial /= max(np.linalg.norm(radial), 1e-9)
        mid = (part.size[0] - part.size[1] / 2) * radial
        return np.cross([0.0, 0.0, 1.0], radial), np.array([mid[0], mid[1], p[2]])
    elif part.shape in ("cylinder", "capsule"):
        axis = np.array([0.0, 0.0, 1.0])
    else:
        axis = np.array([1.0, 0.0, 0.0])
    return axis, axis * float(axis @ p)


def _loop_span(tool: ObjectModel, part, c: np.ndarray, a: np.ndarray) -> float:
    """The clear length (m) of a loop handle's bar: a rod beside the tool's container (a bottomed tube),
    outside its wall, with ``c`` (3,) its axis point and ``a`` (3,) its direction in the object frame; 0 when
    the handle is not such a bar (a straight handle, or no container)."""
    body = container(tool)
    if part.shape not in ("capsule", "cylinder", "box") or body is None:
        return 0.0
    q = se3.apply(se3.inverse(body.T_obj_from_part), c)
    if np.hypot(q[0], q[1]) < body.size[0] or abs(se3.rotate(body.T_obj_from_part, [0, 0, 1]) @ a) < 0.7:
        return 0.0
    if part.shape == "box":
        length, thick = 2 * max(part.size), 2 * min(part.size)
    else:
        length, thick = 2 * part.size[1] + 2 * part.size[0], 2 * part.size[0]
    return max(0.0, length - 2 * thick)


def tool_grip(tool: ObjectModel) -> Grip:
    """The grip on ``tool``'s handle at p_grasp: rod axis from the handle part's shape, the index finger
    toward p_func. A loop handle (a bar beside a container) is pinched: +z from the bar toward the container,
    +y = z cross x; any other handle gets the power grip with the palm on the side of the handle where
    p_grasp lies."""
    part = tool.part(tool.handle_part)
    T_obj_from_part = part.T_obj_from_part
    p_grasp = tool.keypoints["grasp"]
    p_local = se3.apply(se3.inverse(T_obj_from_part), p_grasp)
    axis_local, c_local = _axis_and_centre(part, p_local)
    a = se3.rotate(T_obj_from_part, axis_local)
    c = se3.apply(T_obj_from_part, c_local)
    if a @ (tool.keypoints["function"] - p_grasp) < 0:
        a = -a
    radial = p_grasp - c
    radial -= a * (a @ radial)
    radius = float(np.linalg.norm(radial))
    if radius < 1e-4:
        # p_grasp on the axis (a degenerate spec): put the palm on the tool's top side.
        radial = np.array([0.0, 0.0, 1.0]) - a * a[2]
        radius = 0.01
    d = radial / np.linalg.norm(radial)
    span = _loop_span(tool, part, c, a)
    if span > 0:
        # A side pinch: the fingers point from outside the handle toward the container (+z), the back of
        # the hand faces +y, along the loop's normal, and the index finger passes through the loop.
        d = -d
        return Grip(se3.make(np.stack([a, np.cross(d, a), d], axis=-1), c), radius, "pinch", span)
    return Grip(se3.make(np.stack([a, d, np.cross(a, d)], axis=-1), c), radius, "power", span)


def rim_grip(T_world_from_obj: np.ndarray, vertices: np.ndarray, toward_world: np.ndarray) -> Grip:
    """A grip on the top edge of an object (vertices (V, 3) in its frame) on the side facing the world point
    ``toward_world`` (3,): the rod runs horizontally along that edge, the palm on top. Returns the grip in
    the object's frame."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centre = (lo + hi) / 2
    toward = se3.apply(se3.inverse(T_world_from_obj), toward_world) - centre
    toward[2] = 0.0
    toward /= max(np.linalg.norm(toward), 1e-9)
    # Distance from the centre to the bounding box edge along ``toward``.
    reach = float(np.min((hi[:2] - centre[:2]) / np.maximum(np.abs(toward[:2]), 1e-9)))
    c = centre + toward * reach
    c[2] = hi[2]
    # Palm on top (+y of the grip = up), forearm back toward ``toward_world`` (-z of the grip = toward).
    a = np.cross(toward, [0.0, 0.0, 1.0])
    d = np.array([0.0, 0.0, 1.0])
    return Grip(se3.make(np.stack([a, d, np.cross(a, d)], axis=-1), c), 0.006)


def _chain(start: np.ndarray, direction: np.ndarray, bend_axis: np.ndarray, lengths, bends) -> np.ndarray:
    """Joint positions (len + 1, 3) of a planar chain: each segment turns by ``bends[i]`` radians about
    ``bend_axis`` (3,) before it is laid down."""
    pts, d = [start], direction / np.linalg.norm(direction)
    for length, bend in zip(lengths, bends, strict=True):
        d = so3.exp(bend_axis * bend) @ d
        pts.append(pts[-1] + length * d)
    return np.array(pts)


def _hook_layout(radius_m: float, style: str, span_m: float) -> tuple[list[float], list[bool]]:
    """Per finger (index to pinky): the MCP's offset along the bar (m) and whether it passes through the
    loop. The hooked fingers share the loop's clear length about its middle; the others curl under the
    loop's bottom, clear of the bar's stub (``radius_m`` thick), a knuckle apart (19 mm). A pinch passes the
    index finger through the top of the loop; the others curl against the outside of the bar below it, a
    knuckle apart."""
    pitch = 0.019
    if style == "pinch":
        top = span_m / 2 - _HOOK_FINGER_M / 2
        return [top - k * pitch for k in range(4)], [True, False, False, False]
    n_in = 2 if style == "hook2" else 1
    offsets = [(n_in - 1) / 2 * pitch - k * pitch for k in range(n_in)]
    below = -span_m / 2 - 2 * radius_m - 0.008
    offsets += [below - k * pitch for k in range(4 - n_in)]
    return offsets, [k < n_in for k in range(4)]


#: Hook grip bends (rad) at full closure. Through the loop: the proximal phalanx nearly straight past the
#: bar's inner side, the middle one turned round the bar's far side, the distal curled back onto its outside.
#: Under the loop: a loose fist.
_HOOK_BENDS = (0.1, np.pi / 2 - 0.1, 1.5)
_FIST_BENDS = (1.3, 1.6, 1.1)
#: An open hand at rest (closure 0): every finger a little curled at each joint (rad), spread apart in the
#: palm's plane (rad, index .. pinky; positive toward the index side), as a relaxed hand is; fingers held
#: straight and side by side read as a paddle to a hand detector.
_OPEN_BENDS = (0.25, 0.35, 0.2)
_OPEN_SPREAD = (0.14, 0.03, -0.08, -0.2)


def _hook_knuckles_z(radius_m: float) -> float:
    """Where a hook grip's knuckles lie along the fingers' direction (grip z, m): an index finger's proximal
    phalanx back from the bar, so its PIP lies just beyond the bar's far side."""
    _, lengths, r_f = _FINGERS[0]
    return radius_m + r_f - lengths[0] * float(np.cos(_HOOK_BENDS[0]))


def hand_joints(radius_m: float, closure: float, style: str = "power", span_m: float = 0.0) -> np.ndarray:
    """The 21 joints (21, 3) of a right hand in the grip frame around a rod of ``radius_m``; ``closure`` in
    [0, 1] goes from a relaxed open hand to the grip of ``style`` (GRIP_STYLES): "power" wraps every finger
    round the rod and closes the thumb on its far side; a hook passes the fingers through the loop (of clear
    length ``span_m``) round the bar, curls the others under the loop, and lays the thumb on top of the
    handle; a pinch passes the index finger through the top of the loop, curls the others against the
    bar's outside and lays the thumb on the handle's side beside the index finger."""
    c = float(np.clip(closure, 0.0, 1.0))
    x, _, z = np.eye(3)
    joints = np.zeros((21, 3))
    hook = style != "power"
    if hook:
        offsets, through = _hook_layout(radius_m, style, span_m)
    else:
        offsets, through = [f[0] for f in _FINGERS], [True] * 4
    shift = float(np.mean(offsets)) - float(np.mean([f[0] for f in _FINGERS]))
    palm_y = radius_m + _PALM_THICKNESS_M / 2
    z0 = _hook_knuckles_z(radius_m) if hook else 0.0  # the knuckles along the fingers' direction
    for k, ((_, lengths, r_f), offset, wraps) in enumerate(zip(_FINGERS, offsets, through, strict=True)):
        R = radius_m + r_f
        if hook:
            goal = _HOOK_BENDS if wraps else _FIST_BENDS
        else:
            goal = [
                min(w, lim)
                for w, lim in zip(
                    (
                        lengths[0] / (2 * R),
                        (lengths[0] + lengths[1]) / (2 * R),
                        (lengths[1] + lengths[2]) / (2 * R),
                    ),
                    (1.4, 1.7, 1.2),
                    strict=True,
                )
            ]
        bends = [b0 + (b - b0) * c for b0, b in zip(_OPEN_BENDS, goal, strict=True)]
        # Turning about +x bends the finger from +z toward -y: round the rod; the spread turns it about +y.
        spread = so3.exp(np.array([0.0, _OPEN_SPREAD[k] * (1.0 - c), 0.0]))
        joints[5 + 4 * k : 9 + 4 * k] = _chain(
            np.array([offset, R, z0]), spread @ z, spread @ x, lengths, bends
        )
    # A hooked hand's palm leans out of the loop: the wrist sits beside the bar, not inside the loop.
    joints[0] = [shift, radius_m if hook else palm_y + 0.004, z0 - _PALM_LENGTH_M]
    # The thumb leaves the palm near the wrist on the index side. Power: it closes round the far side of the
    # rod (-z), its tip meeting the index finger. Hook: its tip rests on top of the handle, above the loop.
    # Open, it stands off beside the palm.
    r_t = _THUMB_RADIUS_M
    cmc = np.array([0.024 + shift, palm_y - 0.010, z0 - _PALM_LENGTH_M + 0.020])
    tip_open = np.array([0.075 + shift, palm_y + 0.010, z0 - 0.030])
    if style == "pinch":
        tip_closed = np.array([span_m / 2 - 0.002, radius_m + r_t + 0.004, -(radius_m + r_t)])
    elif hook:
        tip_closed = np.array([span_m / 2 + 2 * radius_m + r_t, -0.002, 0.0])
    else:
        tip_closed = np.array([0.040, -0.35 * (radius_m + r_t), -(radius_m + r_t)])
    tip = tip_open + c * (tip_closed - tip_open)
    bulge = np.array([0.018, 0.012, 0.0])
    for j, s_ in enumerate((0.40, 0.72), start=2):
        joints[j] = cmc + s_ * (tip - cmc) + np.sin(np.pi * s_) * bulge
    joints[1], joints[4] = cmc, tip
    return joints


def pose_hand(
    T_world_from_grip: np.ndarray,
    radius_m: float,
    closure: float,
    shoulder_world: np.ndarray,
    *,
    right: bool = True,
    style: str = "power",
    span_m: float = 0.0,
    skin_rgb: tuple[int, int, int] = skin.SKIN_RGB,
) -> HandPose:
    """Pose a hand at ``T_world_from_grip`` (4, 4) around a rod of ``radius_m`` with ``closure`` in [0, 1]
    in the grip ``style`` (GRIP_STYLES; a hook's loop is ``span_m`` long: :func:`hand_joints`); the forearm
    runs from the wrist to an elbow 26 cm back (a pinch's wrist bends it down to at most 30 degrees above
    level, toward the shoulder), the upper arm (sleeve) on to ``shoulder_world`` (3,). The
    skin has the colour ``skin_rgb`` (e.g. :func:`mftool.sim.skin.skin_tone`), lighter on the palmar side."""
    joints_g = hand_joints(radius_m, closure, style, span_m)
    mirror = np.array([1.0 if right else -1.0, 1.0, 1.0])
    joints = se3.apply(T_world_from_grip, joints_g * mirror)
    back = se3.rotate(T_world_from_grip, np.array([0.0, 0.25, -1.0]))
    back /= np.linalg.norm(back)
    if style == "pinch":
        # A pinched mug is tipped by the wrist: as the hand turns the forearm up, the wrist bends it back
        # toward the shoulder, 30 degrees above level, rather than raise the elbow overhead.
        toward = np.asarray(shoulder_world, dtype=float)[:2] - joints[0, :2]
        toward /= max(float(np.linalg.norm(toward)), 1e-9)
        level = np.array([*(np.cos(_PINCH_FOREARM_RAD) * toward), np.sin(_PINCH_FOREARM_RAD)])
        t = float(np.clip((back[2] - np.sin(_PINCH_FOREARM_RAD)) / 0.5, 0.0, 1.0))
        back = (1 - t) * back + t * level
        back /= np.linalg.norm(back)
    elbow = joints[0] + _FOREARM_M * back
    # The skin is built for a right hand in the grip frame, then mirrored (faces rewound) and placed.
    elbow_g = se3.apply(se3.inverse(T_world_from_grip), elbow) * mirror
    (v, f), face_rgb = skin.hand_mesh(
        joints_g, elbow_g, skin_rgb, tuple(r for _, _, r in _FINGERS), _THUMB_RADIUS_M
    )
    skin_mesh = (se3.apply(T_world_from_grip, v * mirror), f if right else f[:, ::-1])
    sleeve = skin.capsule(elbow, np.asarray(shoulder_world, dtype=float), 0.042)
    return HandPose(
        joints, elbow, skin.merge([(skin_mesh, face_rgb), (sleeve, skin.SLEEVE_RGB)], [skin.SKIN_IR, None])
    )
