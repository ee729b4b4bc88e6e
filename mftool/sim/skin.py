"""The skin of a posed hand and forearm (:func:`hand_mesh`), the sleeve and torso, and the skin tones.

The skin is rebuilt every frame from the 21 joints of :mod:`mftool.sim.hand`, about 2,900 triangles in
closed pieces: a palm slab with a rounded outline, fingers of elliptic section that taper to a rounded tip
with knuckles, nails and darker creases and sides, a thumb whose base swells into the thenar bulge, a forearm
that widens from the wrist; a sleeve on the upper arm (:func:`capsule`). Its tone is one of a realistic range
(:func:`skin_tone`), palms lighter.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from mftool.geometry import se3, so3
from mftool.sim import shapes
from mftool.sim.assets import RenderMesh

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
SKIN_IR = 0.6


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


@lru_cache(maxsize=2)
def _template_capsule(radius: float) -> shapes.Mesh:
    """A capsule of ``radius`` with a straight section of half length 1 m, to be stretched and scaled."""
    return shapes.capsule_mesh(radius, 1.0)


def capsule(a: np.ndarray, b: np.ndarray, radius: float) -> shapes.Mesh:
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


def box(T: np.ndarray, half: tuple[float, float, float]) -> shapes.Mesh:
    v, f = shapes.box_mesh(*half)
    return se3.apply(T, v), f


def merge(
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


def hand_mesh(
    joints: np.ndarray,
    elbow: np.ndarray,
    skin_rgb: tuple[int, int, int],
    finger_radii_m: tuple[float, ...],
    thumb_radius_m: float,
) -> tuple[shapes.Mesh, np.ndarray]:
    """The skin of a right hand and forearm round its joints (21, 3) and ``elbow`` (3,): a palm, five
    tapering digits with knuckles and nails, the thumb's base swelling into the thenar bulge, the forearm
    widening from the wrist; fingers (index .. pinky) of ``finger_radii_m`` (4,), the thumb of
    ``thumb_radius_m``. Returns one mesh (closed pieces, outward normals) and face colours (F, 3)."""
    skin = np.array(skin_rgb, dtype=float)
    wrist, knuckles = joints[0], joints[[5, 9, 13, 17]]
    radii = np.asarray(finger_radii_m, dtype=float)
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
            mesh, shares, u = _digit(chain, thumb_radius_m, _THUMB_PROFILE, (1, 3, 3, 2), side)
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


def torso_mesh(T_world_from_torso: np.ndarray) -> RenderMesh:
    """A seated demonstrator's torso (shirt) and neck, origin at the middle of the hips, +y toward the
    table, +z up."""
    pieces = [
        (box(T_world_from_torso @ se3.make(np.eye(3), [0.0, 0.0, 0.30]), (0.19, 0.11, 0.30)), SLEEVE_RGB),
        (
            capsule(*se3.apply(T_world_from_torso, np.array([[-0.19, 0, 0.56], [0.19, 0, 0.56]])), 0.05),
            SLEEVE_RGB,
        ),
        (capsule(*se3.apply(T_world_from_torso, np.array([[0, 0, 0.6], [0, 0, 0.7]])), 0.055), SKIN_RGB),
    ]
    return merge(pieces)
