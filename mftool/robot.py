"""The robot the plans are made and judged for: a Franka Emika Panda with the Franka Hand.

Cartesian limits of the end effector, from Franka's datasheet (robot and interface specifications), and the
hand's opening and finger geometry. The planner (``mftool plan``), the execution gates of ``mftool sim check``
and the expert's time scaling all read them from here, and measure a path with :func:`ee_rates`.

The hand in the end-effector frame (+z the approach, +y the closing direction, origin midway between the
finger pads): two fingers, each a box FINGER_WIDTH_M along x, FINGER_THICKNESS_M along y and FINGER_LENGTH_M
along z from its tip at z = +PAD_LENGTH_M / 2 back toward the hand, their inner faces at y = +-opening / 2.
The pads are the last PAD_LENGTH_M of the fingers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool.geometry import so3

#: Largest translational speed of the end effector (m/s).
MAX_SPEED_MPS = 1.7
#: Largest rotational speed of the end effector (rad/s).
MAX_ANGULAR_SPEED_RPS = 2.5
#: Largest translational acceleration (m/s^2).
MAX_ACCEL_MPS2 = 13.0
#: Largest rotational acceleration (rad/s^2).
MAX_ANGULAR_ACCEL_RPS2 = 25.0
#: The Franka Hand's finger opening (m): fully closed to fully open.
HAND_OPENING_M = (0.0, 0.08)
#: Each finger's extent across the closing direction, along the end effector's x (m).
FINGER_WIDTH_M = 0.02
#: Each finger's thickness along the closing direction y (m).
FINGER_THICKNESS_M = 0.01
#: Each finger's length along the approach z, from its tip back toward the hand (m).
FINGER_LENGTH_M = 0.05
#: The finger pads: the last this much of each finger, at its tip (m).
PAD_LENGTH_M = 0.02
#: libfranka's default ``epsilon_inner`` and ``epsilon_outer`` of ``Gripper::grasp`` (m): the object counts
#: as grasped when the fingers stop within (width - epsilon_inner, width + epsilon_outer).
GRASP_EPSILON_M = 0.005


@dataclass(frozen=True)
class EeRates:
    """How fast a sampled end-effector path moves, by finite differences of its own samples.

    ``speed_mps`` and ``turn_rps`` (N-1,) hold each interval's mean translational and rotational speed,
    stamped at the interval's midpoint ``t_mid_s`` (N-1,); ``accel_mps2`` and ``angular_accel_rps2`` (N-2,)
    hold the change of those mean velocities (world-frame vectors) from one interval to the next over the
    time between their midpoints, stamped at the inner samples ``t_inner_s`` (N-2,).
    """

    t_mid_s: np.ndarray
    speed_mps: np.ndarray
    turn_rps: np.ndarray
    t_inner_s: np.ndarray
    accel_mps2: np.ndarray
    angular_accel_rps2: np.ndarray


def ee_rates(t_s: np.ndarray, T: np.ndarray) -> EeRates:
    """The rates of the path of poses ``T`` (N, 4, 4) at strictly increasing times ``t_s`` (N,) s.

    Interval i: linear velocity (p[i+1] - p[i]) / dt[i] and angular velocity Log(R[i+1] R[i]^T) / dt[i]
    (world frame); their differences between consecutive intervals over the spacing of the intervals'
    midpoints give the accelerations. A path of one sample has empty rates.
    """
    t_s, T = np.asarray(t_s, dtype=float), np.asarray(T, dtype=float)
    dt = np.diff(t_s)
    v = np.diff(T[:, :3, 3], axis=0) / dt[:, None]
    w = so3.log(T[1:, :3, :3] @ np.swapaxes(T[:-1, :3, :3], -1, -2)) / dt[:, None]
    t_mid = t_s[:-1] + 0.5 * dt
    gap = np.diff(t_mid)[:, None]
    return EeRates(
        t_mid_s=t_mid,
        speed_mps=np.linalg.norm(v, axis=1),
        turn_rps=np.linalg.norm(w, axis=1),
        t_inner_s=t_s[1:-1],
        accel_mps2=np.linalg.norm(np.diff(v, axis=0) / gap, axis=1),
        angular_accel_rps2=np.linalg.norm(np.diff(w, axis=0) / gap, axis=1),
    )
