"""Tool tracking benchmark (issue 8): mftool.perception.track.ToolTracker on `mftool sim demo` logs and on real
recordings.

For each demo log (generated into ``--cache`` when missing: each function x ``--tools`` x ``--seeds``, sensor
depth noise as by default) the tracker starts from the /masks frame-0 tool mask and gets, per frame, an
``exclude`` mask drawn from /hand/keypoints (thick lines along the bones, ``--no-exclude`` for none: the bench's
own stand-in for mftool.perception.hands) and the joints of the hand nearest the tool's last pose as ``hand``
(``--no-hand`` for none). ``--step N`` tracks every N-th frame only (quicker while developing). Printed per demo, against /gt/tool_pose (T_cam_from_tool per frame;
the truth's motion is M_gt(t) = T(t) T(0)^-1):

- rotation error: the angle between M's and M_gt's rotations, median and 95th percentile (degrees);
- translation error: |M c - M_gt c| for c the centroid of the tracker's frame-0 tool points (cm; the
  translation of M itself depends on where the camera's origin lies, a point on the tool does not);
- frames bridged, and tracking ms per frame (update + finish, decoding excluded).

A log without /gt (a real recording imported with `mftool import folder`) prints tracked/bridged counts; with
``--render DIR`` it writes a few frames with the tracked mask overlaid.

    PYTHONPATH=$PWD python bench/track.py [--functions pour cut ...] [--tools 2] [--seeds 0] \
        [--size 640x360] [--fps 15] [--cache /tmp/mftool-bench-track] [--json]
    PYTHONPATH=$PWD python bench/track.py --log wipe_demo.mcap --render /tmp/wipe
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from mftool.functions import FUNCTIONS
from mftool.geometry import se3, so3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.perception.hands import hand_distance
from mftool.perception.track import ToolTracker, TrackConfig

#: The 21 MediaPipe hand joints' bones.
BONES = [(0, 1), (1, 2), (2, 3), (3, 4), (0, 5), (5, 6), (6, 7), (7, 8), (5, 9), (9, 10), (10, 11), (11, 12)]
BONES += [(9, 13), (13, 14), (14, 15), (15, 16), (13, 17), (0, 17), (17, 18), (18, 19), (19, 20)]
#: Half the thickness of a finger drawn into the exclude mask (m), and the palm's.
FINGER_RADIUS_M = 0.012
#: Tools per function, in the order --tools takes them: the demo tool, then a category tool.
TOOLS = {
    "pour": ("mug", "bottle", "teapot"),
    "cut": ("knife", "cleaver", "pizza_cutter"),
    "scoop": ("spoon", "ladle", "scoop"),
    "brush": ("brush", "sponge", "pastry_brush"),
    "pound": ("hammer", "mallet", "stone"),
}


def hand_exclude(K: np.ndarray, hands: list, shape: tuple[int, int]) -> np.ndarray | None:
    """Thick lines along the bones of each hand's keypoints (pixels + joint depths) as an (H, W) bool mask."""
    if not hands:
        return None
    img = np.zeros(shape, np.uint8)
    for msg in hands:
        uv = np.array(msg.pixels, float).reshape(-1, 2)
        z = np.array([j.z for j in msg.joints])
        r = int(np.clip(K[0, 0] * FINGER_RADIUS_M / max(float(np.median(z)), 0.1), 2, 60))
        for a, b in BONES:
            cv2.line(img, tuple(np.round(uv[a]).astype(int)), tuple(np.round(uv[b]).astype(int)), 1, 2 * r)
        palm = np.round(uv[[0, 1, 5, 9, 13, 17]]).astype(np.int32)
        cv2.fillConvexPoly(img, cv2.convexHull(palm), 1)
    return img.astype(bool)


def iter_frames(path: Path):
    """(index, K, rgb, depth_m, hand messages, T_cam_from_tool or None) per frame; frame 0 also gets the
    masks: yields a dict first with 'tool'/'target' masks."""
    with LogReader(path) as reader:
        masks = {
            m.proto.role: np.frombuffer(m.proto.mask, np.uint8).reshape(m.proto.height, m.proto.width) > 0
            for m in reader.iter_messages("/masks")
        }
        yield masks
        hands: dict[int, list] = {}
        for m in reader.iter_messages("/hand/keypoints"):
            hands.setdefault(m.proto.frame_index, []).append(m.proto)
        gt = [convert.from_pose(m.proto.pose) for m in reader.iter_messages("/gt/tool_pose")]
        K = convert.intrinsics(next(reader.iter_messages("/camera/calibration")).proto)
        rgb, i = None, 0
        for m in reader.iter_messages(["/camera/color", "/camera/depth"]):
            if m.topic == "/camera/color":
                rgb = convert.decode_image(m.proto)
            else:
                depth = convert.depth_m(m.proto)
                yield i, K, rgb, depth, hands.get(i, []), (gt[i] if i < len(gt) else None)
                i += 1


def nearest_hand(hands: list, tool_points: np.ndarray) -> np.ndarray | None:
    """The joints (21, 3) of the hand message whose joints come nearest ``tool_points`` (N, 3), or None."""
    best, best_d = None, np.inf
    for msg in hands:
        j = np.array([[p.x, p.y, p.z] for p in msg.joints], float)
        d = hand_distance(j, tool_points)
        if d < best_d:
            best, best_d = j, d
    return best


def run_log(
    path: Path,
    *,
    exclude: bool = True,
    hand: bool = True,
    step: int = 1,
    render: Path | None = None,
    config: TrackConfig | None = None,
) -> dict:
    """Track the tool through one log (every ``step``-th frame); returns the figures (see the module
    docstring)."""
    frames = iter_frames(path)
    masks = next(frames)
    tracker, gts, t_track, overlays = None, [], 0.0, {}
    for i, K, rgb, depth, hands, T_gt in frames:
        if i % step:
            continue
        excl = hand_exclude(K, hands, depth.shape) if exclude else None
        joints = None
        if hand and tracker is not None:  # the hand nearest the tool where it was last seen
            joints = nearest_hand(hands, se3.apply(tracker.last_pose, tracker.model_points[::8]))
        t0 = time.perf_counter()
        if tracker is None:
            tracker = ToolTracker(K, rgb, depth, masks["tool"], config or TrackConfig())
        else:
            tracker.update(rgb, depth, excl, hand=joints)
        t_track += time.perf_counter() - t0
        gts.append(T_gt)
        if render is not None:
            overlays[i] = rgb
    t0 = time.perf_counter()
    steps = tracker.finish()
    t_track += time.perf_counter() - t0
    n = len(steps)
    out = {
        "log": path.name,
        "hand": hand,
        "frames": n,
        "tracked": sum(s.status == "tracked" for s in steps),
        "bridged": sum(s.status == "bridged" for s in steps),
        "ms_per_frame": round(1000 * t_track / n, 1),
        "model_points": len(tracker.model_points),
    }
    if gts[0] is not None:
        c = tracker.model_points.mean(axis=0)
        M_gt = np.array([T @ se3.inverse(gts[0]) for T in gts])
        M = np.array([s.M for s in steps])
        rot = np.degrees(so3.angle(M[:, :3, :3], M_gt[:, :3, :3]))
        trans = np.linalg.norm(se3.apply(M, c) - se3.apply(M_gt, c), axis=-1)
        out |= {
            "rot_median_deg": round(float(np.median(rot)), 2),
            "rot_p95_deg": round(float(np.percentile(rot, 95)), 2),
            "rot_max_deg": round(float(rot.max()), 1),
            "trans_median_cm": round(100 * float(np.median(trans)), 2),
            "trans_p95_cm": round(100 * float(np.percentile(trans, 95)), 2),
            "worst_frame": int(np.argmax(rot)),
        }
    if render is not None:
        render.mkdir(parents=True, exist_ok=True)
        for s in steps[:: max(1, n // 8)]:
            img = cv2.cvtColor(overlays[s.frame_index * step], cv2.COLOR_RGB2BGR)
            colour = np.array((0, 200, 0) if s.status != "bridged" else (0, 0, 255), np.uint8)
            img[s.mask] = (0.5 * img[s.mask] + 0.5 * colour).astype(np.uint8)
            cv2.putText(
                img,
                f"{s.frame_index * step} {s.status} {s.note.split(';')[0][:40]}",
                (10, 25),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.7,
                (255, 255, 255),
                2,
            )
            cv2.imwrite(str(render / f"{path.stem}_{s.frame_index * step:04d}.jpg"), img)
    return out


def make_demo(cache: Path, function: str, tool: str, seed: int, size: str, fps: float, preset: str) -> Path:
    """The demo log, generated with `mftool sim demo` when not in ``cache``."""
    out = cache / f"{function}_{tool}_{seed}_{size}_{fps:g}.mcap"
    if not out.exists():
        cache.mkdir(parents=True, exist_ok=True)
        cmd = [
            sys.executable,
            "-m",
            "mftool.cli.main",
            "sim",
            "demo",
            "--function",
            function,
            "--tool",
            tool,
            "--seed",
            str(seed),
            "--fps",
            str(fps),
            "--preset",
            preset,
            "--size",
            size,
            "--particles",
            "0",
            "-o",
            str(out),
        ]
        subprocess.run(cmd, check=True)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--log", nargs="*", type=Path, help="track these logs instead of generated demos")
    parser.add_argument("--functions", nargs="*", default=list(FUNCTIONS))
    parser.add_argument("--tools", type=int, default=2, help="tools per function (default 2)")
    parser.add_argument("--seeds", nargs="*", type=int, default=[0])
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--fps", type=float, default=15.0)
    parser.add_argument("--preset", default="kinect-720p")
    parser.add_argument("--cache", type=Path, default=Path("/tmp/mftool-bench-track"))
    parser.add_argument("--no-exclude", action="store_true", help="no hand mask")
    parser.add_argument("--no-hand", action="store_true", help="no hand joints for the tracker")
    parser.add_argument("--step", type=int, default=1, help="track every STEP-th frame (faster, coarser)")
    parser.add_argument("--render", type=Path, help="write overlay frames here")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    logs = args.log or [
        make_demo(args.cache, f, tool, seed, args.size, args.fps, args.preset)
        for f in args.functions
        for tool in TOOLS[f][: args.tools]
        for seed in args.seeds
    ]
    rows = [
        run_log(p, exclude=not args.no_exclude, hand=not args.no_hand, step=args.step, render=args.render)
        for p in logs
    ]
    if args.json:
        json.dump(rows, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    for r in rows:
        print(json.dumps(r))
    sim = [r for r in rows if "rot_median_deg" in r]
    if sim:
        print(
            f"median over {len(sim)} demos: rot median {np.median([r['rot_median_deg'] for r in sim]):.2f} deg, "
            f"rot p95 {np.median([r['rot_p95_deg'] for r in sim]):.2f} deg, "
            f"trans median {np.median([r['trans_median_cm'] for r in sim]):.2f} cm, "
            f"worst rot p95 {max(r['rot_p95_deg'] for r in sim):.1f} deg"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
