"""The extract stage's geometric steps against simulator ground truth (issue 8).

For every sim tool (`mftool sim tools --json`, 5 per function) and seed, renders a `mftool sim demo` at 15 fps
(cached under --cache), builds the steps' inputs from the log as the stage will get them (tool and target points
back-projected from frame 0's depth under /masks, the support from the table; the tool's motion from /gt/tool_pose
in place of the tracker; hand joints from /hand/keypoints), runs target_frame, evidence_curves, function_plan,
center_point, grasp_point and function_point, and prints per function the medians of |t_g error| and |t_f error|
(frames), the keypoint errors at t_0 and at the true t_f (cm) and the target frame's z error (deg) and origin
error (cm, against the centre of the target's true bounding box).

    .venv/bin/python bench/keyframes_gt.py [--seeds 0 1] [--size 320x180] [--cache /tmp/mftool-kf] [--json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from mftool.geometry import pinhole, se3
from mftool.geometry.target_frame import largest_cluster, target_frame
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.perception import keyframes, keypoints
from mftool.sim import assets


def load(path: Path) -> dict:
    """The steps' inputs and the truth from one demo log, in the estimated target frame."""
    with LogReader(path) as r:
        K = convert.intrinsics(r.read("/camera/calibration")[0].proto)
        depth = convert.depth_m(next(r.iter_messages("/camera/depth")).proto)
        masks = {m.proto.role: m.proto for m in r.read("/masks")}
        T_cam_tool = np.array([convert.from_pose(m.proto.pose) for m in r.read("/gt/tool_pose")])
        T_cam_target = convert.from_pose(r.read("/gt/target_pose")[0].proto.pose)
        kp = [m.proto for m in r.read("/gt/keypoints")]
        plan = r.read("/gt/function_plan")[0].proto.steps[0]
        scene = r.read("/gt/scene")[0].proto
        hands: dict[int, np.ndarray] = {}
        for m in r.iter_messages("/hand/keypoints"):
            if m.proto.handedness == "right":
                hands[m.proto.frame_index] = np.array([convert.from_vec3(v) for v in m.proto.joints])
    n = len(T_cam_tool)
    settings = json.loads(scene.settings_json)
    T_cam_table = np.array(settings["T_camera_from_table"])
    pts = {}
    for role, msg in masks.items():
        mask = np.frombuffer(msg.mask, dtype=np.uint8).reshape(msg.height, msg.width) > 0
        pts[role] = pinhole.depth_points(K, depth, mask)[0]
    pts["tool"] = largest_cluster(pts["tool"])  # flying pixels at the mask edge skew its bounding box
    T_cam_tf = target_frame(pts["target"], T_cam_table[:3, 2], support_point=T_cam_table[:3, 3])
    T_tf_cam = se3.inverse(T_cam_tf)
    M = T_tf_cam @ T_cam_tool @ se3.inverse(T_cam_tool[0]) @ T_cam_tf
    truth_kp = np.array(
        [[convert.from_vec3(getattr(k, f)) for f in ("p_func", "p_grasp", "p_center")] for k in kp]
    )
    target_model = assets.build(settings["target"], settings.get("shape_seed", 0))
    v = assets.render_mesh(target_model).vertices
    box_centre = se3.apply(T_cam_target, (v.min(axis=0) + v.max(axis=0)) / 2)
    return {
        "function": scene.function,
        "t_s": np.arange(n) / settings["fps"],
        "M": M,
        "tool0": se3.apply(T_tf_cam, pts["tool"]),
        "target": se3.apply(T_tf_cam, pts["target"]),
        "hands": [se3.apply(T_tf_cam, hands[i]) if i in hands else None for i in range(n)],
        "floor_m": float(se3.apply(T_tf_cam, T_cam_table[:3, 3])[2]),
        "truth_kp": se3.apply(T_tf_cam, truth_kp),  # (N, 3, 3) [func, grasp, center] in the target frame
        "t_g": plan.t_g,
        "t_f": plan.t_f,
        "z_err_deg": float(np.degrees(np.arccos(np.clip(T_cam_tf[:3, 2] @ T_cam_target[:3, 2], -1, 1)))),
        "origin_err_m": float(np.linalg.norm(T_cam_tf[:3, 3] - box_centre)),
    }


def evaluate(d: dict, *, hands: bool = True) -> dict:
    """Run the steps on one demo's inputs ``d`` (from :func:`load`) and measure them against its truth."""
    hand = d["hands"] if hands else [None] * len(d["hands"])
    ev = keyframes.evidence_curves(d["t_s"], d["M"], d["tool0"], d["target"], hand)
    step = keyframes.function_plan(ev, [d["function"]])[0]
    M, tool0 = d["M"], d["tool0"]
    centre = keypoints.center_point(tool0, up=(0, 0, 1), floor_m=d["floor_m"])
    grasp = keypoints.grasp_point(se3.apply(M[step.t_g], tool0), hand[step.t_g], t_g=step.t_g)
    func = keypoints.function_point(d["function"], se3.apply(M[step.t_f], tool0), d["target"])
    est = np.stack(
        [keypoints.carry(k.p, M, t) for k, t in ((func, step.t_f), (grasp, step.t_g), (centre, 0))], axis=1
    )
    err = np.linalg.norm(est - d["truth_kp"], axis=-1)  # (N, 3)
    return {
        "t_g_err": step.t_g - d["t_g"],
        "t_f_err": step.t_f - d["t_f"],
        "kp_t0_cm": 100 * err[0],
        "kp_tf_cm": 100 * err[d["t_f"]],
        "z_err_deg": d["z_err_deg"],
        "origin_err_cm": 100 * d["origin_err_m"],
    }


def render(function: str, tool: str, seed: int, size: str, cache: Path) -> Path:
    out = cache / f"{tool}_s{seed}.mcap"
    if not out.exists():
        cmd = [sys.executable, "-m", "mftool.cli.main", "sim", "demo", "--function", function, "--tool", tool]
        cmd += ["--seed", str(seed), "--fps", "15", "--size", size, "--particles", "0", "-o", str(out)]
        subprocess.run(cmd, check=True, capture_output=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--size", default="320x180")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/mftool-kf"))
    ap.add_argument("--tools", nargs="*", help="only these tools")
    ap.add_argument(
        "--no-hands", action="store_true", help="leave the hand joints out (t_g from motion alone)"
    )
    ap.add_argument(
        "--cached-only", action="store_true", help="skip demos not in --cache instead of rendering"
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    listing = subprocess.run(
        [sys.executable, "-m", "mftool.cli.main", "sim", "tools", "--json"], check=True, capture_output=True
    )
    tools = [(t["function"], t["name"]) for t in json.loads(listing.stdout)["tools"]]
    rows: dict[str, list[dict]] = defaultdict(list)
    for function, tool in tools:
        if args.tools and tool not in args.tools:
            continue
        for seed in args.seeds:
            if args.cached_only and not (args.cache / f"{tool}_s{seed}.mcap").exists():
                continue
            r = evaluate(load(render(function, tool, seed, args.size, args.cache)), hands=not args.no_hands)
            r["tool"], r["seed"] = tool, seed
            rows[function].append(r)
            if not args.json:
                kp0, kpf = r["kp_t0_cm"], r["kp_tf_cm"]
                print(
                    f"  {tool:17s} s{seed} t_g {r['t_g_err']:+3d} t_f {r['t_f_err']:+3d}  "
                    f"t0 [{kp0[0]:4.1f} {kp0[1]:4.1f} {kp0[2]:4.1f}] tf [{kpf[0]:4.1f} {kpf[1]:4.1f} {kpf[2]:4.1f}] "
                    f"z {r['z_err_deg']:4.1f} o {r['origin_err_cm']:4.1f}",
                    file=sys.stderr,
                )
    table = {}
    for function, rs in rows.items():
        kp0 = np.median([r["kp_t0_cm"] for r in rs], axis=0)
        kpf = np.median([r["kp_tf_cm"] for r in rs], axis=0)
        table[function] = {
            "demos": len(rs),
            "t_g_frames": float(np.median([abs(r["t_g_err"]) for r in rs])),
            "t_f_frames": float(np.median([abs(r["t_f_err"]) for r in rs])),
            "func_t0_cm": kp0[0], "grasp_t0_cm": kp0[1], "center_t0_cm": kp0[2],
            "func_tf_cm": kpf[0], "grasp_tf_cm": kpf[1], "center_tf_cm": kpf[2],
            "z_deg": float(np.median([r["z_err_deg"] for r in rs])),
            "origin_cm": float(np.median([r["origin_err_cm"] for r in rs])),
        }  # fmt: skip
    if args.json:
        print(json.dumps(table, indent=2, default=float))
        return
    cols = list(next(iter(table.values())))
    print("median per function (|t_g|, |t_f| in frames at 15 fps; keypoints p_func/p_grasp/p_center in cm)")
    print(f"{'function':9s}" + "".join(f"{c:>13s}" for c in cols))
    for function, row in table.items():
        print(f"{function:9s}" + "".join(f"{row[c]:13.2f}" for c in cols))


if __name__ == "__main__":
    main()
