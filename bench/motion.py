"""Human-demo motion figures per function, next to the real careful pour (issue 7's "human motion" row).

For each function's demo tool and default target and each seed: the tool's peak speed (m/s, its centre,
from frame to frame at the real recording's 7.5 fps), its largest tilt from the start orientation (the angle
between its up axes, degrees) and tilt rate (deg/s), the duration and frame count at 7.5 fps, the grasp
frame t_g, whether the second hand steadies the target, and the share of the tool's visible pixels that the
hands hide at t_g (the frame rendered with and without the hands, 640x360, from the camera
``--camera``: ``demo`` the current mftool.sim.camera.demo_camera, ``real`` one placed like the real
recording's, 0.43 m above the table, 67 degrees from its normal, the workspace 0.6 m away).

    PYTHONPATH=$PWD python bench/motion.py [--seeds 0 1 2 3] [--camera real]
"""

from __future__ import annotations

import argparse

import numpy as np

from mftool.geometry import pinhole, se3
from mftool.sim import assets, camera, skin
from mftool.sim.demo import DemoConfig, plan_demo
from mftool.sim.render import Table, render

FPS = 7.5
REAL = "real pour: peak 0.11 m/s, tilt 66 deg at up to 35 deg/s, 54 frames (7.2 s), t_g 16, hand hides 2-3 %"


def real_camera() -> np.ndarray:
    """T_table_from_cam (4, 4) placed like the real recording's: 0.43 m above the table, its axis 67
    degrees from the table normal, the workspace centre (0, 0.08, 0) 0.6 m away."""
    d = np.array([0.0, np.sin(np.deg2rad(67.0)), -np.cos(np.deg2rad(67.0))])
    eye = np.array([0.0, 0.08 - np.sqrt(0.6**2 - 0.43**2), 0.43])
    return camera.look_at(eye, eye + d)


def figures(function: str, seed: int, T_world_from_cam: np.ndarray, size=(640, 360)) -> dict:
    """The motion and occlusion figures of one demo (see the module docstring)."""
    entry = next(
        e for e in assets.catalog() if e.function == function and e.role == "tool" and e.level == "demo"
    )
    config = DemoConfig(
        function=function, tool=entry.name, target=entry.default_target, seed=seed, fps=FPS, particles=0
    )
    plan = plan_demo(config)
    T = plan.T_tool
    speed = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1) * FPS
    # As the real figure was measured: the tool centre's image motion (px/frame) turned into m/s at its depth.
    K_real = camera.intrinsics(1280, 720)
    centre_cam = se3.apply(se3.inverse(T_world_from_cam), T[:, :3, 3])
    px = np.linalg.norm(np.diff(pinhole.project(K_real, centre_cam), axis=0), axis=1)
    image_speed = px * centre_cam[1:, 2] / K_real[0, 0] * FPS
    upto = plan.keyframes["t_f"] + 1
    cos = np.clip(T[:, :3, 2] @ T[0, :3, 2], -1.0, 1.0)
    tilt = np.degrees(np.arccos(cos))
    g = plan.keyframes["t_g"]
    K = camera.intrinsics(*size)
    base = [(assets.render_mesh(plan.tool), T[g]), (assets.render_mesh(plan.target), plan.T_target)]
    base.append((skin.torso_mesh(plan.T_body), np.eye(4)))
    hands = [(h.pose(g).mesh, np.eye(4)) for h in plan.hands]
    bare = render(base, K, T_world_from_cam, *size, table=Table()).instance == 0
    held = render(base + hands, K, T_world_from_cam, *size, table=Table()).instance == 0
    in_view = [
        np.mean([(0 <= u < size[0]) and (0 <= v < size[1]) for u, v in uv])
        for uv in (
            pinhole.project(K, se3.apply(se3.inverse(T_world_from_cam), h.pose(i).joints))
            for h in plan.hands[:1]
            for i in range(len(T))
        )
    ]
    return {
        "speed_mps": float(speed.max()),
        "work_mps": float(speed[:upto].max()),
        "image_mps": float(image_speed[:upto].max()),
        "tilt_deg": float(tilt.max()),
        "tilt_dps": float((np.abs(np.diff(tilt)) * FPS).max()),
        "work_dps": float((np.abs(np.diff(tilt[:upto])) * FPS).max()),
        "frames": len(T),
        "duration_s": len(T) / FPS,
        "t_g": g,
        "hands": len(plan.hands),
        "hidden": float(1.0 - held.sum() / max(bare.sum(), 1)),
        "hand_in_view": float(np.mean(np.array(in_view) == 1.0)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--functions", nargs="+", default=list(assets.FUNCTIONS))
    parser.add_argument("--camera", choices=("demo", "real"), default="real")
    args = parser.parse_args()
    T_cam = real_camera() if args.camera == "real" else camera.demo_camera()
    print(REAL)
    print(
        "m/s: the tool centre's peak speed over the whole demo, up to t_f, and up to t_f in the image (as the"
    )
    print(
        "real figure was measured); tilt (deg) and its rate (deg/s; over the demo and up to t_f); hidden: the tool's pixels the hands hide at t_g"
    )
    print(
        f"{'function':8} {'seed':>4} {'m/s':>5} {'to t_f':>6} {'image':>5} {'tilt':>5} {'deg/s':>5} {'to t_f':>6} {'s':>5}"
        f" {'frames':>6} {'t_g':>4} {'hands':>5} {'hidden':>6} {'hand in view':>12}"
    )
    for function in args.functions:
        for seed in args.seeds:
            r = figures(function, seed, T_cam)
            print(
                f"{function:8} {seed:4d} {r['speed_mps']:5.2f} {r['work_mps']:6.2f} {r['image_mps']:5.2f}"
                f" {r['tilt_deg']:5.0f} {r['tilt_dps']:5.0f} {r['work_dps']:6.0f}"
                f" {r['duration_s']:5.1f} {r['frames']:6d} {r['t_g']:4d} {r['hands']:5d} {r['hidden']:6.1%}"
                f" {r['hand_in_view']:12.0%}"
            )


if __name__ == "__main__":
    main()
