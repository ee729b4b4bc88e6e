"""SO(3): Exp, Log and quaternion conversions, batched over leading dimensions."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def _check(a: np.ndarray, tail: tuple[int, ...], name: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape[a.ndim - len(tail) :] != tail:
        raise ValueError(f"{name}: expected shape (..., {', '.join(map(str, tail))}), got {a.shape}")
    return a


def exp(w: np.ndarray) -> np.ndarray:
    """Exp map. ``w`` (..., 3) axis-angle in radians -> (..., 3, 3) rotation matrices."""
    w = _check(w, (3,), "w")
    return Rotation.from_rotvec(w.reshape(-1, 3)).as_matrix().reshape((*w.shape[:-1], 3, 3))


def log(R: np.ndarray) -> np.ndarray:
    """Log map. ``R`` (..., 3, 3) -> (..., 3) axis-angle with angle in [0, pi]."""
    R = _check(R, (3, 3), "R")
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape((*R.shape[:-2], 3))


def angle(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Geodesic angle in radians between rotations: |Log(R_a R_b^T)|, shape (...)."""
    return np.linalg.norm(log(np.asarray(R_a) @ np.swapaxes(np.asarray(R_b), -1, -2)), axis=-1)


def from_quat(q: np.ndarray) -> np.ndarray:
    """``q`` (..., 4) [x, y, z, w] -> (..., 3, 3). The quaternion is normalised first."""
    q = _check(q, (4,), "q")
    return Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape((*q.shape[:-1], 3, 3))


def to_quat(R: np.ndarray) -> np.ndarray:
    """``R`` (..., 3, 3) -> (..., 4) [x, y, z, w] with w >= 0 (a canonical sign, for determinism)."""
    R = _check(R, (3, 3), "R")
    q = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat(canonical=True)
    return q.reshape((*R.shape[:-2], 4))


def from_two_vectors(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking direction ``a`` (3,) onto direction ``b`` (3,): R @ a_hat = b_hat."""
    a = _check(a, (3,), "a") / np.linalg.norm(a)
    b = _check(b, (3,), "b") / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # Antiparallel: turn by pi about any axis perpendicular to a.
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return exp(np.pi * perp / np.linalg.norm(perp))
    return exp(axis / s * np.arctan2(s, c))
