"""Foxglove scene primitives (``foxglove.*Primitive``) from numpy: balls, labels, arrows, lines and boxes, in
metres, coloured by 8-bit RGB. Lines and labels keep their size on screen."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from foxglove_schemas_protobuf.ArrowPrimitive_pb2 import ArrowPrimitive
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

from mftool.geometry import se3, so3
from mftool.log import convert

#: Line widths and label heights, pixels.
LINE_PX = 2.0
FONT_PX = 12.0


def color(rgb: np.ndarray, alpha: float = 1.0) -> Color:
    """8-bit RGB (3,) -> foxglove.Color (0..1)."""
    r, g, b = (float(c) / 255.0 for c in rgb)
    return Color(r=r, g=g, b=b, a=alpha)


def at(p: np.ndarray) -> np.ndarray:
    """The pose (4, 4) of a point ``p`` (3,): no rotation."""
    return se3.make(np.eye(3), np.asarray(p, dtype=float))


def sphere(p: np.ndarray, size_m: float, rgb: np.ndarray) -> SpherePrimitive:
    """A ball of diameter ``size_m`` centred at ``p`` (3,)."""
    return SpherePrimitive(
        pose=convert.fox_pose(at(p)), size=Vector3(x=size_m, y=size_m, z=size_m), color=color(rgb)
    )


def text(p: np.ndarray, label: str, rgb: np.ndarray) -> TextPrimitive:
    """A label at ``p`` (3,), facing the camera, FONT_PX high on screen."""
    return TextPrimitive(
        pose=convert.fox_pose(at(p)),
        billboard=True,
        font_size=FONT_PX,
        scale_invariant=True,
        color=color(rgb),
        text=label,
    )


def arrow(origin: np.ndarray, vector: np.ndarray, rgb: np.ndarray) -> ArrowPrimitive:
    """An arrow from ``origin`` (3,) along ``vector`` (3,) (Foxglove's arrows point along their pose's +x)."""
    length = float(np.linalg.norm(vector))
    R = so3.from_two_vectors(np.array([1.0, 0.0, 0.0]), vector) if length > 0 else np.eye(3)
    return ArrowPrimitive(
        pose=convert.fox_pose(se3.make(R, origin)),
        shaft_length=0.75 * length,
        shaft_diameter=0.05 * length,
        head_length=0.25 * length,
        head_diameter=0.12 * length,
        color=color(rgb),
    )


def line(points: np.ndarray, rgb: np.ndarray, kind: int = LinePrimitive.LINE_STRIP) -> LinePrimitive:
    """A line through ``points`` (N, 3), LINE_PX wide."""
    return LinePrimitive(
        type=kind,
        pose=convert.fox_pose(np.eye(4)),
        thickness=LINE_PX,
        scale_invariant=True,
        points=[Point3(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(points, dtype=float)],
        color=color(rgb),
    )


def cube(T: np.ndarray, size_m: Sequence[float], rgb: np.ndarray, alpha: float = 1.0) -> CubePrimitive:
    """A box of extents ``size_m`` (3,) along the axes of its pose ``T`` (4, 4)."""
    x, y, z = (float(s) for s in size_m)
    return CubePrimitive(pose=convert.fox_pose(T), size=Vector3(x=x, y=y, z=z), color=color(rgb, alpha))


def axes(
    origins: np.ndarray, vectors: np.ndarray, colors: np.ndarray, labels: Sequence[str] = ()
) -> tuple[list[ArrowPrimitive], list[TextPrimitive]]:
    """Arrows from ``origins`` (N, 3) along ``vectors`` (N, 3) coloured ``colors`` (N, 3), and ``labels`` (N,)
    at their tips (none when empty): ``(arrows, texts)``."""
    arrows = [arrow(o, d, c) for o, d, c in zip(origins, vectors, colors, strict=True)]
    texts = [text(o + d, s, c) for o, d, c, s in zip(origins, vectors, colors, labels, strict=False)]
    return arrows, texts
