"""Surface materials: what a part looks like in colour, in a time-of-flight camera's infrared, and in a highlight.

A :class:`Material` names a procedural pattern, an infrared return and a Blinn-Phong highlight. A part's
material and its shape seed make a :class:`Surface`: a colour tile (hue and print drawn by the seed) and how
the part's own frame maps onto it (around the axis for round parts, onto the two long axes of a box), which
the renderer samples per pixel at the hit point (:meth:`Surface.albedo`). Everything is seeded: the same
material, colour, seed and part give the same tile.
"""

from __future__ import annotations

import colorsys
import zlib
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from mftool.errors import ConfigError

ROUND_SHAPES = ("cylinder", "capsule", "sphere", "tube", "ring")
#: Texels per metre of a box- or mesh-mapped tile (0.5 mm), and the sides of the tiles.
PLANAR_PX_PER_M = 2000.0
TILE_PX = 512
#: Confetti shapes scattered over a printed wrap (60 cut MediaPipe's rate on seed 0's pour hand from 87 to
#: 76 %, 30 to 82 %, for 10 % fewer tracker corners).
CONFETTI = 30
PATTERNS = ("glaze", "print", "paint", "wood", "brushed", "speckle", "bristle", "sponge", "label", "cloth")


@dataclass(frozen=True)
class Material:
    """``pattern`` one of ``PATTERNS``; ``ir`` the infrared return in [0, 1] (a time-of-flight camera sees
    many black plastics well, and brushed metal poorly); ``ir_from_albedo`` how much of the return follows
    the visible grey instead (dyed cloth, paint); ``specular`` the highlight's strength and ``shininess``
    its Blinn-Phong exponent; ``contrast`` the pattern's amplitude; ``hue_jitter_deg`` how far the shape
    seed turns the colour's hue."""

    name: str
    pattern: str
    ir: float
    specular: float = 0.0
    shininess: float = 20.0
    contrast: float = 0.1
    hue_jitter_deg: float = 20.0
    ir_from_albedo: float = 0.0


MATERIALS = {
    m.name: m
    for m in (
        Material("ceramic_glaze", "glaze", ir=0.8, specular=0.35, shininess=60.0, contrast=0.06),
        Material("printed_ceramic", "print", ir=0.8, specular=0.3, shininess=60.0, contrast=1.0),
        Material("painted_wood", "paint", ir=0.55, specular=0.12, shininess=25.0, ir_from_albedo=0.4),
        Material("raw_wood", "wood", ir=0.75, specular=0.03, contrast=0.14, hue_jitter_deg=8.0),
        Material(
            "brushed_steel", "brushed", ir=0.2, specular=0.7, shininess=30.0, contrast=0.1, hue_jitter_deg=0
        ),
        Material(
            "black_plastic", "speckle", ir=0.5, specular=0.25, shininess=40.0, contrast=0.25, hue_jitter_deg=0
        ),
        Material(
            "plastic", "speckle", ir=0.75, specular=0.3, shininess=50.0, contrast=0.05, hue_jitter_deg=35.0
        ),
        Material(
            "printed_plastic",
            "label",
            ir=0.7,
            specular=0.3,
            shininess=50.0,
            contrast=1.0,
            hue_jitter_deg=35.0,
        ),
        Material("rubber", "speckle", ir=0.25, specular=0.05, contrast=0.15, hue_jitter_deg=10.0),
        Material("bristles", "bristle", ir=0.6, specular=0.05, contrast=0.3, hue_jitter_deg=10.0),
        Material("sponge", "sponge", ir=0.75, contrast=0.35, hue_jitter_deg=25.0),
        Material("stone", "speckle", ir=0.6, specular=0.02, contrast=0.35, hue_jitter_deg=6.0),
        Material("cardboard", "label", ir=0.7, specular=0.02, contrast=1.0, hue_jitter_deg=5.0),
        Material("cloth", "cloth", ir=0.6, contrast=0.2, hue_jitter_deg=40.0, ir_from_albedo=0.7),
    )
}
#: A part without a ``material:`` in its spec.
DEFAULT_MATERIAL = "plastic"


def get(name: str, where: str = "") -> Material:
    """The material called ``name``; a miss lists the known ones."""
    if name not in MATERIALS:
        raise ConfigError(f"{where}: unknown material {name!r}; use one of {', '.join(MATERIALS)}")
    return MATERIALS[name]


def seeded_rgb(rgb: tuple[float, float, float], material: Material, rng: np.random.Generator) -> np.ndarray:
    """(3,) float32 ``rgb`` with its hue turned by up to ``material.hue_jitter_deg`` and its value by
    up to 10 %, drawn from ``rng``."""
    h, s, v = colorsys.rgb_to_hsv(*rgb)
    h = (h + rng.uniform(-1, 1) * material.hue_jitter_deg / 360.0) % 1.0
    v = float(np.clip(v * rng.uniform(0.9, 1.1), 0.0, 1.0))
    return np.array(colorsys.hsv_to_rgb(h, s, v), dtype=np.float32)


def face_ir(material: Material, rgb: np.ndarray) -> float:
    """The infrared return of ``material`` with visible colour ``rgb`` (3,)."""
    w = material.ir_from_albedo
    return float(np.clip((1 - w) * material.ir + w * float(np.mean(rgb)), 0.0, 1.0))


# --- tiles ------------------------------------------------------------------------------------------------


def periodic_noise(rng: np.random.Generator, shape: tuple[int, int], cells: tuple[int, int]) -> np.ndarray:
    """(H, W) float32 smooth noise of about unit spread that wraps at both edges: ``cells`` (rows, cols)
    random values upsampled by bicubic interpolation of their 3 x 3 tiling."""
    h, w = shape
    low = rng.normal(size=cells).astype(np.float32)
    big = cv2.resize(np.tile(low, (3, 3)), (3 * w, 3 * h), interpolation=cv2.INTER_CUBIC)
    return big[h : 2 * h, w : 2 * w].copy()


_WORDS = ("MIMIC", "GOOD MORNING", "COFFEE", "No.7", "HELLO", "TEA TIME", "BEST DAD", "KITCHEN")


def _ink(rng: np.random.Generator, base: np.ndarray) -> np.ndarray:
    """An ink colour that stands out from ``base`` (3,): dark on light colours, light on dark."""
    h = rng.uniform()
    dark = base.mean() > 0.45
    s, v = (
        (rng.uniform(0.5, 0.9), rng.uniform(0.1, 0.35))
        if dark
        else (rng.uniform(0.0, 0.4), rng.uniform(0.85, 1.0))
    )
    return np.array(colorsys.hsv_to_rgb(h, s, v), dtype=np.float32)


def _canvas(base: np.ndarray, h: int, w: int) -> np.ndarray:
    """(h, w, 3) uint8 image of colour ``base`` (3,) in [0, 1]: OpenCV draws text on 8-bit images only."""
    return np.ascontiguousarray(np.broadcast_to(np.round(base * 255).astype(np.uint8), (h, w, 3)))


def _colour(rgb: np.ndarray) -> tuple[int, int, int]:
    """An OpenCV colour for ``rgb`` (3,) in [0, 1] (channels kept in the canvas' RGB order)."""
    return tuple(int(np.rint(255 * c)) for c in rgb)


def _face(img: np.ndarray, c: tuple[int, int], r: int, ink: tuple, rng: np.random.Generator) -> None:
    cv2.circle(img, c, r, ink, max(2, r // 12), cv2.LINE_AA)
    for dx in (-1, 1):
        eye = (c[0] + dx * r // 3, c[1] - r // 4)
        cv2.ellipse(img, eye, (r // 9, r // 6), 0, 0, 360, ink, -1, cv2.LINE_AA)
    mouth = int(rng.integers(20, 60))
    cv2.ellipse(
        img, (c[0], c[1] + r // 8), (r // 2, r // 3), 0, mouth, 180 - mouth, ink, max(2, r // 14), cv2.LINE_AA
    )


def _star(c: tuple[float, float], r: float) -> np.ndarray:
    """(10, 2) int32 vertices of a five-pointed star of outer radius ``r`` texels round ``c``, point up."""
    k = np.arange(10)
    rad = r * (1 - 0.55 * (k % 2))
    return np.round(
        np.stack([c[0] + rad * np.sin(k * np.pi / 5), c[1] - rad * np.cos(k * np.pi / 5)], 1)
    ).astype(np.int32)


def _confetti(img: np.ndarray, rng: np.random.Generator, inks: list[tuple], count: int) -> None:
    """Scatter ``count`` filled triangles, squares and small stars of 6-16 mm radius (on a mug's wrap) over all of
    ``img`` (H, W, 3) uint8 in the ``inks``: a wrap printed all over, whose sharp corners a feature tracker
    finds away from the motifs too (a sparse print left the bench's tracker mostly silhouette edges)."""
    h, w = img.shape[:2]
    for _ in range(count):
        c = (rng.uniform(0, w), rng.uniform(0.2 * h, 0.8 * h))
        r = rng.uniform(12, 32)
        ink = inks[int(rng.integers(len(inks)))]
        kind = int(rng.integers(3))
        if kind == 2:
            pts = _star(c, r)
        else:
            a = rng.uniform(0, 2 * np.pi) + np.arange(3 + kind) * 2 * np.pi / (3 + kind)
            pts = np.round(np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)], 1)).astype(np.int32)
        for dx in (-w, 0, w):  # wrap round the seam
            cv2.fillPoly(img, [pts + np.array([dx, 0], np.int32)], ink, cv2.LINE_AA)


def _print_tile(base: np.ndarray, rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """A printed mug wrap: confetti all over, then a cartoon face, a word and scattered stars, each in its
    third of the way round, and zigzag bands near the top and bottom, in seeded ink colours over the glaze
    ``base``."""
    img = _canvas(base, h, w)
    inks = [_colour(_ink(rng, base)) for _ in range(2)]
    _confetti(img, rng, inks, CONFETTI)
    slots = rng.permutation(3)
    third = w // 3
    for motif, slot in zip(("face", "word", "stars"), slots, strict=True):
        x0 = int(slot * third)
        cx, cy = x0 + third // 2, h // 2 + int(rng.integers(-h // 12, h // 12 + 1))
        ink = inks[int(rng.integers(2))]
        if motif == "face":
            _face(img, (cx, cy), int(min(third, h) * rng.uniform(0.28, 0.4)), ink, rng)
        elif motif == "word":
            word = str(rng.choice(_WORDS))
            scale = 0.9 * third / max(1, cv2.getTextSize(word, cv2.FONT_HERSHEY_DUPLEX, 1.0, 2)[0][0])
            size = cv2.getTextSize(word, cv2.FONT_HERSHEY_DUPLEX, scale, 2)[0]
            org = (cx - size[0] // 2, cy + size[1] // 2)
            cv2.putText(
                img, word, org, cv2.FONT_HERSHEY_DUPLEX, scale, ink, max(2, int(2 * scale)), cv2.LINE_AA
            )
        else:
            for _ in range(int(rng.integers(6, 11))):
                p = (int(x0 + rng.uniform(0.1, 0.9) * third), int(rng.uniform(0.25, 0.75) * h))
                cv2.fillPoly(img, [_star(p, int(rng.integers(5, 14)))], ink, cv2.LINE_AA)
    period = w // int(rng.choice([16, 24, 32]))
    for y in (int(0.12 * h), int(0.88 * h)):
        zig = [
            (x, y + (period // 3) * (1 if (x // period) % 2 else -1)) for x in range(0, w + period, period)
        ]
        cv2.polylines(img, [np.array(zig, np.int32)], False, inks[0], 3, cv2.LINE_AA)
    return img.astype(np.float32) / np.float32(255.0)


def _label_tile(base: np.ndarray, rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """A paper label band round the middle (lines of text, a bar code) on ``base``."""
    img = _canvas(base, h, w)
    paper = np.array(
        colorsys.hsv_to_rgb(rng.uniform(), rng.uniform(0.0, 0.3), rng.uniform(0.8, 0.95)), np.float32
    )
    top, bottom = int(0.3 * h), int(0.7 * h)
    img[top:bottom] = np.round(paper * 255)
    ink = _colour(_ink(rng, paper))
    for row in range(3):
        word = " ".join(rng.choice(_WORDS, size=3))
        y = top + (row + 1) * (bottom - top) // 4
        cv2.putText(
            img,
            word,
            (int(rng.integers(4, 40)), y),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.8 + 0.4 * (row == 0),
            ink,
            2,
            cv2.LINE_AA,
        )
    x = int(0.7 * w)
    for bar in rng.integers(1, 5, size=30):
        cv2.rectangle(img, (x, bottom - 40), (x + int(bar) - 1, bottom - 8), ink, -1)
        x += int(bar) + int(rng.integers(1, 4))
    return img.astype(np.float32) / np.float32(255.0)


def tile(material: Material, rgb: np.ndarray, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """(H, W, 3) float32 albedo tile of ``material`` in colour ``rgb`` (3,), wrapping at its edges (round
    parts go once round per tile width). Streaks (wood grain, brushed metal, bristles) run along the rows'
    axis v, i.e. down the columns: the part's axis or a box's longest side."""
    h, w = shape
    c = material.contrast
    base = np.asarray(rgb, dtype=np.float32)
    if material.pattern == "print":
        return _print_tile(base, rng, h, w)
    if material.pattern == "label":
        grain = 1 + 0.05 * periodic_noise(rng, shape, (h // 2, w // 2))
        return _label_tile(base, rng, h, w) * grain[..., None]
    if material.pattern == "glaze":
        gain = 1 + c * periodic_noise(rng, shape, (4, 8))
        spots = rng.uniform(size=shape) < 0.002
        gain[cv2.dilate(spots.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0] *= 0.6
    elif material.pattern == "paint":
        gain = 1 + 0.04 * periodic_noise(rng, shape, (64, 4)) + 0.03 * periodic_noise(rng, shape, (6, 6))
        worn = periodic_noise(rng, shape, (8, 8)) > 1.6
        gain[worn] *= 1.25
    elif material.pattern == "wood":
        warp = periodic_noise(rng, shape, (4, 6))
        u = np.arange(w, dtype=np.float32)[None, :]
        rings = np.sin(2 * np.pi * (u / w * int(rng.integers(14, 26)) + 0.8 * warp))
        gain = 1 + c * rings + 0.04 * periodic_noise(rng, shape, (h // 16, w // 2))
    elif material.pattern in ("brushed", "bristle"):
        fine = periodic_noise(
            rng, shape, (max(2, h // 64), w // 2 if material.pattern == "brushed" else w // 4)
        )
        gain = 1 + c * np.clip(fine, -2.5, 2.5) / 2
    elif material.pattern == "sponge":
        gain = 1 + 0.1 * periodic_noise(rng, shape, (h // 8, w // 8))
        pores = periodic_noise(rng, shape, (h // 6, w // 6)) > 1.0
        gain[pores] *= 1 - c
    elif material.pattern == "cloth":
        yy, xx = np.mgrid[0:h, 0:w]
        gain = (
            1
            + c * 0.5 * np.sign(np.sin(np.pi * xx / 2) * np.sin(np.pi * yy / 2))
            + 0.05 * periodic_noise(rng, shape, (6, 6))
        )
    else:  # speckle
        gain = 1 + c * np.clip(periodic_noise(rng, shape, (h // 3, w // 3)), -2.5, 2.5) / 2
        gain += 0.04 * periodic_noise(rng, shape, (4, 4))
    return np.clip(base * gain[..., None], 0.0, 1.0).astype(np.float32)


@lru_cache(maxsize=128)
def _cached_tile(
    name: str, rgb: tuple[float, ...], seed: tuple[int, ...], shape: tuple[int, int]
) -> np.ndarray:
    out = tile(MATERIALS[name], np.array(rgb, np.float32), np.random.default_rng(list(seed)), shape)
    out.flags.writeable = False
    return out


# --- surfaces ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Surface:
    """A part's material as drawn for one shape seed: ``rgb`` (3,) float32 its seeded colour, ``tile``
    (H, W, 3) its albedo tile, ``T_part_from_obj`` (4, 4), ``radius_m`` > 0 for round parts (mapped round
    their +z axis, once per tile width) or 0 for planar mapping (``PLANAR_PX_PER_M``, each face onto the two
    part axes across its normal, the longer one ``long_axis`` first)."""

    material: Material
    rgb: np.ndarray
    tile: np.ndarray
    T_part_from_obj: np.ndarray
    radius_m: float
    long_axis: int = 0

    def albedo(self, p_obj: np.ndarray, n_obj: np.ndarray) -> np.ndarray:
        """(N, 3) float32 albedo at object-frame points ``p_obj`` (N, 3) with normals ``n_obj`` (N, 3)."""
        R, t = self.T_part_from_obj[:3, :3].astype(np.float32), self.T_part_from_obj[:3, 3].astype(np.float32)
        p = p_obj @ R.T + t
        n = n_obj @ R.T
        h, w = self.tile.shape[:2]
        if self.radius_m > 0:
            scale = np.float32(w / (2 * np.pi * self.radius_m))
            u = (np.arctan2(p[:, 1], p[:, 0]) * np.float32(w / (2 * np.pi))) % w
            v = np.float32(h / 2) - p[:, 2] * scale  # rows run down
            cap = np.abs(n[:, 2]) > 0.7  # flat ends (a plate's top, a lid): straight down the axis instead
            u[cap], v[cap] = p[cap, 0] * scale, p[cap, 1] * scale
        else:
            across = np.argmax(np.abs(n), axis=1)
            # The long axis runs up the tile unless the face looks along it; the remaining axis runs to the
            # right as seen from outside (so prints read the right way round on every face).
            a_v = np.where(across == self.long_axis, (self.long_axis + 1) % 3, self.long_axis)
            a_u = 3 - across - a_v
            rows = np.arange(len(p))
            cyclic = np.where((a_v - a_u) % 3 == 1, np.float32(1.0), np.float32(-1.0))
            right = cyclic * np.sign(n[rows, across]) * np.float32(PLANAR_PX_PER_M)
            u = p[rows, a_u] * right + np.float32(w / 2)
            v = np.float32(h / 2) - p[rows, a_v] * np.float32(PLANAR_PX_PER_M)
        out = _bilinear(self.tile, u, v)
        if self.material.pattern == "print" and self.radius_m > 0:
            inside = (p[:, 0] * n[:, 0] + p[:, 1] * n[:, 1]) < 0  # the inner wall is plain glaze
            out[inside] = self.rgb
        return out


def _bilinear(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N, C) samples of ``img`` (H, W, C) float32 at texel coordinates ``u``, ``v`` (N,), bilinear and
    wrapping at the edges (OpenCV's remap, its maps folded into rows of 1024: it takes under 32767 a side)."""
    h, w = img.shape[:2]
    n, cols = len(u), 1024
    rows = max(1, -(-n // cols))
    maps = np.zeros((2, rows * cols), np.float32)
    maps[0, :n], maps[1, :n] = np.mod(u, w), np.mod(v, h)
    out = cv2.remap(
        img,
        maps[0].reshape(rows, cols),
        maps[1].reshape(rows, cols),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_WRAP,
    )
    return out.reshape(rows * cols, -1)[:n]


def surface(
    material: Material,
    rgb: tuple[float, float, float],
    shape: str,
    size: tuple[float, ...],
    T_part_from_obj: np.ndarray,
    seed: tuple[int, ...],
) -> Surface:
    """The :class:`Surface` of a part of ``shape`` and ``size`` (the spec's convention) in ``material``,
    coloured ``rgb`` before the seed's hue jitter; ``seed`` (ints) draws the colour (one draw for every part
    of an object, so parts of one colour stay alike) and the tile (shared by the parts of one material)."""
    colour = seeded_rgb(rgb, material, np.random.default_rng(list(seed)))
    tile_seed = (*seed, zlib.crc32(material.name.encode()), 1)
    if shape in ROUND_SHAPES and size:
        shape_px = (TILE_PX // 2, TILE_PX)
        radius, long_axis = float(size[0]), 2
    else:
        shape_px = (TILE_PX, TILE_PX)
        radius = 0.0
        long_axis = int(np.argmax(size)) if len(size) == 3 else 0
    tile_rgb = tuple(round(float(c), 6) for c in colour)
    return Surface(
        material,
        colour,
        _cached_tile(material.name, tile_rgb, tile_seed, shape_px),
        np.asarray(T_part_from_obj, dtype=float),
        radius,
        long_axis,
    )
