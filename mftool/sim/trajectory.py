"""An end-effector trajectory as the simulator executes it: the samples of an SE3Trajectory, and the pose at
any time between them (what the physics check and the demo's particle run feed the mocap body)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from mftool.errors import InputError
from mftool.geometry import so3
from mftool.log._generated.trajectory_pb2 import SE3Trajectory
from mftool.log.convert import from_pose


def ee_samples(traj: SE3Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """An SE3Trajectory -> times (N,) s and poses (N, 4, 4)."""
    if not traj.points:
        raise InputError("end-effector trajectory has no points")
    t = np.array([p.t_s for p in traj.points])
    if np.any(np.diff(t) <= 0):
        raise InputError("end-effector trajectory times must increase strictly")
    return t, np.array([from_pose(p.pose) for p in traj.points])


def ee_path(t_s: np.ndarray, T: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples (times (N,), poses (N, 4, 4)) interpolated at ``times`` (M,): positions linearly,
    rotations by slerp, held before the first and after the last sample. Returns positions (M, 3) and
    MuJoCo quaternions [w, x, y, z] (M, 4)."""
    tq = np.clip(times, t_s[0], t_s[-1])
    pos = np.stack([np.interp(tq, t_s, T[:, i, 3]) for i in range(3)], axis=-1)
    xyzw = (
        Slerp(t_s, Rotation.from_matrix(T[:, :3, :3]))(tq).as_quat()
        if len(t_s) > 1
        else so3.to_quat(T[:1, :3, :3])
    )
    return pos, np.roll(np.broadcast_to(xyzw, (len(tq), 4)), 1, axis=-1)
