"""What surrounds the tool and target in a recording: the table's cloth, the light, and clutter.

:func:`backdrop` draws from a recording's seed (a demo's ``seed``, a scene's ``layout_seed``) a table surface
(bare wood or a plain, checked or striped cloth, dark ones dark in the infrared too), a light (direction,
intensity, ambient share, colour temperature) and render-only props: a few objects at the table's edges and
corners (books, boxes, tins, a towel, fruit) and furniture in the room behind it (a shelf of books and boxes,
a desk with a monitor, a plant, cartons on the floor). Props are meshes for the renderer only: not in the
physics, appended after the meshes that /masks are cut from. They keep ``clearance_m`` from the points to
avoid (the tool's path, the hands and arms) and out of the boxes to keep clear (the robot's workspace).
"""

from __future__ import annotations

import colorsys
import zlib
from dataclasses import dataclass

import numpy as np

from mftool.geometry import se3, so3
from mftool.sim import assets
from mftool.sim.render import ROOM_FLOOR_M, Light, Table

#: Table clutter keeps this far (m) from every point to avoid, beyond its own footprint radius.
CLEARANCE_M = 0.12
TABLE_PROPS = (2, 4)  # how many props on the table (inclusive range)
_TRIES = 60

#: Cloths: (surface, rgb, rgb2, infrared return); dark cloths return little infrared.
_CLOTHS = (
    ("plain", (0.20, 0.24, 0.42), (0, 0, 0), 0.12),
    ("plain", (0.16, 0.16, 0.17), (0, 0, 0), 0.08),
    ("plain", (0.72, 0.70, 0.62), (0, 0, 0), 0.7),
    ("plain", (0.45, 0.20, 0.22), (0, 0, 0), 0.3),
    ("checked", (0.70, 0.16, 0.16), (0.93, 0.92, 0.88), 0.6),
    ("checked", (0.18, 0.30, 0.55), (0.92, 0.92, 0.90), 0.55),
    ("checked", (0.18, 0.18, 0.18), (0.55, 0.55, 0.52), 0.2),
    ("striped", (0.25, 0.45, 0.30), (0.88, 0.86, 0.78), 0.55),
    ("striped", (0.12, 0.14, 0.22), (0.35, 0.38, 0.50), 0.15),
)


@dataclass(frozen=True, eq=False)
class Backdrop:
    """``table`` with its surface, ``light``, and ``clutter``: render-only (mesh, T_world_from_prop (4, 4))."""

    table: Table
    light: Light
    clutter: tuple[tuple[assets.RenderMesh, np.ndarray], ...]


def _part(name: str, shape: str, size: tuple, pos: tuple, rgb: tuple, material: str, yaw: float = 0.0):
    return assets.Part(
        name,
        shape,
        tuple(float(s) for s in size),
        se3.make(so3.exp(np.array([0.0, 0.0, yaw])), pos),
        tuple(float(c) for c in rgb),
        material=material,
    )


def _colour(rng: np.random.Generator) -> tuple[float, float, float]:
    return colorsys.hsv_to_rgb(rng.uniform(), rng.uniform(0.3, 0.8), rng.uniform(0.35, 0.9))


def _table_prop(kind: str, rng: np.random.Generator) -> tuple[list[assets.Part], float]:
    """Parts of one small object standing on z = 0 around its origin, and its footprint radius (m)."""
    if kind == "book":
        hx, hy, hz = rng.uniform(0.07, 0.1), rng.uniform(0.1, 0.13), rng.uniform(0.008, 0.02)
        parts = [_part("book", "box", (hx, hy, hz), (0, 0, hz), _colour(rng), "cardboard")]
        if rng.uniform() < 0.5:  # a second book on top, turned a little
            h2 = rng.uniform(0.008, 0.015)
            parts.append(
                _part(
                    "book2",
                    "box",
                    (0.9 * hx, 0.9 * hy, h2),
                    (0, 0, 2 * hz + h2),
                    _colour(rng),
                    "cardboard",
                    rng.uniform(-0.4, 0.4),
                )
            )
        return parts, float(np.hypot(hx, hy))
    if kind == "carton":
        hx, hy, hz = rng.uniform(0.03, 0.06), rng.uniform(0.02, 0.04), rng.uniform(0.05, 0.1)
        return [_part("carton", "box", (hx, hy, hz), (0, 0, hz), _colour(rng), "cardboard")], float(
            np.hypot(hx, hy)
        )
    if kind == "tin":
        r, h = rng.uniform(0.03, 0.042), rng.uniform(0.04, 0.065)
        return [_part("tin", "cylinder", (r, h), (0, 0, h), _colour(rng), "printed_plastic")], r
    if kind == "towel":
        hx, hy, hz = rng.uniform(0.08, 0.12), rng.uniform(0.05, 0.08), rng.uniform(0.008, 0.015)
        return [_part("towel", "box", (hx, hy, hz), (0, 0, hz), _colour(rng), "cloth")], float(
            np.hypot(hx, hy)
        )
    r = rng.uniform(0.03, 0.04)  # fruit
    rgb = [(0.75, 0.12, 0.1), (0.45, 0.65, 0.15), (0.95, 0.55, 0.1)][int(rng.integers(3))]
    return [_part("fruit", "sphere", (r,), (0, 0, r), rgb, "plastic")], r


def _shelf(rng: np.random.Generator) -> list[assets.Part]:
    """A bookshelf standing on the floor, its back toward +y, with books and boxes on its shelves."""
    w, d, h = rng.uniform(0.7, 1.1), 0.3, rng.uniform(1.3, 1.9)
    wood = _colour(rng) if rng.uniform() < 0.5 else (0.6, 0.45, 0.3)
    z0 = ROOM_FLOOR_M
    parts = [
        _part("side_l", "box", (0.01, d / 2, h / 2), (-w / 2, 0, z0 + h / 2), wood, "painted_wood"),
        _part("side_r", "box", (0.01, d / 2, h / 2), (w / 2, 0, z0 + h / 2), wood, "painted_wood"),
        _part("back", "box", (w / 2, 0.005, h / 2), (0, d / 2, z0 + h / 2), wood, "painted_wood"),
    ]
    n = int(rng.integers(3, 5))
    for k in range(n + 1):
        z = z0 + 0.02 + k * (h - 0.04) / n
        parts.append(_part(f"shelf{k}", "box", (w / 2, d / 2, 0.01), (0, 0, z), wood, "painted_wood"))
        if k == n:
            break
        x = -w / 2 + 0.03
        while x < w / 2 - 0.08:  # a row of books of random widths and heights, now and then a box
            bw, bh = rng.uniform(0.015, 0.04), rng.uniform(0.14, 0.24) * min(1.0, (h - 0.04) / n / 0.3)
            if rng.uniform() < 0.12:
                bw, bh = rng.uniform(0.08, 0.15), rng.uniform(0.06, 0.12)
            pos = (x + bw, rng.uniform(-0.03, 0.03), z + 0.01 + bh / 2)
            parts.append(
                _part(f"b{k}_{len(parts)}", "box", (bw, 0.1, bh / 2), pos, _colour(rng), "cardboard")
            )
            x += 2 * bw + rng.uniform(0.0, 0.02) + (0.15 if rng.uniform() < 0.08 else 0.0)
    return parts


def _desk(rng: np.random.Generator) -> list[assets.Part]:
    """A desk on the floor with a monitor (dark screen, black plastic) and a box on it."""
    w, d, top = rng.uniform(1.0, 1.4), 0.6, ROOM_FLOOR_M + 0.74
    wood = (0.55, 0.42, 0.3) if rng.uniform() < 0.5 else (0.85, 0.84, 0.8)
    parts = [
        _part("top", "box", (w / 2, d / 2, 0.015), (0, 0, top - 0.015), wood, "painted_wood"),
        _part(
            "leg_l",
            "box",
            (0.02, d / 2 - 0.02, 0.36),
            (-w / 2 + 0.03, 0, ROOM_FLOOR_M + 0.36),
            wood,
            "painted_wood",
        ),
        _part(
            "leg_r",
            "box",
            (0.02, d / 2 - 0.02, 0.36),
            (w / 2 - 0.03, 0, ROOM_FLOOR_M + 0.36),
            wood,
            "painted_wood",
        ),
    ]
    mx = rng.uniform(-0.2, 0.2) * w
    mw, mh = rng.uniform(0.25, 0.32), rng.uniform(0.17, 0.21)
    black = (0.06, 0.06, 0.07)
    parts += [
        _part("stand", "box", (0.04, 0.04, 0.1), (mx, 0.1, top + 0.1), black, "black_plastic"),
        _part("monitor", "box", (mw, 0.02, mh), (mx, 0.07, top + 0.12 + mh), black, "black_plastic"),
        _part(
            "screen",
            "box",
            (mw - 0.01, 0.002, mh - 0.01),
            (mx, 0.049, top + 0.12 + mh),
            (0.1, 0.13, 0.18),
            "brushed_steel",
        ),
        _part(
            "carton",
            "box",
            (0.12, 0.1, 0.08),
            (-mx + 0.2 * np.sign(-mx + 1e-9), 0, top + 0.08),
            _colour(rng),
            "cardboard",
        ),
    ]
    return parts


def _plant(rng: np.random.Generator) -> list[assets.Part]:
    r = rng.uniform(0.1, 0.15)
    pot = _part("pot", "tube", (r, 0.01, r, 1), (0, 0, ROOM_FLOOR_M + r), _colour(rng), "ceramic_glaze")
    leaves = [
        _part(
            f"leaf{k}",
            "sphere",
            (rng.uniform(0.12, 0.2),),
            (rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), ROOM_FLOOR_M + 2 * r + rng.uniform(0.1, 0.35)),
            (0.2, rng.uniform(0.35, 0.5), 0.15),
            "sponge",
        )
        for k in range(3)
    ]
    return [pot, *leaves]


def _cartons(rng: np.random.Generator) -> list[assets.Part]:
    parts, z = [], ROOM_FLOOR_M
    for k in range(int(rng.integers(1, 4))):
        hx, hy, hz = rng.uniform(0.15, 0.3), rng.uniform(0.15, 0.25), rng.uniform(0.1, 0.2)
        parts.append(
            _part(
                f"c{k}",
                "box",
                (hx, hy, hz),
                (rng.uniform(-0.05, 0.05), 0, z + hz),
                (0.62, 0.48, 0.32),
                "cardboard",
                rng.uniform(-0.3, 0.3),
            )
        )
        z += 2 * hz
    return parts


def _table_surface(rng: np.random.Generator, table: Table) -> Table:
    if rng.uniform() < 0.35:
        return Table(table.x_range_m, table.y_range_m, table.thickness_m)
    surface, rgb, rgb2, ir = _CLOTHS[int(rng.integers(len(_CLOTHS)))]
    period = float(rng.choice([0.02, 0.035, 0.05, 0.08]))
    return Table(table.x_range_m, table.y_range_m, table.thickness_m, surface, rgb, rgb2, period, ir)


def _light(rng: np.random.Generator) -> Light:
    az, el = rng.uniform(-np.pi, np.pi), np.radians(rng.uniform(40.0, 75.0))
    direction = (float(np.cos(el) * np.cos(az)), float(np.cos(el) * np.sin(az)), float(np.sin(el)))
    return Light(
        direction,
        float(rng.uniform(0.5, 0.72)),
        float(rng.uniform(0.28, 0.42)),
        float(rng.uniform(3800.0, 6500.0)),
    )


def _clear(p: np.ndarray, r: float, avoid_xy: np.ndarray, keep_clear: list, placed: list) -> bool:
    if len(avoid_xy) and np.min(np.linalg.norm(avoid_xy - p, axis=1)) < r + CLEARANCE_M:
        return False
    for (x0, x1), (y0, y1) in keep_clear:
        if x0 - r < p[0] < x1 + r and y0 - r < p[1] < y1 + r:
            return False
    return all(np.linalg.norm(p - q) > r + rq + 0.02 for q, rq in placed)


def sweep_xy(points: np.ndarray, shoulder: np.ndarray, n: int = 8) -> np.ndarray:
    """(N * n, 2) xy of ``n`` points along each segment from ``points`` (N, 3) (a hand's path) to
    ``shoulder`` (3,): where the arm passes over the table."""
    s = np.linspace(0.0, 1.0, n)[None, :, None]
    p = np.asarray(points, dtype=float)[:, None, :2]
    return (p + s * (np.asarray(shoulder, dtype=float)[:2] - p)).reshape(-1, 2)


def backdrop(
    seed: int,
    table: Table,
    back_xy: tuple[float, float],
    *,
    avoid_xy: np.ndarray | None = None,
    keep_clear: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = (),
) -> Backdrop:
    """The backdrop of the recording with ``seed``: ``table``'s extent with a drawn surface, a drawn light,
    props on the table's edges and corners clear of ``avoid_xy`` (N, 2) and the ``keep_clear`` boxes
    ((x0, x1), (y0, y1)), and furniture in the room beyond the table's far edge in the direction
    ``back_xy`` (2,) (away from the camera). The same arguments give the same backdrop."""
    rng = np.random.default_rng([seed, zlib.crc32(b"backdrop")])
    avoid = np.zeros((0, 2)) if avoid_xy is None else np.asarray(avoid_xy, dtype=float).reshape(-1, 2)
    lo = np.array([table.x_range_m[0], table.y_range_m[0]])
    hi = np.array([table.x_range_m[1], table.y_range_m[1]])
    back = np.asarray(back_xy, dtype=float) / np.linalg.norm(back_xy)
    across = np.array([back[1], -back[0]])
    centre = (lo + hi) / 2
    corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])]) - centre
    depth_half, width_half = np.max(corners @ back), np.max(corners @ across)
    heading = np.arctan2(back[1], back[0]) - np.pi / 2  # props' +y (a shelf's back) along ``back``

    table_drawn, light = _table_surface(rng, table), _light(rng)  # first: props' tries vary with avoid_xy
    clutter, placed = [], []
    for k in range(int(rng.integers(TABLE_PROPS[0], TABLE_PROPS[1] + 1))):
        kind = str(rng.choice(["book", "carton", "tin", "towel", "fruit"]))
        parts, r = _table_prop(kind, rng)
        for _ in range(_TRIES):
            # The back half of the table, toward its far edge or a far corner, never in front of the scene.
            s_back = rng.uniform(0.0, 1.0) * (depth_half - r - 0.03)
            s_side = rng.uniform(-1, 1) * (width_half - r - 0.03)
            p = centre + s_back * back + s_side * across
            if _clear(p, r, avoid, list(keep_clear), placed):
                placed.append((p, r))
                T = se3.make(so3.exp(np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])), [*p, 0.0])
                clutter.append((assets.parts_mesh(parts, (seed, k)), T))
                break
    # The room: two to four pieces of furniture side by side beyond the far edge.
    kinds = rng.permutation(["shelf", "desk", "plant", "cartons"])[: int(rng.integers(2, 5))]
    slots = np.linspace(-1.0, 1.0, len(kinds)) * (width_half + 0.4) + rng.uniform(-0.15, 0.15, len(kinds))
    make = {"shelf": _shelf, "desk": _desk, "plant": _plant, "cartons": _cartons}
    for j, (kind, s_side) in enumerate(zip(kinds, slots, strict=True)):
        p = centre + (depth_half + rng.uniform(0.6, 1.3)) * back + s_side * across
        yaw = heading + rng.normal(0.0, 0.1)
        T = se3.make(so3.exp(np.array([0.0, 0.0, yaw])), [*p, 0.0])
        clutter.append((assets.parts_mesh(make[str(kind)](rng), (seed, 100 + j)), T))
    return Backdrop(table_drawn, light, tuple(clutter))
