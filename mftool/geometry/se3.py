"""SE(3) as (..., 4, 4) homogeneous matrices: build, invert, apply, and [x, y, z, qx, qy, qz, qw] forms."""

from __future__ import annotations

import numpy as np

from mftool.geometry import so3


def make(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``R`` (..., 3, 3), ``t`` (..., 3) -> T (..., 4, 4)."""
    R, t = np.asarray(R, dtype=float), np.asarray(t, dtype=float)
    T = np.zeros((*np.broadcast_shapes(R.shape[:-2], t.shape[:-1]), 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def inverse(T: np.ndarray) -> np.ndarray:
    """T_b_from_a from T_a_from_b, shape (..., 4, 4)."""
    T = np.asarray(T, dtype=float)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return make(Rt, -(Rt @ T[..., :3, 3:4])[..., 0])


def apply(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Transform points: T (4, 4) or (..., 4, 4), p (..., 3) -> (..., 3)."""
    T, p = np.asarray(T, dtype=float), np.asarray(p, dtype=float)
    return np.einsum("...ij,...j->...i", T[..., :3, :3], p) + T[..., :3, 3]


def rotate(T: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Rotate directions (no translation): T (..., 4, 4), d (..., 3) -> (..., 3)."""
    return np.einsum("...ij,...j->...i", np.asarray(T, dtype=float)[..., :3, :3], np.asarray(d, dtype=float))


def from_pq(pq: np.ndarray) -> np.ndarray:
    """``pq`` (..., 7) [x, y, z, qx, qy, qz, qw] -> (..., 4, 4)."""
    pq = np.asarray(pq, dtype=float)
    if pq.shape[-1] != 7:
        raise ValueError(f"pq: expected shape (..., 7), got {pq.shape}")
    return make(so3.from_quat(pq[..., 3:]), pq[..., :3])


def to_pq(T: np.ndarray) -> np.ndarray:
    """(..., 4, 4) -> (..., 7) [x, y, z, qx, qy, qz, qw], w >= 0."""
    T = np.asarray(T, dtype=float)
    return np.concatenate([T[..., :3, 3], so3.to_quat(T[..., :3, :3])], axis=-1)


def interpolate(T_a: np.ndarray, T_b: np.ndarray, s: float) -> np.ndarray:
    """Geodesic interpolation between two poses (4, 4) at fraction ``s`` in [0, 1]."""
    R = T_a[:3, :3] @ so3.exp(s * so3.log(T_a[:3, :3].T @ T_b[:3, :3]))
    return make(R, (1 - s) * T_a[:3, 3] + s * T_b[:3, 3])


def gap(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """How far apart two poses (4, 4) are: the distance between their origins (m) and the angle between their
    rotations (degrees)."""
    T_a, T_b = np.asarray(T_a, dtype=float), np.asarray(T_b, dtype=float)
    return (
        float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3])),
        float(np.degrees(so3.angle(T_a[:3, :3], T_b[:3, :3]))),
    )
