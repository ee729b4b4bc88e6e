"""Function frames Pi from functional keypoints K = [p_func, p_grasp, p_center] (paper appendix B)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.geometry import se3


def _unit(x: np.ndarray, what: str) -> np.ndarray:
    n = np.linalg.norm(x, axis=-1, keepdims=True)
    if np.any(n < 1e-9):
        raise ValueError(f"degenerate function frame: {what} has zero length")
    return x / n


@dataclass(frozen=True)
class FunctionFrame:
    """Pi = (origin, v, u, n), each (..., 3): origin at p_func, function axis v, grasp vector u, normal n."""

    origin: np.ndarray
    v: np.ndarray
    u: np.ndarray
    n: np.ndarray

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
        )

    def plane_distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance of points (..., 3) to the function plane P: (p - p_func) . n = 0."""
        return np.einsum("...i,...i->...", np.asarray(p) - self.origin, self.n)


def function_frame(p_func: np.ndarray, p_grasp: np.ndarray, p_center: np.ndarray) -> FunctionFrame:
    """Build Pi from K (each (..., 3)): v = (p_func - p_center)/|.|, u = (p_grasp - p_func)/|.|,
    n = (u x v)/|u x v|."""
    p_func, p_grasp, p_center = (np.asarray(p, dtype=float) for p in (p_func, p_grasp, p_center))
    v = _unit(p_func - p_center, "p_func - p_center")
    u = _unit(p_grasp - p_func, "p_grasp - p_func")
    n = _unit(np.cross(u, v), "u x v (collinear keypoints)")
    return FunctionFrame(p_func, v, u, n)
