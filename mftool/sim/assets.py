"""Tools and targets as data: YAML specs of primitives -> one ObjectModel -> render mesh + physics compound.

A spec (format: ``mftool/sim/specs/README.md``) names its parts, the dimensions as ranges drawn by
``shape_seed``, and the semantic ground truth: p_func (``function``), p_grasp (``grasp``) and the handle and
interacting parts for tools, the ``interaction`` point for targets. ``build`` turns it into an
:class:`ObjectModel` in the object's canonical frame:

- tools: origin at p_center (the centre of the render mesh's bounding box), +x along the long axis from the
  handle toward the functional end (containers: from the grasp side toward the pouring side), +z up in the
  natural holding orientation;
- targets: origin at the centre of the footprint on the table, +z up, the table at z = 0.

Keypoints given in a spec are snapped onto the surface of their part's render mesh, so p_func and p_grasp
lie on the surface by construction; a spec point more than ``SNAP_TOLERANCE_M`` off that surface is an error.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from mftool.errors import ConfigError, InputError
from mftool.functions import FUNCTIONS
from mftool.geometry import se3
from mftool.sim import materials, shapes
from mftool.sim.expressions import draw_params, evaluate, vector

SPEC_DIR = Path(__file__).parent / "specs"
LEVELS = ("demo", "instance", "category", "target")
MESH_SUFFIXES = (".obj", ".stl", ".ply")
SNAP_TOLERANCE_M = 0.005
# Columns: long axis (+x), up (+z), side (+y) of the canonical object frame.
CANONICAL_AXES = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]).T


@dataclass(frozen=True, eq=False)
class Part:
    """One primitive (or a user mesh) of an object, placed in the object frame.

    ``size``: box (hx, hy, hz) half extents; cylinder/capsule (radius, half_length); sphere (radius,);
    tube (outer_radius, wall, half_height, has_bottom 0/1); ring (outer_radius, wall, half_height);
    mesh () with ``vertices`` (V, 3) and ``faces`` (F, 3) in the part frame. Cylinders, capsules, tubes and
    rings run along the part's +z. ``material`` is a name in :data:`mftool.sim.materials.MATERIALS`. ``window`` (centre_deg, half_width_deg, z_lo, z_hi) cuts a hole through a
    tube's or ring's wall (a spout's inlet).
    """

    name: str
    shape: str
    size: tuple[float, ...]
    T_obj_from_part: np.ndarray
    rgb: tuple[float, float, float]
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    window: shapes.Window | None = None
    material: str = materials.DEFAULT_MATERIAL


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """A built tool or target. ``keypoints`` are (3,) points in the object frame: tools "function",
    "grasp" (on the surface) and "center"; targets "interaction". ``axes`` (3, 3): long axis, up, side as
    columns. ``T_rest`` (4, 4) = T_table_from_obj for the object resting on the table at the origin.
    ``params`` holds the dimensions the shape seed drew (metres, as named in the spec).
    ``grasp_approach`` (3,): the unit direction, in the object frame, along which a parallel gripper closes in
    on the handle (its fingers close across the object's +y); (0, 0, -1), from above, unless the spec says."""

    name: str
    role: str
    function: str
    level: str
    category: str
    shape_seed: int
    parts: tuple[Part, ...]
    keypoints: dict[str, np.ndarray]
    handle_part: str
    interaction_part: str
    axes: np.ndarray
    mass_kg: float
    T_rest: np.ndarray
    default_target: str = ""
    params: dict[str, float] = field(default_factory=dict)
    grasp_approach: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))

    def part(self, name: str) -> Part:
        """The part called ``name``."""
        for p in self.parts:
            if p.name == name:
                return p
        raise ConfigError(f"{self.name}: no part {name!r} (parts: {', '.join(p.name for p in self.parts)})")


@dataclass(frozen=True)
class CatalogEntry:
    name: str
    role: str
    function: str
    level: str
    category: str
    default_target: str


@dataclass(frozen=True, eq=False)
class RenderMesh:
    """vertices (V, 3) float64 in the object frame, faces (F, 3) int32, face_rgb (F, 3) uint8,
    face_part (F,) int32 index into ``ObjectModel.parts``, and ``face_ir`` (F,) float32: how much of a
    time-of-flight camera's infrared each face returns, in [0, 1] (1 a matte light surface, 0 black or
    mirror-like: no depth); None takes the visible albedo's grey level. ``surfaces``: per part (indexed by
    ``face_part``) the textured :class:`~mftool.sim.materials.Surface` the renderer samples per pixel, or
    None for the plain ``face_rgb``."""

    vertices: np.ndarray
    faces: np.ndarray
    face_rgb: np.ndarray
    face_part: np.ndarray
    face_ir: np.ndarray | None = None
    surfaces: tuple[materials.Surface | None, ...] | None = None


@dataclass(frozen=True, eq=False)
class Geom:
    """One physics geom: shape "box" | "cylinder" | "capsule" | "sphere" | "mesh", ``size`` in MuJoCo's
    convention (half extents; radius, half_length; radius), ``T_obj_from_geom`` (4, 4), the ``part`` it
    belongs to, and for meshes the convex piece's ``vertices`` (V, 3) in the geom frame."""

    shape: str
    size: tuple[float, ...]
    T_obj_from_geom: np.ndarray
    part: str
    vertices: np.ndarray | None = None


# --- spec files -------------------------------------------------------------------------------------------


def spec_paths() -> dict[str, Path]:
    """Built-in spec files by name (the file stem), tools first then targets, sorted."""
    paths: dict[str, Path] = {}
    for sub in ("tools", "targets"):
        for p in sorted((SPEC_DIR / sub).glob("*.yaml")):
            paths[p.stem] = p
    return paths


def _resolve(name: str | Path) -> Path:
    p = Path(name)
    if p.suffix.lower() in MESH_SUFFIXES:
        raise InputError(
            f"{p}: a mesh needs a spec file that places it and names its keypoints; write a YAML spec with a "
            "`mesh` part (see mftool/sim/specs/README.md)"
        )
    if p.suffix.lower() in (".yaml", ".yml"):
        if not p.is_file():
            raise InputError(f"{p}: no such spec file")
        return p
    known = spec_paths()
    if str(name) not in known:
        raise ConfigError(
            f"unknown tool or target {name!r}; known: {', '.join(known)} (or a path to a .yaml spec)"
        )
    return known[str(name)]


def _load_yaml(path: Path) -> dict[str, Any]:
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise InputError(f"{path}: cannot read spec: {exc}".splitlines()[0]) from exc
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: a spec must be a YAML mapping")
    return doc


def catalog() -> list[CatalogEntry]:
    """Every built-in tool and target, ordered by role (tools first), function, level and name."""
    entries = []
    for path in spec_paths().values():
        doc = _load_yaml(path)
        entries.append(
            CatalogEntry(
                name=str(doc.get("name", path.stem)),
                role=str(doc.get("role", "")),
                function=str(doc.get("function", "")),
                level=str(doc.get("level", "")),
                category=str(doc.get("category", "")),
                default_target=str(doc.get("default_target", "")),
            )
        )

    def key(e: CatalogEntry) -> tuple:
        fn = FUNCTIONS.index(e.function) if e.function in FUNCTIONS else len(FUNCTIONS)
        lv = LEVELS.index(e.level) if e.level in LEVELS else len(LEVELS)
        return (e.role != "tool", fn, lv, e.name)

    return sorted(entries, key=key)


# --- parts and build --------------------------------------------------------------------------------------


def _pose(entry: dict[str, Any], env: dict[str, float], where: str) -> np.ndarray:
    pos = vector(entry.get("pos", [0, 0, 0]), 3, env, f"{where}.pos")
    rpy = vector(entry.get("rpy_deg", [0, 0, 0]), 3, env, f"{where}.rpy_deg")
    return se3.make(Rotation.from_euler("xyz", rpy, degrees=True).as_matrix(), np.array(pos))


def _check_size(shape: str, size: tuple[float, ...], where: str) -> None:
    if any(not math.isfinite(s) for s in size):
        raise ConfigError(f"{where}.size: not finite: {size}")
    positive = size[:3] if shape in ("tube", "ring") else size
    if shape == "capsule":
        positive = size[:1]
        if size[1] < 0:
            raise ConfigError(f"{where}.size: half_length must be >= 0, found {size[1]}")
    if any(s <= 0 for s in positive):
        raise ConfigError(f"{where}.size: dimensions must be positive, found {size}")
    if shape in ("tube", "ring") and size[1] >= size[0]:
        raise ConfigError(f"{where}.size: wall {size[1]} must be thinner than the outer radius {size[0]}")
    if shape == "tube" and 2 * size[1] >= 2 * size[2]:
        raise ConfigError(
            f"{where}.size: bottom wall {size[1]} must be thinner than the height {2 * size[2]}"
        )


def _part(entry: Any, env: dict[str, float], spec_path: Path, where: str) -> Part:
    if not isinstance(entry, dict) or "name" not in entry or "shape" not in entry:
        raise ConfigError(f"{where}: each part needs at least `name` and `shape`")
    where = f"{where} {entry['name']}"
    shape = str(entry["shape"])
    rgb = vector(entry.get("rgb", [0.6, 0.6, 0.6]), 3, env, f"{where}.rgb")
    if not all(0.0 <= c <= 1.0 for c in rgb):
        raise ConfigError(f"{where}.rgb: components must lie in [0, 1], found {rgb}")
    T = _pose(entry, env, where)
    material = materials.get(str(entry.get("material", materials.DEFAULT_MATERIAL)), f"{where}.material").name
    if shape == "mesh":
        from mftool.sim import meshes

        file = spec_path.parent / str(entry.get("file", ""))
        scale = evaluate(entry.get("scale", 1.0), env, f"{where}.scale")
        v, f = meshes.load(file, scale)
        return Part(str(entry["name"]), "mesh", (), T, rgb, v, f, material=material)
    if shape not in shapes.SHAPES:
        raise ConfigError(f"{where}: unknown shape {shape!r}; use one of {', '.join(shapes.SHAPES)} or mesh")
    size = vector(entry.get("size"), shapes.SIZE_ARITY[shape], env, f"{where}.size")
    _check_size(shape, size, where)
    window = None
    if "window" in entry:
        window = vector(entry["window"], 4, env, f"{where}.window")
        z_floor = -size[2] + size[1] if shape == "tube" and size[3] else -size[2]
        if shape not in ("tube", "ring") or not (
            0 < window[1] < 180 and z_floor < window[2] < window[3] < size[2]
        ):
            raise ConfigError(
                f"{where}.window: only tubes and rings take a window [centre_deg, half_width_deg (0-180), z_lo, z_hi] "
                f"with {z_floor:.4g} < z_lo < z_hi < {size[2]:.4g}, found {window}"
            )
    return Part(str(entry["name"]), shape, size, T, rgb, window=window, material=material)


def _part_mesh(part: Part) -> shapes.Mesh:
    if part.shape == "mesh":
        assert part.vertices is not None and part.faces is not None
        return part.vertices, part.faces
    return shapes.mesh(part.shape, part.size, part.window)


def render_mesh(model: ObjectModel) -> RenderMesh:
    """One triangle mesh of all parts in the object frame, with per-face colour (the part's seeded colour),
    part index, infrared return and the parts' textured surfaces."""
    return parts_mesh(model.parts, (model.shape_seed, zlib.crc32(model.name.encode())))


def parts_mesh(parts: tuple[Part, ...] | list[Part], seed: tuple[int, ...]) -> RenderMesh:
    """The render mesh of ``parts`` (placed in one object frame) with their materials drawn by ``seed``
    (ints): what :func:`render_mesh` gives a model, and what render-only props are made of."""
    verts, faces, rgb, ir, owner, offset = [], [], [], [], [], 0
    surf = [
        materials.surface(
            materials.MATERIALS[p.material], p.rgb, p.shape, p.size, se3.inverse(p.T_obj_from_part), seed
        )
        for p in parts
    ]
    for i, (part, s) in enumerate(zip(parts, surf, strict=True)):
        v, f = _part_mesh(part)
        verts.append(se3.apply(part.T_obj_from_part, v))
        faces.append(f + offset)
        offset += len(v)
        rgb.append(np.tile(np.round(s.rgb * 255).astype(np.uint8), (len(f), 1)))
        ir.append(np.full(len(f), materials.face_ir(s.material, s.rgb), dtype=np.float32))
        owner.append(np.full(len(f), i, dtype=np.int32))
    return RenderMesh(
        np.concatenate(verts),
        np.concatenate(faces).astype(np.int32),
        np.concatenate(rgb),
        np.concatenate(owner),
        np.concatenate(ir),
        tuple(surf),
    )


def physics_geoms(model: ObjectModel) -> list[Geom]:
    """Physics compound in the object frame: primitives as themselves, tubes and rings as rings of boxes
    plus a bottom, user meshes as their cached convex pieces."""
    geoms = []
    for part in model.parts:
        if part.shape == "mesh":
            from mftool.sim import meshes

            for piece in meshes.convex_pieces(*_part_mesh(part)):
                geoms.append(Geom("mesh", (), part.T_obj_from_part, part.name, piece))
            continue
        for shape, size, T_part_from_geom in shapes.compound(part.shape, part.size, part.window):
            geoms.append(Geom(shape, size, part.T_obj_from_part @ T_part_from_geom, part.name))
    return geoms


def _closest(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Closest points (N, 3) on a triangle mesh to ``points`` (N, 3)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.ascontiguousarray(vertices, dtype=np.float32)),
        o3d.core.Tensor(np.ascontiguousarray(faces, dtype=np.uint32)),
    )
    query = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3))
    return scene.compute_closest_points(query)["points"].numpy().astype(np.float64)


def surface_distance(model: ObjectModel, points: np.ndarray, part: str | None = None) -> np.ndarray:
    """Distance (N,) in metres from ``points`` (N, 3) in the object frame to the render mesh surface (of
    the part called ``part`` alone, if given)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    mesh = render_mesh(model) if part is None else parts_mesh([model.part(part)], (model.shape_seed,))
    return np.linalg.norm(_closest(mesh.vertices, mesh.faces, points) - points, axis=1)


def _keypoint(entry: Any, parts: dict[str, Part], env: dict[str, float], where: str) -> np.ndarray:
    """A keypoint ``{at: [x, y, z], part: name}``; with a part, snapped onto that part's surface."""
    if not isinstance(entry, dict) or "at" not in entry:
        raise ConfigError(f"{where}: expected a mapping with `at: [x, y, z]` (and `part` for surface points)")
    p = np.array(vector(entry["at"], 3, env, f"{where}.at"))
    if "part" not in entry:
        return p
    part = parts.get(str(entry["part"]))
    if part is None:
        raise ConfigError(f"{where}: no part {entry['part']!r}")
    v, f = _part_mesh(part)
    snapped = _closest(se3.apply(part.T_obj_from_part, v), f, p[None])[0]
    if np.linalg.norm(snapped - p) > SNAP_TOLERANCE_M:
        off_mm = 1000 * np.linalg.norm(snapped - p)
        raise ConfigError(
            f"{where}: point {p.round(4).tolist()} is {off_mm:.1f} mm off the surface of part {part.name!r}"
        )
    return snapped


def _field(doc: dict[str, Any], key: str, allowed: tuple[str, ...] | None, where: str) -> str:
    value = doc.get(key)
    if not isinstance(value, str) or (allowed is not None and value not in allowed):
        choices = f" (one of {', '.join(allowed)})" if allowed else ""
        raise ConfigError(f"{where}: `{key}` must be a string{choices}, found {value!r}")
    return value


def build(name: str | Path, shape_seed: int = 0) -> ObjectModel:
    """Build a built-in tool or target by name, or a user spec from a path to its .yaml file.

    ``shape_seed`` draws the spec's dimension ranges; the same name and seed give the same model.
    """
    if isinstance(shape_seed, bool) or not isinstance(shape_seed, int | np.integer) or shape_seed < 0:
        raise InputError(f"shape seed must be a non-negative integer, found {shape_seed!r}")
    path = _resolve(name)
    doc = _load_yaml(path)
    where = str(path)
    role = _field(doc, "role", ("tool", "target"), where)
    level = _field(doc, "level", ("demo", "instance", "category") if role == "tool" else ("target",), where)
    obj_name = str(doc.get("name", path.stem))
    env = draw_params(doc, obj_name, shape_seed, where)
    raw_parts = doc.get("parts")
    if not isinstance(raw_parts, list) or not raw_parts:
        raise ConfigError(f"{where}: `parts` must be a non-empty list")
    parts = [_part(e, env, path, f"{where} parts") for e in raw_parts]
    by_name = {p.name: p for p in parts}
    if len(by_name) != len(parts):
        raise ConfigError(f"{where}: part names must be unique")

    raw_kp = doc.get("keypoints") or {}
    needed = ("function", "grasp") if role == "tool" else ("interaction",)
    missing = [k for k in needed if k not in raw_kp]
    if missing:
        raise ConfigError(f"{where}: keypoints {', '.join(missing)} missing")
    keypoints = {k: _keypoint(raw_kp[k], by_name, env, f"{where} keypoints.{k}") for k in needed}

    # Canonical frame: tools centred on their bounding box, targets on their footprint with the table at z = 0.
    v = np.concatenate([se3.apply(p.T_obj_from_part, _part_mesh(p)[0]) for p in parts])
    lo, hi = v.min(axis=0), v.max(axis=0)
    origin = (lo + hi) / 2 if role == "tool" else np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    shift = se3.make(np.eye(3), -origin)
    parts = [dataclasses.replace(p, T_obj_from_part=shift @ p.T_obj_from_part) for p in parts]
    keypoints = {k: p - origin for k, p in keypoints.items()}
    if role == "tool":
        keypoints["center"] = np.zeros(3)
        u_g, v_f = keypoints["grasp"], keypoints["function"]  # p_center is the origin now
        if np.linalg.norm(np.cross(u_g, v_f)) < 1e-9:
            raise ConfigError(
                f"{where}: p_func, p_grasp and the bounding-box centre are collinear, so the function frame"
                " (normal n = u x v) is undefined; move p_grasp off the line"
            )

    rest_rpy = vector(doc.get("rest_rpy_deg", [0, 0, 0]), 3, env, f"{where}.rest_rpy_deg")
    R_rest = Rotation.from_euler("xyz", rest_rpy, degrees=True).as_matrix()
    z_min = (v - origin) @ R_rest[2]
    T_rest = se3.make(R_rest, np.array([0.0, 0.0, -z_min.min()]))

    handle = str(doc.get("handle", "")) if role == "tool" else ""
    interaction = str(doc.get("interaction", ""))
    for label, part_name in (("handle", handle), ("interaction", interaction)):
        if (role == "tool" or label == "interaction") and part_name not in by_name:
            raise ConfigError(f"{where}: `{label}` must name one of the parts, found {part_name!r}")
    approach = vector(doc.get("grasp_approach", [0, 0, -1]), 3, env, f"{where}.grasp_approach")
    if np.linalg.norm(approach) < 1e-9 or abs(approach[1]) > 1e-6 * np.linalg.norm(approach):
        raise ConfigError(f"{where}: `grasp_approach` must be a non-zero direction with no y component")
    mass = evaluate(doc.get("mass_kg"), env, f"{where}.mass_kg") if "mass_kg" in doc else float("nan")
    if not mass > 0:
        raise ConfigError(f"{where}: `mass_kg` must be a positive number")
    return ObjectModel(
        name=obj_name,
        role=role,
        function=_field(doc, "function", FUNCTIONS, where),
        level=level,
        category=_field(doc, "category", None, where),
        shape_seed=int(shape_seed),
        parts=tuple(parts),
        keypoints=keypoints,
        handle_part=handle,
        interaction_part=interaction,
        axes=CANONICAL_AXES.copy(),
        mass_kg=mass,
        T_rest=T_rest,
        default_target=str(doc.get("default_target", "")),
        params=env,
        grasp_approach=approach / np.linalg.norm(approach),
    )
