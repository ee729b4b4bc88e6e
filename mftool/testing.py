"""Helpers for tests, shipped so users' own tests can use them too."""

from __future__ import annotations

import numpy as np

from mftool.geometry import se3, so3


def random_pose(rng: np.random.Generator, *, max_translation_m: float = 1.0) -> np.ndarray:
    """A random rigid transform (4, 4): uniform rotation, translation uniform in a cube."""
    q = rng.normal(size=4)
    return se3.make(
        so3.from_quat(q / np.linalg.norm(q)), rng.uniform(-max_translation_m, max_translation_m, 3)
    )


def assert_pose_close(
    T_a: np.ndarray, T_b: np.ndarray, *, atol_m: float = 1e-6, atol_deg: float = 1e-4
) -> None:
    """Raise AssertionError when two poses (4, 4) differ by more than ``atol_m`` or ``atol_deg``."""
    dt, dr = se3.gap(T_a, T_b)
    if dt > atol_m or dr > atol_deg:
        raise AssertionError(f"poses differ by {dt:.3g} m and {dr:.3g} deg (atol {atol_m} m, {atol_deg} deg)")
