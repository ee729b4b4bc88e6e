"""Synthetic inputs for the align stage's tests: a bowl's points, a mug-like tool at rest beside it, and a
pouring keyframe for it (every length in metres, target frame, z up)."""

from __future__ import annotations

import dataclasses

import numpy as np

from mftool.geometry import se3, so3
from mftool.stages.align import AlignInputs, initial_frame

BOWL_R = 0.055


def bowl_points(n: int = 192) -> np.ndarray:
    """(P, 3) a bowl of radius BOWL_R: its wall from z -0.025 to 0.028 and its floor."""
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    wall = [
        np.stack([BOWL_R * np.cos(a), BOWL_R * np.sin(a), np.full(n, z)], axis=1) for z in (-0.02, 0.0, 0.028)
    ]
    r = np.linspace(0.0, BOWL_R - 0.005, 5)
    floor = np.array([[ri * np.cos(ai), ri * np.sin(ai), -0.025] for ri in r for ai in a[::4]])
    return np.concatenate([*wall, floor])


def box_points(hx: float = 0.14, hy: float = 0.09, top: float = 0.03) -> np.ndarray:
    """(P, 3) the top face and sides of a box centred on the axis (a board)."""
    x, y = np.meshgrid(np.linspace(-hx, hx, 29), np.linspace(-hy, hy, 19))
    face = np.stack([x.ravel(), y.ravel(), np.full(x.size, top)], axis=1)
    side = face.copy()
    side[:, 2] = -top
    return np.concatenate([face, side[np.abs(side[:, 0]) > hx - 1e-9]])


def mug_at_rest(xy: tuple[float, float] = (0.2, 0.0)) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """K_R^0 (q_func, q_grasp, q_center) and the points (P, 3) of a mug (radius 4 cm, 10 cm tall, standing
    at ``xy`` on the table at z -0.025, its lip toward the target at -x, its handle at +x)."""
    x0, y0 = xy
    a = np.linspace(0.0, 2 * np.pi, 36, endpoint=False)
    z = np.linspace(-0.025, 0.075, 11)
    body = np.array([[x0 + 0.04 * np.cos(ai), y0 + 0.04 * np.sin(ai), zi] for zi in z for ai in a])
    handle = np.array([[x0 + 0.06, y0, zi] for zi in np.linspace(0.0, 0.05, 6)])
    keypoints = {
        "q_func": np.array([x0 - 0.04, y0, 0.075]),
        "q_grasp": np.array([x0 + 0.06, y0, 0.025]),
        "q_center": np.array([x0 + 0.01, y0, 0.025]),
    }
    return keypoints, np.concatenate([body, handle])


def pour_motion() -> np.ndarray:
    """T (4, 4): the mug of :func:`mug_at_rest` tipped 110 degrees about +y (lowering its lip) and carried so
    its lip is 3 cm over the bowl's rim, near the bowl's axis."""
    kp, _ = mug_at_rest()
    R = so3.exp(np.array([0.0, -np.radians(110.0), 0.0]))
    q = kp["q_func"]
    return se3.make(R, np.array([0.01, 0.0, 0.058]) - R @ q)


def pour_inputs(**changes) -> AlignInputs:
    """AlignInputs for pouring with the mug into the bowl, the demo's keyframe being the mug itself at
    :func:`pour_motion` (so the right answer is that motion); ``changes`` replace fields."""
    kp, tool = mug_at_rest()
    pi0 = initial_frame(kp["q_func"], kp["q_grasp"], kp["q_center"], tool)
    inputs = AlignInputs(
        function="pour",
        t_f=40,
        **kp,
        pi_demo=pi0.transformed(pour_motion()),
        pi_demo0=pi0,
        tool_points=tool,
        target_points=bowl_points(),
        K=np.array([[300.0, 0.0, 160.0], [0.0, 300.0, 90.0], [0.0, 0.0, 1.0]]),
        image_size=(320, 180),
        T_cam_from_target=se3.make(np.eye(3), np.array([0.0, 0.0, 0.6])),
    )
    return dataclasses.replace(inputs, **changes)
