"""A human hand and arm wrapped around a handle: 21 MANO joints and a skin mesh posed round them.

The hand is posed in a *grip frame* G: origin on the axis of the gripped rod (the tool's handle near p_grasp),
+x along the rod toward the tool's functional end, +y from the rod toward the palm, +z = x cross y, the way
the fingers leave the palm before they curl round the rod. The forearm leaves the wrist along -z. A right
hand keeps the index finger toward +x; a left hand is the mirror image (x -> -x).

Grip styles, chosen from the handle's shape (:func:`tool_grip`): "power", the fist round a straight handle
(knife, hammer, brush); "hook2" / "hook1", a mug's or teapot's loop handle as people hold it: two (or, in a
small loop, one) fingers hooked through the loop round the bar, the others curled under the loop, the thumb
on top of the handle; here +y points from the bar into the loop (toward the body), so the fingers pass
through the loop and the palm stays outside the body.

Joints follow MANO order: wrist, thumb 1-4 (CMC, MCP, IP, tip), then index, middle, ring and pinky 1-4
(MCP, PIP, DIP, tip). Sizes are those of an adult hand (palm 9.5 cm long, middle finger 10 cm).

The skin (:func:`pose_hand`) is rebuilt every frame from the joints, about 2,900 triangles in closed pieces: a
palm slab with a rounded outline, fingers of elliptic section that taper to a rounded tip with knuckles, nails
and darker creases and sides, a thumb whose base swells into the thenar bulge, a forearm that widens from the
wrist; a sleeve on the upper arm. Its tone is one of a realistic range (:func:`skin_tone`), palms lighter.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from mftool.geometry import se3, so3
from mftool.sim import shapes
from mftool.sim.assets import ObjectModel, RenderMesh
from mftool.sim.motions import container

JOINT_NAMES = (
    "wrist",
    *(f"{finger}{i}" for finger in ("thumb", "index", "middle", "ring", "pinky") for i in range(1, 5)),
)
SKIN_RGB = (222, 172, 140)
SLEEVE_RGB = (52, 62, 92)
#: Skin colours (sRGB, as a camera sees them indoors) from light to dark, about Fitzpatrick types I to VI.
SKIN_TONES_RGB = (
    (240, 204, 182),
    (226, 180, 150),
    (203, 152, 116),
    (172, 120, 86),
    (130, 88, 62),
    (92, 62, 46),
)
_SKIN_SALT = 0x5C1A  # keeps the skin draw apart from the demo's other seeded streams
_PALM_RGB = (236, 186, 170)  # what the palmar skin tends toward, lighter and pinker
_NAIL_RGB = (238, 212, 206)
#: Skin returns a time-of-flight camera's near infrared well whatever its visible tone.
_SKIN_IR = 0.6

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
_BONE_TEMPLATE_M = 0.008
_LIMB_TEMPLATE_M = 0.014
# The skin mesh: radii along a digit at its joints and mid-segments (x the digit's radius), base to tip.
_FINGER_PROFILE = np.array([1.12, 1.11, 1.10, 0.96, 1.03, 0.91, 0.95, 0.90, 0.88])
_THUMB_PROFILE = np.array([1.55, 1.50, 1.40, 1.20, 1.12, 1.02, 1.04, 0.98, 0.95])
_KNUCKLE = 0.5  # how much a finger's MCP knuckle raises its back (share of its half thickness)
_FINGER_GAP_SHADE = 0.3  # how much darker a finger's side is where it touches its neighbour
_DIGIT_SIDES = 12
_PALM_SIDES = 28
_PALM_RINGS = 7  # per side, the rim included
_PALM_SQUARE = 0.35  # exponent of the palm outline's superellipse (1 an ellipse, toward 0 a rectangle)
_PALM_ROUND = 0.6  # the same across the palm's thickness
_WRIST_HALF_WIDTH_M = 0.029
_FOREARM_SIDES = 16
# Forearm semi-axes (lateral, dorsal) from inside the palm over the wrist to the elbow (m).
_FOREARM_HALF_WIDTHS_M = np.array(
    [[0.022, 0.009], [0.027, 0.016], [0.030, 0.020], [0.035, 0.027], [0.037, 0.030], [0.035, 0.030]]
)


GRIP_STYLES = ("power", "hook1", "hook2")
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
    toward p_func. A loop handle (a bar beside a container) is hooked: +y from the bar toward the container,
    "hook2" when its clear length fits two fingers, else "hook1"; any other handle gets the power grip with
    the palm on the side of the handle where p_grasp lies."""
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
    style = "power"
    if span > 0:
        d = -d  # toward the container: the fingers go through the loop
        style = "hook2" if span >= 2 * _HOOK_FINGER_M else "hook1"
    return Grip(se3.make(np.stack([a, d, np.cross(a, d)], axis=-1), c), radius, style, span)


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
    loop's bottom, clear of the bar's stub (``radius_m`` thick), a knuckle apart (19 mm)."""
    n_in = 2 if style == "hook2" else 1
    pitch = 0.019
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
    handle."""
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
    if hook:
        tip_closed = np.array([span_m / 2 + 2 * radius_m + r_t, -0.002, 0.0])
    else:
        tip_closed = np.array([0.040, -0.35 * (radius_m + r_t), -(radius_m + r_t)])
    tip = tip_open + c * (tip_closed - tip_open)
    bulge = np.array([0.018, 0.012, 0.0])
    for j, s_ in enumerate((0.40, 0.72), start=2):
        joints[j] = cmc + s_ * (tip - cmc) + np.sin(np.pi * s_) * bulge
    joints[1], joints[4] = cmc, tip
    return joints


@lru_cache(maxsize=2)
def _template_capsule(radius: float) -> shapes.Mesh:
    """A capsule of ``radius`` with a straight section of half length 1 m, to be stretched and scaled."""
    return shapes.capsule_mesh(radius, 1.0)


def _capsule(a: np.ndarray, b: np.ndarray, radius: float) -> shapes.Mesh:
    """A capsule of ``radius`` whose straight section runs from ``a`` (3,) to ``b`` (3,).

    Low-poly on purpose: bones use a 16-sided template, arms and torso a 24-sided one, scaled to ``radius``
    (the tessellation of a capsule of their own radius would cost the ray caster several times more)."""
    r0 = _BONE_TEMPLATE_M if radius < 0.012 else _LIMB_TEMPLATE_M
    v, f = _template_capsule(r0)
    half = max(np.linalg.norm(b - a) / 2, 1e-4)
    scale = radius / r0
    v = v * [scale, scale, 1.0]
    v[:, 2] = np.sign(v[:, 2]) * (half + (np.abs(v[:, 2]) - 1.0) * scale)
    R = so3.from_two_vectors(np.array([0.0, 0.0, 1.0]), b - a) if np.linalg.norm(b - a) > 1e-9 else np.eye(3)
    return v @ R.T + (a + b) / 2, f


def _box(T: np.ndarray, half: tuple[float, float, float]) -> shapes.Mesh:
    v, f = shapes.box_mesh(*half)
    return se3.apply(T, v), f


def _merge(
    pieces: list[tuple[shapes.Mesh, tuple[int, int, int] | np.ndarray]],
    face_ir: list[float | None] | None = None,
) -> RenderMesh:
    """One render mesh of ``pieces``: each a mesh and either one colour or per-face colours (F, 3); with
    ``face_ir`` (one value per piece, None for the colour's grey) the mesh carries per-face infrared
    returns."""
    verts, faces, rgb, ir, offset = [], [], [], [], 0
    for k, ((v, f), colour) in enumerate(pieces):
        verts.append(v)
        faces.append(f + offset)
        c = np.asarray(colour, dtype=np.uint8)
        rgb.append(c if c.ndim == 2 else np.tile(c, (len(f), 1)))
        if face_ir is not None:
            grey = rgb[-1].astype(np.float32).mean(axis=1) / 255
            ir.append(grey if face_ir[k] is None else np.full(len(f), face_ir[k], dtype=np.float32))
        offset += len(v)
    faces_all = np.concatenate(faces).astype(np.int32)
    return RenderMesh(
        np.concatenate(verts),
        faces_all,
        np.concatenate(rgb),
        np.zeros(len(faces_all), dtype=np.int32),
        np.concatenate(ir).astype(np.float32) if face_ir is not None else None,
    )


def skin_tone(seed: int) -> tuple[int, int, int]:
    """A skin colour (sRGB) for demo ``seed``: a point drawn uniformly along :data:`SKIN_TONES_RGB` (light to
    dark), with a little per-channel jitter; deterministic in ``seed``."""
    rng = np.random.default_rng([seed, _SKIN_SALT])
    tones = np.array(SKIN_TONES_RGB, dtype=float)
    t = rng.uniform(0, len(tones) - 1)
    k = min(int(t), len(tones) - 2)
    rgb = tones[k] + (t - k) * (tones[k + 1] - tones[k]) + rng.normal(0, 4.0, 3)
    return tuple(int(c) for c in np.clip(np.round(rgb), 0, 255))


def _closed_grid(rings: np.ndarray, first: np.ndarray, last: np.ndarray) -> shapes.Mesh:
    """A closed surface from ``rings`` (N, S, 3): quads between consecutive rings, fans to the apex points
    ``first`` (3,) and ``last`` (3,). Vertices: the rings in order, then the two apexes; outward normals when
    the rings run counter-clockwise seen from ``last``."""
    n, s = rings.shape[:2]
    return np.concatenate([rings.reshape(-1, 3), first[None], last[None]]), _grid_faces(n, s)


@lru_cache(maxsize=16)
def _grid_faces(n: int, s: int) -> np.ndarray:
    """The faces (F, 3) of :func:`_closed_grid` for ``n`` rings of ``s`` vertices (shared: do not modify)."""
    i = np.arange(s)
    j = (i + 1) % s
    base = (np.arange(n - 1) * s)[:, None]
    a0, a1, b0, b1 = base + i, base + j, base + s + i, base + s + j
    quads = np.concatenate([np.stack([a0, a1, b1], -1), np.stack([a0, b1, b0], -1)], axis=0).reshape(-1, 3)
    p, q = n * s, n * s + 1
    fans = np.concatenate(
        [np.stack([np.full(s, p), j, i], -1), np.stack([np.full(s, q), (n - 1) * s + i, (n - 1) * s + j], -1)]
    )
    faces = np.concatenate([quads, fans]).astype(np.int32)
    faces.flags.writeable = False
    return faces


def _tube_frames(centre: np.ndarray, side: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per point of a centre line (N, 3): the unit lateral axis (``side`` (3,) made normal to the line) and
    the dorsal axis (tangent x lateral), each (N, 3)."""
    tangent = np.gradient(centre, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    lateral = side - tangent * (tangent @ side)[:, None]
    lateral /= np.linalg.norm(lateral, axis=1, keepdims=True)
    return lateral, np.cross(tangent, lateral)


def _tube(
    centre: np.ndarray, half_widths: np.ndarray, side: np.ndarray, sides: int
) -> tuple[shapes.Mesh, np.ndarray]:
    """A closed tube of elliptic section round ``centre`` (N, 3): semi-axes ``half_widths`` (N, 2) along the
    lateral axis (``side`` (3,) made normal to the line) and the dorsal one, ``sides`` vertices a ring, capped
    by the end points. Returns the mesh and each vertex's (lateral, dorsal) shares (V, 2) in [-1, 1] (cosine
    and sine of its angle round the line: dorsal 1 on the back, lateral 1 toward ``side``)."""
    lateral, dorsal = _tube_frames(centre, side)
    theta = 2 * np.pi * np.arange(sides) / sides
    c, s = np.cos(theta), np.sin(theta)
    rings = (
        centre[:, None]
        + half_widths[:, None, 0:1] * c[None, :, None] * lateral[:, None]
        + half_widths[:, None, 1:2] * s[None, :, None] * dorsal[:, None]
    )
    mesh = _closed_grid(rings, centre[0], centre[-1])
    return mesh, np.vstack([np.tile(np.stack([c, s], axis=1), (len(centre), 1)), np.zeros((2, 2))])


def _polyline(points: np.ndarray, counts: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Points (sum(counts) + 1, 3) along the polyline ``points`` (len(counts) + 1, 3), ``counts[k]`` steps on
    segment k, its inner corners rounded; and each point's position in segments (0 .. len(counts))."""
    u = np.concatenate([k + np.arange(n) / n for k, n in enumerate(counts)] + [[len(counts)]])
    k = np.minimum(u.astype(int), len(counts) - 1)
    out = points[k] + (u - k)[:, None] * (points[k + 1] - points[k])
    corners = np.flatnonzero((u == np.round(u)) & (u > 0) & (u < len(counts)))
    out[corners] = 0.5 * out[corners] + 0.25 * (out[corners - 1] + out[corners + 1])
    return out, u


def _digit(
    chain: np.ndarray,
    radius_m: float,
    profile: np.ndarray,
    counts: tuple[int, ...],
    side: np.ndarray,
    knuckle: float = 0.0,
) -> tuple[shapes.Mesh, np.ndarray, np.ndarray]:
    """A finger or thumb round its joint ``chain`` (J, 3) (base .. tip): radii ``radius_m`` x ``profile``
    (2 (J - 1) + 1,) at the joints and mid-segments, a rounded tip ending at the last joint, the back raised
    by the share ``knuckle`` over the second joint (a finger's MCP knuckle). Returns the mesh, each vertex's
    (lateral, dorsal) shares (V, 2) and its position in segments (V,): J - 1 where the tip's cap begins, J at
    the tip."""
    r_tip = radius_m * profile[-1]
    d_end = chain[-1] - chain[-2]
    d_end /= np.linalg.norm(d_end)
    centre, u = _polyline(np.vstack([chain[:-1], chain[-1] - r_tip * d_end]), counts)
    r = np.interp(u, np.arange(len(profile)) / 2, profile) * radius_m
    # Spherical cap: rings at 35, 60 and 80 degrees, then the apex on the tip joint.
    phi = np.deg2rad([35.0, 60.0, 80.0])
    cap = chain[-1] - r_tip * d_end + r_tip * np.sin(phi)[:, None] * d_end
    centre = np.vstack([centre, cap, chain[-1]])
    r = np.concatenate([r, r_tip * np.cos(phi), [0.0]])
    u = np.concatenate([u, len(chain) - 1 + np.array([0.25, 0.5, 0.75, 1.0])])
    flat = np.where(u > len(chain) - 2.2, 0.84, 0.92)  # the distal phalanx is flatter
    flat = flat * (1 + knuckle * np.exp(-(((u - 1) / 0.3) ** 2)))  # the knuckle at the second joint
    mesh, shares = _tube(centre[:-1], np.stack([r * 1.2, r * flat], axis=1)[:-1], side, _DIGIT_SIDES)
    v, f = mesh
    v[-1] = chain[-1]  # the last cap's apex is the tip joint itself
    return (v, f), shares, np.concatenate([np.repeat(u[:-1], _DIGIT_SIDES), [u[0], u[-1]]])


def _signed_power(x: np.ndarray, e: float) -> np.ndarray:
    """sign(x) |x|^e, elementwise (a superellipse's coordinate)."""
    return np.sign(x) * np.abs(x) ** e


def _palm(knuckles: np.ndarray, radii: np.ndarray, wrist: np.ndarray) -> tuple[shapes.Mesh, np.ndarray]:
    """The palm: a rounded slab (a superellipsoid bent to the knuckle line) from the wrist to the knuckles
    (4, 3) (index .. pinky, finger radii (4,)) of a right hand, thicker on the palmar side.
    Returns the mesh and each vertex's dorsal share (V,) in [-1, 1]."""
    lateral = knuckles[0] - knuckles[3]
    lateral /= np.linalg.norm(lateral)
    along = knuckles.mean(axis=0) - wrist
    along -= lateral * (lateral @ along)
    along /= np.linalg.norm(along)
    normal = np.cross(along, lateral)  # the back of a right hand
    # The knuckle edge through the MCPs (forward by part of a finger radius), out to the palm's sides.
    edge = np.vstack([knuckles[3] - radii[3] * lateral, knuckles[::-1], knuckles[0] + radii[0] * lateral])
    edge = edge + 0.4 * np.concatenate([radii[3:], radii[::-1], radii[:1]])[:, None] * along
    x = (edge - wrist) @ lateral
    knots = 2 * (x - x[0]) / (x[-1] - x[0]) - 1
    theta = 2 * np.pi * np.arange(_PALM_SIDES) / _PALM_SIDES
    # Rings evenly spaced in size on each side, so the poles' fans stay small; scale^(2/e) + h^(2/e) = 1.
    size = np.linspace(0.12, 1.0, _PALM_RINGS)
    lift = (1 - size ** (2 / _PALM_ROUND)) ** (_PALM_ROUND / 2)
    scale = np.concatenate([size, size[-2::-1]])[:, None]
    h_ring = np.concatenate([-lift, lift[-2::-1]])
    s = _signed_power(np.cos(theta), _PALM_SQUARE)[None] * scale  # (R, S) lateral, -1 pinky .. 1 index
    t = (_signed_power(np.sin(theta), _PALM_SQUARE)[None] * scale + 1) / 2  # 0 wrist .. 1 knuckles
    h = np.broadcast_to(h_ring[:, None], s.shape)  # -1 palmar .. 1 back

    def point(s: np.ndarray, t: np.ndarray, h: np.ndarray) -> np.ndarray:
        k = np.stack([np.interp(s, knots, edge[:, i]) for i in range(3)], axis=-1)
        b = wrist - 0.01 * along + (s * _WRIST_HALF_WIDTH_M)[..., None] * lateral
        half = np.where(h > 0, 0.0095 + 0.0045 * (1 - t) ** 2, 0.0105 + 0.0030 * (1 - t))
        return b + t[..., None] * (k - b) + (h * half)[..., None] * normal

    rings = point(s, t, h)
    mid = np.full(2, 0.0)
    poles = point(mid, mid + 0.5, np.array([-1.0, 1.0]))
    mesh = _closed_grid(rings, poles[0], poles[1])
    return mesh, np.concatenate([h.reshape(-1), [-1.0, 1.0]])


def _outward(mesh: shapes.Mesh) -> shapes.Mesh:
    """``mesh`` with its faces wound so that its signed volume is positive (normals outward)."""
    v, f = mesh
    p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return (v, f) if np.einsum("ij,ij->", p0, np.cross(p1, p2)) >= 0 else (v, f[:, ::-1])


def _skin_faces(faces: np.ndarray, vertex_rgb: np.ndarray) -> np.ndarray:
    """Per-face colours (F, 3) uint8: the mean of the face's vertex colours (V, 3), with a fixed pattern of
    +-3 % brightness so neighbouring faces of the skin differ as real skin does under one light."""
    rgb = vertex_rgb[faces].mean(axis=1) * _jitter(len(faces))
    return np.clip(np.round(rgb), 0, 255).astype(np.uint8)


@lru_cache(maxsize=16)
def _jitter(n: int) -> np.ndarray:
    """A fixed pseudo-random brightness factor (n, 1) in [0.97, 1.03] per face."""
    k = np.arange(n)
    return (1 + 0.03 * np.sin(k * 12.9898) * np.cos(k * 4.1414))[:, None]


def _skin_vertices(skin: np.ndarray, dorsal: np.ndarray, nail: np.ndarray, shade: np.ndarray) -> np.ndarray:
    """Vertex colours (V, 3): ``skin`` (3,) on the back, lighter and pinker toward the palmar side (dorsal
    share (V,) below 0), a pale nail where ``nail`` (V,) bool, darker by ``shade`` (V,) in [0, 1] (joint
    creases, the sides of fingers that touch their neighbours: the light they would not get)."""
    darkness = 1 - float(skin.mean()) / 255
    palm = skin + (0.15 + 0.4 * darkness) * (np.array(_PALM_RGB) - skin)
    w = np.clip(-dorsal, 0, 1)[:, None] ** 0.7
    rgb = skin + w * (palm - skin)
    rgb = np.where(nail[:, None], skin + 0.55 * (np.array(_NAIL_RGB) - skin), rgb)
    return rgb * (1 - shade)[:, None]


def _hand_mesh(
    joints: np.ndarray, elbow: np.ndarray, skin_rgb: tuple[int, int, int]
) -> tuple[shapes.Mesh, np.ndarray]:
    """The skin of a right hand and forearm round its joints (21, 3) and ``elbow`` (3,): a palm, five
    tapering digits with knuckles and nails, the thumb's base swelling into the thenar bulge, the forearm
    widening from the wrist. Returns one mesh (closed pieces, outward normals) and face colours (F, 3)."""
    skin = np.array(skin_rgb, dtype=float)
    wrist, knuckles = joints[0], joints[[5, 9, 13, 17]]
    radii = np.array([r for _, _, r in _FINGERS])
    lateral = knuckles[0] - knuckles[3]
    lateral /= np.linalg.norm(lateral)
    along = knuckles.mean(axis=0) - wrist
    along /= np.linalg.norm(along)
    pieces = []  # (mesh, dorsal share (V,), nail (V,) bool, shade (V,))
    mesh, dorsal = _palm(knuckles, radii, wrist)
    pieces.append((mesh, dorsal, np.zeros(len(dorsal), bool), np.zeros(len(dorsal))))
    thumb_dir = joints[4] - joints[1]
    palm_normal = np.cross(along, lateral)
    for k in range(5):
        if k == 0:
            chain = np.vstack([wrist + 0.45 * (joints[1] - wrist), joints[1:5]])
            side = np.cross(thumb_dir, palm_normal)
            # The thumb's back (its nail) faces away from the index knuckle.
            side *= np.sign(np.cross(joints[3] - joints[1], side) @ (joints[2] - knuckles[0])) or 1.0
            mesh, shares, u = _digit(chain, _THUMB_RADIUS_M, _THUMB_PROFILE, (1, 3, 3, 2), side)
        else:
            mcp = joints[1 + 4 * k]
            chain = np.vstack([mcp - 0.012 * along, joints[1 + 4 * k : 5 + 4 * k]])
            mesh, shares, u = _digit(chain, radii[k - 1], _FINGER_PROFILE, (1, 4, 3, 2), lateral, _KNUCKLE)
        lat, dorsal = shares.T
        nail = (u >= 3.5) & (u <= 4.3) & (dorsal > 0.45)
        shade = np.where((u > 1.5) & (u < 3.5), 0.08 * np.exp(-(((u - np.round(u)) / 0.15) ** 2)), 0.0)
        # A finger's sides facing a neighbour (the index finger's toward the middle one, and so on).
        facing = {0: 0.0, 1: np.clip(-lat, 0, 1), 4: np.clip(lat, 0, 1)}.get(k, np.abs(lat))
        shade = shade + _FINGER_GAP_SHADE * facing**4 * (u < 4.1)
        pieces.append((mesh, dorsal, nail, shade))
    centre = np.vstack(
        [wrist + 0.035 * along, wrist, *(wrist + f * (elbow - wrist) for f in (0.15, 0.4, 0.7, 1.0))]
    )
    mesh, shares = _tube(centre, _FOREARM_HALF_WIDTHS_M, -lateral, _FOREARM_SIDES)
    dorsal = shares[:, 1]
    pieces.append((mesh, 0.3 * dorsal, np.zeros(len(dorsal), bool), np.zeros(len(dorsal))))
    verts, faces, rgb, offset = [], [], [], 0
    for (v, f), dorsal, nail, shade in pieces:
        v, f = _outward((v, f))
        verts.append(v)
        faces.append(f + offset)
        rgb.append(_skin_faces(f, _skin_vertices(skin, dorsal, nail, shade)))
        offset += len(v)
    return (np.concatenate(verts), np.concatenate(faces).astype(np.int32)), np.concatenate(rgb)


def pose_hand(
    T_world_from_grip: np.ndarray,
    radius_m: float,
    closure: float,
    shoulder_world: np.ndarray,
    *,
    right: bool = True,
    style: str = "power",
    span_m: float = 0.0,
    skin_rgb: tuple[int, int, int] = SKIN_RGB,
) -> HandPose:
    """Pose a hand at ``T_world_from_grip`` (4, 4) around a rod of ``radius_m`` with ``closure`` in [0, 1]
    in the grip ``style`` (GRIP_STYLES; a hook's loop is ``span_m`` long: :func:`hand_joints`); the forearm
    runs from the wrist to an elbow 26 cm back, the upper arm (sleeve) on to ``shoulder_world`` (3,). The
    skin has the colour ``skin_rgb`` (e.g. :func:`skin_tone`), lighter on the palmar side."""
    joints_g = hand_joints(radius_m, closure, style, span_m)
    mirror = np.array([1.0 if right else -1.0, 1.0, 1.0])
    joints = se3.apply(T_world_from_grip, joints_g * mirror)
    back = se3.rotate(T_world_from_grip, np.array([0.0, 0.25, -1.0]))
    elbow = joints[0] + _FOREARM_M * back / np.linalg.norm(back)
    # The skin is built for a right hand in the grip frame, then mirrored (faces rewound) and placed.
    elbow_g = se3.apply(se3.inverse(T_world_from_grip), elbow) * mirror
    (v, f), face_rgb = _hand_mesh(joints_g, elbow_g, skin_rgb)
    skin_mesh = (se3.apply(T_world_from_grip, v * mirror), f if right else f[:, ::-1])
    sleeve = _capsule(elbow, np.asarray(shoulder_world, dtype=float), 0.042)
    return HandPose(joints, elbow, _merge([(skin_mesh, face_rgb), (sleeve, SLEEVE_RGB)], [_SKIN_IR, None]))


def torso_mesh(T_world_from_torso: np.ndarray) -> RenderMesh:
    """A seated demonstrator's torso (shirt) and neck, origin at the middle of the hips, +y toward the
    table, +z up."""
    pieces = [
        (_box(T_world_from_torso @ se3.make(np.eye(3), [0.0, 0.0, 0.30]), (0.19, 0.11, 0.30)), SLEEVE_RGB),
        (
            _capsule(*se3.apply(T_world_from_torso, np.array([[-0.19, 0, 0.56], [0.19, 0, 0.56]])), 0.05),
            SLEEVE_RGB,
        ),
        (_capsule(*se3.apply(T_world_from_torso, np.array([[0, 0, 0.6], [0, 0, 0.7]])), 0.055), SKIN_RGB),
    ]
    return _merge(pieces)
