"""Function frames Pi from functional keypoints K = [p_func, p_grasp, p_center] (paper appendix B).

Straight tools (knives, spoons, a teapot) have p_func, p_grasp and p_center nearly on one line, so the paper's
normal n = u x v / |u x v| is ill-conditioned there: a millimetre of keypoint noise turns it anywhere round v.
:func:`function_frame` takes an optional ``side`` direction fixed to the tool (for example
:func:`mftool.geometry.target_frame.principal_axes`' least axis of the tool's frame-0 points, carried by its
motion) and uses it, made orthogonal to v, wherever u and v are within ``min_angle_deg`` of collinear. Which
normal each frame used is in :attr:`FunctionFrame.normal_source`. The angle between u and v is invariant under
the tool's rigid motion, so a tracked tool uses the same normal in every frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.geometry import se3

#: The normal_source of a frame whose n is the paper's u x v.
NORMAL_UXV = "u x v"
#: The default normal_source of a frame whose n came from the ``side`` fallback.
NORMAL_SIDE = "tool side axis"
#: Two keypoints closer than this (m) coincide: the frame is undefined there.
COINCIDE_M = 1e-9


def _unit(x: np.ndarray, what: str) -> np.ndarray:
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    if np.any(n < 1e-12):
        raise ValueError(f"degenerate function frame: {what}")
    return x / n


@dataclass(frozen=True)
class FunctionFrame:
    """Pi = (origin, v, u, n), each (..., 3): origin at p_func, function axis v, grasp vector u, normal n;
    ``normal_source`` (...) str, or one str for all: how n was found (NORMAL_UXV or the fallback's name)."""

    origin: np.ndarray
    v: np.ndarray
    u: np.ndarray
    n: np.ndarray
    normal_source: np.ndarray | str = NORMAL_UXV

    @property
    def R(self) -> np.ndarray:
        """Orthonormal basis (..., 3, 3) with columns [v, n x v, n] (right-handed)."""
        return np.stack([self.v, np.cross(self.n, self.v), self.n], axis=-1)

    @property
    def T(self) -> np.ndarray:
        """The frame as a pose (..., 4, 4) in the keypoints' frame."""
        return se3.make(self.R, self.origin)

    def transformed(self, T_b_from_a: np.ndarray) -> FunctionFrame:
        """The same frame expressed in frame b."""
        return FunctionFrame(
            se3.apply(T_b_from_a, self.origin),
            se3.rotate(T_b_from_a, self.v),
            se3.rotate(T_b_from_a, self.u),
            se3.rotate(T_b_from_a, self.n),
            self.normal_source,
        )

    def plane_distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance of points (..., 3) to the function plane P: (p - p_func) . n = 0."""
        return np.einsum("...i,...i->...", np.asarray(p) - self.origin, self.n)


def _check_distinct(p_func: np.ndarray, p_grasp: np.ndarray, p_center: np.ndarray) -> None:
    pairs = (("p_func", p_func, "p_grasp", p_grasp), ("p_func", p_func, "p_center", p_center))
    pairs += (("p_grasp", p_grasp, "p_center", p_center),)
    for name_a, a, name_b, b in pairs:
        d = np.linalg.norm(a - b, axis=-1)
        if np.any(d < COINCIDE_M):
            where = np.argwhere(np.atleast_1d(d) < COINCIDE_M)[0]
            at = f" (at index {tuple(int(i) for i in where)})" if np.ndim(d) else ""
            raise ValueError(f"degenerate function frame: {name_a} and {name_b} coincide{at}")


def uv_angle_deg(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """How far (degrees, 0..90) unit vectors u and v (..., 3) are from collinear (parallel or opposite)."""
    s = np.linalg.norm(np.cross(u, v), axis=-1)
    c = np.abs(np.einsum("...i,...i->...", u, v))
    return np.degrees(np.arctan2(s, c))


def function_frame(
    p_func: np.ndarray,
    p_grasp: np.ndarray,
    p_center: np.ndarray,
    *,
    side: np.ndarray | None = None,
    min_angle_deg: float = 2.0,
    side_source: str = NORMAL_SIDE,
) -> FunctionFrame:
    """Build Pi from K (each (..., 3)): v = (p_func - p_center)/|.|, u = (p_grasp - p_func)/|.|,
    n = (u x v)/|u x v|.

    ``side`` (..., 3), optional: a direction fixed to the tool, carried by its motion like the keypoints (so the
    result stays covariant). Where u and v are within ``min_angle_deg`` of collinear, n is ``side`` made
    orthogonal to v instead, and ``normal_source`` there is ``side_source``. Without ``side`` n is always
    u x v. Raises ValueError naming the keypoints that coincide, or when n is undefined (u and v collinear
    without a usable ``side``, or ``side`` along v)."""
    p_func, p_grasp, p_center = (np.asarray(p, dtype=float) for p in (p_func, p_grasp, p_center))
    _check_distinct(p_func, p_grasp, p_center)
    v = _unit(p_func - p_center, "p_func - p_center has zero length")
    u = _unit(p_grasp - p_func, "p_grasp - p_func has zero length")
    if side is None:
        n = _unit(np.cross(u, v), "u x v has zero length (collinear keypoints); pass side= for a fallback")
        return FunctionFrame(p_func, v, u, n, NORMAL_UXV)
    side = np.broadcast_to(np.asarray(side, dtype=float), v.shape)
    fallback = uv_angle_deg(u, v) < min_angle_deg
    w = side - np.einsum("...i,...i->...", side, v)[..., None] * v
    uxv = np.cross(u, v)
    raw = np.where(fallback[..., None], w, uxv)
    n = _unit(raw, "the side fallback is parallel to v (collinear keypoints and a side along the tool)")
    source = np.where(fallback, side_source, NORMAL_UXV)
    return FunctionFrame(p_func, v, u, n, source if source.ndim else str(source))
