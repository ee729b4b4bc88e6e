"""Realism benchmark: a simulated demo measured like the real Azure Kinect pour recording of issue 7.

Writes ``mftool sim demo`` twice into a temporary folder, as asked and with ``--clean-depth`` (a demo is
deterministic, so both show the same frames), renders the tool and the target alone at their /gt poses (their
full silhouettes; a pixel shows the tool where the tool-only depth meets the clean depth) and prints one row
per figure of the issue's side-by-side table: the real recording's figure, the demo's, their ratio (to the
middle of the real range) and whether the demo is within 30 % (inside the real range widened by 30 % either
side, or within an absolute slack for figures near zero). Pixel sizes (the 3 px erosion, the 5 px ring, the
table patch) are those of the real 1280x720 recording, scaled with the image width.

- tracker: Shi-Tomasi corners in frame 0's /masks tool mask, pyramidal Lucas-Kanade with a forward-backward
  check, lifted by depth and filtered by a RANSAC Kabsch fit to frame 0; a point counts while the tracker
  keeps it and it stays on the tool's visible pixels; "lost" is the first frame with fewer than 10 points;
- depth holes inside the tool and the target (visible mask eroded 3 px), in the 5 px ring just outside the
  tool's visible outline (pixels where something was hit), over all frames;
- the table: a 100 px square of the table top seen in every frame, nearest 0.54 m: plane-fit residual, the
  correlation of horizontally and vertically neighbouring residuals, per-pixel temporal std, the patch mean's
  std and range (medians over stretches as long as the real recording, 7.2 s), holes; holes on all the table
  in range and view, 8 px or more from anything standing on it; and the whole image's invalid share;
- motion from /gt/tool_pose, the time to the grasp keyframe (/gt/function_plan t_g; its share of the frames
  is printed without a real figure, as it depends on where a recording stops: the real one soon after its
  pour, a demo once the tool is back and the hand has withdrawn), hand cover at the grasp, camera from
  /gt/scene;
- the hand detector rate through ``bench/hands.py`` in a MediaPipe venv, when both exist: the share of the
  frames with the right hand fully in view in which MediaPipe finds it (the real 52 of 54 is of all frames).

    .venv/bin/python bench/realism.py [--function pour] [--tool mug] [--size 1280x720] [--fps 7.5] [--seed 0]
        [--particles 0] [--mediapipe-venv .venv-mediapipe] [--json] [-- EXTRA `sim demo` OPTIONS]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from mftool.geometry import pinhole, se3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.sim import assets, noise
from mftool.sim.render import render

ROOT = Path(__file__).resolve().parents[1]
REAL_WIDTH_PX = 1280
MIN_TRACKED = 10


@dataclass(frozen=True)
class Real:
    """A real-recording figure: its range [lo, hi] (lo == hi for one value; None: not a number, e.g. never
    lost) and the absolute slack for a figure near zero."""

    lo: float | None
    hi: float | None
    unit: str
    atol: float = 0.0


#: The real recording's length (54 frames at about 7.5 fps), the stretch its temporal figures were taken over.
REAL_DURATION_S = 54 / 7.5
# The real Azure Kinect tabletop pour (1280x720, 54 frames at about 7.5 fps): the issue 7 table and
# /work/shared/notes/sim.md, "The same real pour recording next to `mftool sim demo`" (measured Dec 2026).
REAL = {
    "frames": Real(54, 54, ""),  # issue 7: "54 frames at about 7.5 fps"
    "tracker: points kept through all frames": Real(
        61, 77, ""
    ),  # notes: "keeps 61-77 points ... all 53 frames"
    "tracker: lost at frame": Real(None, None, ""),  # notes: never lost
    "tool distance": Real(0.63, 0.63, "m"),  # notes: "tool at 0.63 m, about 108x120 px"
    "tool mask, frame 0": Real(9800, 9800, "px"),  # notes: "9,800 px of mask"
    "tool holes (mask eroded 3 px)": Real(0.1, 0.1, "%", atol=0.2),  # issue table and notes: 0.1 %
    "holes in a 5 px ring outside the tool": Real(12.5, 12.5, "%"),  # issue table and notes: 12.5 %
    "target holes (mask eroded 3 px)": Real(2.7, 2.7, "%"),  # notes: "2.7 % on the bowl"
    "table distance (patch)": Real(0.54, 0.54, "m"),  # notes: "Table depth noise at 0.54 m"
    "table plane-fit residual": Real(1.6, 1.8, "mm"),  # issue table and notes
    "table neighbour correlation": Real(0.95, 0.95, ""),  # issue table and notes
    "table per-pixel temporal std": Real(2.2, 2.6, "mm"),  # issue table and notes
    "table patch drift std": Real(1.5, 2.0, "mm"),  # issue table and notes
    "table patch drift range": Real(5.0, 7.0, "mm"),  # notes: "range 5-7 mm"
    "table holes (patch)": Real(
        0.0, 0.0, "%", atol=0.1
    ),  # notes: "Every table pixel is valid in every frame"
    "table holes (all of it in range)": Real(0.0, 0.0, "%", atol=0.1),  # notes, as above
    "whole-image invalid": Real(42.0, 46.0, "%"),  # notes: "42-46 % of depth pixels are 0 per frame"
    # The real recording ends soon after its pour: its speeds compare with the demo's up to t_f.
    "fastest tool speed, to t_f": Real(0.11, 0.11, "m/s"),  # issue table and notes
    "max tilt": Real(66.0, 66.0, "deg"),  # issue table and notes
    "max tilt rate, to t_f": Real(35.0, 35.0, "deg/s"),  # notes: "4.6 degrees per frame (35 degrees/s)"
    # notes: "The grasp is at frame 16 of 54" at about 7.5 fps. The share of frames before it depends on where a
    # recording stops (the real one soon after its pour, a demo once the tool is back and the hand away), so
    # the time to the grasp is what compares; the share is printed beside it.
    "time to the grasp": Real(16 / 7.5, 16 / 7.5, "s"),
    "hand cover of the tool at the grasp": Real(2.0, 3.0, "%"),  # issue table and notes
    "camera distance from the table plane": Real(0.43, 0.43, "m"),  # issue table and notes
    "camera axis from the table normal": Real(67.0, 67.0, "deg"),  # issue table and notes
    "hand detector rate": Real(100 * 52 / 54, 100 * 52 / 54, "%"),  # issue table: 52 of 54 frames
}


@dataclass(frozen=True)
class Video:
    """What the bench reads of a demo pair: colour (N, H, W, 3) uint8, noisy and clean depth (N, H, W) uint16
    mm, frame times (N,) s, K (3, 3), T_cam_from_tool (N, 4, 4), T_cam_from_target (N, 4, 4), frame 0's tool
    mask (H, W) bool, the grasp and function keyframes, the /gt/scene message and its settings."""

    rgb: np.ndarray
    depth_mm: np.ndarray
    clean_mm: np.ndarray
    t_s: np.ndarray
    K: np.ndarray
    T_tool: np.ndarray
    T_target: np.ndarray
    tool_mask0: np.ndarray
    t_g: int
    t_f: int
    scene: object
    settings: dict


def write_demos(folder: Path, args: argparse.Namespace) -> tuple[Path, Path]:
    """The demo log and its clean-depth twin, written by the CLI."""
    paths = folder / "demo.mcap", folder / "clean.mcap"
    base = [sys.executable, "-m", "mftool.cli.main", "sim", "demo", "--function", args.function]
    base += ["--tool", args.tool, "--size", args.size, "--fps", str(args.fps), "--seed", str(args.seed)]
    if args.particles is not None:
        base += ["--particles", str(args.particles)]
    base += args.extra
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    for path, extra in zip(paths, ([], ["--clean-depth"]), strict=True):
        subprocess.run([*base, *extra, "-o", str(path)], check=True, env=env, stdout=subprocess.DEVNULL)
    return paths


def read_video(path: Path, clean_path: Path) -> Video:
    with LogReader(path) as r:
        rgb = np.stack([convert.decode_image(m.proto) for m in r.iter_messages("/camera/color")])
        depth = [(m.log_time_ns, convert.decode_image(m.proto)) for m in r.iter_messages("/camera/depth")]
        K = convert.intrinsics(r.read("/camera/calibration")[0].proto)
        T_tool = np.stack([convert.from_pose(m.proto.pose) for m in r.iter_messages("/gt/tool_pose")])
        T_target = np.stack([convert.from_pose(m.proto.pose) for m in r.iter_messages("/gt/target_pose")])
        tool = next(m.proto for m in r.iter_messages("/masks") if m.proto.role == "tool")
        mask = np.frombuffer(tool.mask, np.uint8).reshape(tool.height, tool.width) > 0
        step = r.read("/gt/function_plan")[0].proto.steps[0]
        scene = r.read("/gt/scene")[0].proto
    with LogReader(clean_path) as r:
        clean = np.stack([convert.decode_image(m.proto) for m in r.iter_messages("/camera/depth")])
    return Video(
        rgb=rgb,
        depth_mm=np.stack([d for _, d in depth]),
        clean_mm=clean,
        t_s=np.array([t for t, _ in depth], float) * 1e-9,
        K=K,
        T_tool=T_tool,
        T_target=T_target,
        tool_mask0=mask,
        t_g=int(step.t_g),
        t_f=int(step.t_f),
        scene=scene,
        settings=json.loads(scene.settings_json),
    )


def alone_mm(
    model: assets.ObjectModel, T_cam: np.ndarray, K: np.ndarray, shape: tuple[int, int]
) -> np.ndarray:
    """Depth (H, W) uint16 mm of ``model`` rendered alone at ``T_cam`` (4, 4) in the camera frame."""
    frame = render([(assets.render_mesh(model), T_cam)], K, np.eye(4), shape[1], shape[0])
    return noise.clean_depth(frame.depth_m)


def _disk(radius_px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius_px + 1, 2 * radius_px + 1))


def _pct(mask: np.ndarray) -> float:
    return 100.0 * float(mask.mean()) if mask.size else math.nan


def _kabsch(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """T (4, 4) minimising |T a - b| for points a, b (N, 3)."""
    ca, cb = a.mean(0), b.mean(0)
    U, _, Vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return se3.make(R, cb - R @ ca)


def _ransac_inliers(
    a: np.ndarray, b: np.ndarray, rng: np.random.Generator, tol_m: float = 0.01
) -> np.ndarray:
    """Inliers (N,) bool of the best rigid fit of a -> b (N, 3) over 100 three-point samples, refitted."""
    best = np.zeros(len(a), bool)
    for _ in range(100):
        idx = rng.choice(len(a), 3, replace=False)
        inl = np.linalg.norm(se3.apply(_kabsch(a[idx], b[idx]), a) - b, axis=1) < tol_m
        if inl.sum() > best.sum():
            best = inl
    if best.sum() >= 3:
        best = np.linalg.norm(se3.apply(_kabsch(a[best], b[best]), a) - b, axis=1) < tol_m
    return best


def _lift(K: np.ndarray, depth_mm: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Camera-frame points (N, 3) at pixels ``uv`` (N, 2); z = 0 where the depth is invalid."""
    h, w = depth_mm.shape
    iu = np.clip(np.round(uv[:, 0]).astype(int), 0, w - 1)
    iv = np.clip(np.round(uv[:, 1]).astype(int), 0, h - 1)
    return pinhole.backproject(K, uv, depth_mm[iv, iu] / 1000.0)


def track(video: Video, visible: np.ndarray) -> tuple[int, np.ndarray]:
    """(points found in frame 0, points still kept on the tool in each frame (N,)) of a Shi-Tomasi +
    pyramidal LK tracker lifted by depth (RANSAC Kabsch)."""
    gray = [cv2.cvtColor(c, cv2.COLOR_RGB2GRAY) for c in video.rgb]
    corners = cv2.goodFeaturesToTrack(
        gray[0], 200, 0.01, 5, mask=video.tool_mask0.astype(np.uint8), blockSize=7
    )
    if corners is None:
        return 0, np.zeros(len(gray), int)
    uv = corners.reshape(-1, 2).astype(np.float32)
    p0 = _lift(video.K, video.depth_mm[0], uv)
    alive = p0[:, 2] > 0
    lk = {
        "winSize": (21, 21),
        "maxLevel": 3,
        "criteria": (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01),
    }
    rng = np.random.default_rng(0)
    on_tool = np.stack([cv2.dilate(m.astype(np.uint8), _disk(2)) > 0 for m in visible])
    kept = [int(alive.sum())]
    h, w = gray[0].shape
    for i in range(1, len(gray)):
        nxt, st, _ = cv2.calcOpticalFlowPyrLK(gray[i - 1], gray[i], uv, None, **lk)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(gray[i], gray[i - 1], nxt, None, **lk)
        ok = (st[:, 0] == 1) & (st2[:, 0] == 1) & (np.linalg.norm(back - uv, axis=1) < 1.0)
        ok &= (nxt[:, 0] >= 0) & (nxt[:, 0] < w) & (nxt[:, 1] >= 0) & (nxt[:, 1] < h)
        alive &= ok
        uv = nxt
        p = _lift(video.K, video.depth_mm[i], uv)
        judged = alive & (p[:, 2] > 0)
        if judged.sum() >= 3:
            inl = _ransac_inliers(p0[judged], p[judged], rng)
            alive[np.flatnonzero(judged)[~inl]] = False
        iu = np.clip(np.round(uv[:, 0]).astype(int), 0, w - 1)
        iv = np.clip(np.round(uv[:, 1]).astype(int), 0, h - 1)
        alive &= on_tool[i, iv, iu]
        kept.append(int(alive.sum()))
    return len(p0), np.array(kept)


def table_plane_mm(video: Video, shape: tuple[int, int]) -> np.ndarray:
    """Depth (H, W) mm of the table plane z = 0 (of T_camera_from_table) along each pixel's ray; 0 behind."""
    T = np.array(video.settings["T_camera_from_table"])
    n, p = T[:3, 2], T[:3, 3]
    h, w = shape
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    rays = np.stack(
        [(u - video.K[0, 2]) / video.K[0, 0], (v - video.K[1, 2]) / video.K[1, 1], np.ones((h, w))], -1
    )
    with np.errstate(divide="ignore"):
        z = (n @ p) / (rays @ n)
    return np.where(z > 0, z * 1000.0, 0.0)


def table_patch(always: np.ndarray, plane_mm: np.ndarray, side_px: int, z_mm: float) -> tuple[slice, slice]:
    """The ``side_px`` square inside ``always`` (H, W) bool whose centre's plane depth is nearest ``z_mm``."""
    inside = cv2.erode(always.astype(np.uint8), np.ones((side_px + 1, side_px + 1), np.uint8)) > 0
    if not inside.any():
        raise SystemExit(f"no {side_px} px square of table is seen in every frame")
    cost = np.where(inside, np.abs(plane_mm - z_mm), np.inf)
    r, c = np.unravel_index(np.argmin(cost), cost.shape)
    half = side_px // 2
    return slice(r - half, r - half + side_px), slice(c - half, c - half + side_px)


def table_figures(d: np.ndarray, window: int) -> dict[str, float]:
    """Plane residual, neighbour correlation, temporal std, drift of a depth patch (N, S, S) mm, 0 invalid;
    the temporal figures are medians over consecutive ``window``-frame stretches (the real recording's
    length: a slow drift's range grows with the time it is watched)."""
    n, s, _ = d.shape
    v, u = np.mgrid[0:s, 0:s].astype(float)
    A = np.stack([u.ravel(), v.ravel(), np.ones(s * s)], 1)
    res, corr = [], []
    for frame in d.astype(float):
        ok = frame.ravel() > 0
        coef, *_ = np.linalg.lstsq(A[ok], 1.0 / frame.ravel()[ok], rcond=None)
        r = np.where(frame > 0, frame - 1.0 / (A @ coef).reshape(s, s), np.nan)
        res.append(np.nanstd(r))
        pairs = [(r[:, :-1], r[:, 1:]), (r[:-1], r[1:])]
        for a, b in pairs:
            both = np.isfinite(a) & np.isfinite(b)
            corr.append(np.corrcoef(a[both], b[both])[0, 1])
    valid = d > 0
    dd = np.where(valid, d.astype(float), np.nan)
    mean = np.nanmean(dd.reshape(n, -1), axis=1)
    spans = [slice(a, a + window) for a in range(0, max(1, n - window + 1), window)]
    return {
        "table distance (patch)": float(np.nanmedian(dd)) / 1000.0,
        "table plane-fit residual": float(np.median(res)),
        "table neighbour correlation": float(np.median(corr)),
        "table per-pixel temporal std": float(np.median([np.nanmedian(np.nanstd(dd[w], 0)) for w in spans])),
        "table patch drift std": float(np.median([np.std(mean[w]) for w in spans])),
        "table patch drift range": float(np.median([np.ptp(mean[w]) for w in spans])),
        "table holes (patch)": _pct(~valid),
    }


def motion_figures(video: Video) -> dict[str, float]:
    """Fastest tool speed and max tilt rate up to t_f and over the whole demo, and the max tilt of the tool's
    start 'up' from the table normal."""
    up = np.array(video.settings["T_camera_from_table"])[:3, 2]
    dt = np.diff(video.t_s)
    speed = np.linalg.norm(np.diff(video.T_tool[:, :3, 3], axis=0), axis=1) / dt
    a = video.T_tool[0, :3, :3].T @ up
    tilt = np.degrees(np.arccos(np.clip(np.einsum("nij,j,i->n", video.T_tool[:, :3, :3], a, up), -1, 1)))
    rate = np.abs(np.diff(tilt)) / dt
    return {
        "fastest tool speed, to t_f": float(speed[: video.t_f].max()),
        "fastest tool speed, whole demo": float(speed.max()),
        "max tilt": float(tilt.max()),
        "max tilt rate, to t_f": float(rate[: video.t_f].max()),
        "max tilt rate, whole demo": float(rate.max()),
    }


def camera_figures(video: Video) -> dict[str, float]:
    T = se3.inverse(np.array(video.settings["T_camera_from_table"]))
    return {
        "camera distance from the table plane": float(abs(T[2, 3])),
        "camera axis from the table normal": float(np.degrees(np.arccos(-T[2, 2]))),
    }


def hand_detector(log: Path, venv: Path) -> tuple[float | None, str]:
    """The MediaPipe rate (%) at which bench/hands.py in ``venv`` finds the right hand of ``log`` in the
    frames where it is fully in view, or None and how to get it."""
    script, python = ROOT / "bench" / "hands.py", venv / "bin" / "python"
    if not (script.exists() and python.exists()):
        return None, f"n/a: needs bench/hands.py and a MediaPipe venv (bench/mediapipe_venv.sh {venv})"
    cmd = [str(python), str(script), str(log), "--json", "--mftool-python", sys.executable]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    rate = json.loads(out.stdout)["overall"]["right"]["rate"]
    return (
        (None, "n/a: the hand is never fully in view") if rate is None else (100.0 * rate, "bench/hands.py")
    )


def measure(video: Video) -> dict[str, float | None]:
    n, h, w = video.depth_mm.shape
    scale = w / REAL_WIDTH_PX
    erode_px, ring_px, side_px = (max(1, round(x * scale)) for x in (3, 5, 100))
    objects = {o.role: assets.build(o.name, o.shape_seed) for o in video.scene.objects}
    tool_mm = np.stack([alone_mm(objects["tool"], T, video.K, (h, w)) for T in video.T_tool])
    targets: dict[bytes, np.ndarray] = {}  # the target rests: one render per distinct pose
    for T in video.T_target:
        if T.tobytes() not in targets:
            targets[T.tobytes()] = alone_mm(objects["target"], T, video.K, (h, w))
    target_mm = np.stack([targets[T.tobytes()] for T in video.T_target])
    clean = video.clean_mm.astype(np.int32)

    def shown(alone: np.ndarray) -> np.ndarray:
        """Where an object rendered alone is what the clean depth shows (within 2 mm)."""
        return (alone > 0) & (np.abs(alone.astype(np.int32) - clean) <= 2)

    tool_vis, target_vis = shown(tool_mm), shown(target_mm)
    holes = video.depth_mm == 0

    def pooled(masks: np.ndarray) -> float:
        return _pct(holes[masks])

    inner = np.stack([cv2.erode(m.astype(np.uint8), _disk(erode_px)) > 0 for m in tool_vis])
    ring = np.stack([cv2.dilate(m.astype(np.uint8), _disk(ring_px)) > 0 for m in tool_vis]) & ~tool_vis
    target_inner = np.stack([cv2.erode(m.astype(np.uint8), _disk(erode_px)) > 0 for m in target_vis])
    sil = tool_mm[video.t_g] > 0
    cover = sil & (clean[video.t_g] > 0) & (clean[video.t_g] < tool_mm[video.t_g].astype(np.int32) - 2)
    cover &= ~target_vis[video.t_g]

    plane = table_plane_mm(video, (h, w))
    on_table = (plane > 0) & (np.abs(clean - plane[None]) <= 2)
    sensor = video.settings["depth_noise"]  # the DepthNoise the demo was written with
    fov = sensor["fov_deg"]
    seen = noise.in_depth_fov(video.K, (h, w), fov, sensor["fov_tilt_deg"]) if fov else np.ones((h, w), bool)
    in_range = (plane >= 1000 * sensor["min_range_m"]) & (plane <= 1000 * sensor["max_range_m"]) & seen
    margin = _disk(max(1, round(8 * scale)))  # flat table only: away from object edges and their rings
    flat = np.stack([cv2.erode(m.astype(np.uint8), margin) > 0 for m in on_table]) & in_range[None]
    always = flat.all(0)
    rows, cols = table_patch(always, plane, side_px, 540.0)
    found, kept = track(video, tool_vis)
    lost = np.flatnonzero(kept < MIN_TRACKED)
    out: dict[str, float | None] = {
        "frames": float(n),
        "tracker: points kept through all frames": float(kept[-1]),
        "tracker: points kept to t_f": float(kept[video.t_f]),
        "tracker: lost at frame": float(lost[0]) if len(lost) else None,
        "tracker: points found in frame 0": float(found),
        "tool distance": float(np.median(clean[0][tool_vis[0]])) / 1000.0,
        "tool mask, frame 0": float(video.tool_mask0.sum()) / scale**2,
        "tool holes (mask eroded 3 px)": pooled(inner),
        "holes in a 5 px ring outside the tool": pooled(ring & (clean > 0)),
        "target holes (mask eroded 3 px)": pooled(target_inner),
        **table_figures(
            video.depth_mm[:, rows, cols], round(REAL_DURATION_S / np.median(np.diff(video.t_s)))
        ),
        "table holes (all of it in range)": pooled(flat),
        "whole-image invalid": _pct(holes),
        **motion_figures(video),
        "time to the grasp": float(video.t_s[video.t_g] - video.t_s[0]),
        "grasp frame share": video.t_g / n,
        "hand cover of the tool at the grasp": _pct(cover[sil]),
        **camera_figures(video),
    }
    return out


def rows(sim: dict[str, float | None]) -> list[dict]:
    """One row per figure: name, unit, real range, sim, ratio to the real middle, within 30 %."""
    out = []
    for name, value in sim.items():
        real = REAL.get(name)
        if real is None:
            out.append(
                {"figure": name, "unit": "", "real": None, "sim": value, "ratio": None, "within": None}
            )
            continue
        if real.lo is None:
            ok = value is None
            ratio = None
        elif value is None:
            ok, ratio = False, None
        else:
            mid = 0.5 * (real.lo + real.hi)
            ratio = value / mid if mid else None
            ok = 0.7 * real.lo - real.atol <= value <= 1.3 * real.hi + real.atol
        out.append(
            {
                "figure": name,
                "unit": real.unit,
                "real": [real.lo, real.hi],
                "sim": value,
                "ratio": ratio,
                "within": ok,
            }
        )
    return out


def _fmt(x: float | None, none: str = "never") -> str:
    if x is None:
        return none
    return f"{x:.3g}" if abs(x) < 100 else f"{x:.0f}"


def print_table(table: list[dict]) -> None:
    print(f"{'figure':<42} {'unit':<6} {'real':>11} {'sim':>9} {'ratio':>6}  within 30 %?")
    for r in table:
        if r["real"] is None:
            real = ""
        elif r["real"][0] is None:
            real = "never"
        elif r["real"][0] == r["real"][1]:
            real = _fmt(r["real"][0])
        else:
            real = f"{_fmt(r['real'][0])}-{_fmt(r['real'][1])}"
        sim = r.get("text") or _fmt(r["sim"], "n/a" if r["figure"] == "hand detector rate" else "never")
        ratio = "" if r["ratio"] is None else f"{r['ratio']:.2f}"
        within = {True: "yes", False: "NO", None: ""}[r["within"]]
        print(f"{r['figure']:<42} {r['unit']:<6} {real:>11} {sim:>9} {ratio:>6}  {within}")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--function", default="pour")
    parser.add_argument("--tool", default="mug")
    parser.add_argument("--size", default="1280x720")
    parser.add_argument(
        "--fps", type=float, default=7.5, help="frames per second (default 7.5, as the real one)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--particles", type=int, default=0, help="particles in the demo (default 0: faster)")
    parser.add_argument(
        "--mediapipe-venv",
        type=Path,
        default=ROOT / ".venv-mediapipe",
        help="venv with MediaPipe for bench/hands.py (default .venv-mediapipe at the repository root)",
    )
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument(
        "extra", nargs="*", help="after --: more `mftool sim demo` options, e.g. -- --second-hand"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        log, clean = write_demos(Path(tmp), args)
        sim = measure(read_video(log, clean))
        rate, how = hand_detector(log, args.mediapipe_venv)
    sim["hand detector rate"] = rate
    table = rows(sim)
    if rate is None:
        table[-1]["within"] = None
        table[-1]["text"] = "n/a"
    if args.json:
        print(
            json.dumps(
                {"args": {k: v for k, v in vars(args).items() if k != "mediapipe_venv"}, "rows": table}
            )
        )
        return
    print(
        f"sim demo --function {args.function} --tool {args.tool} --size {args.size} --fps {args.fps} "
        f"--seed {args.seed} --particles {args.particles} {' '.join(args.extra)}"
    )
    print_table(table)
    if rate is None:
        print(f"hand detector rate {how}")


if __name__ == "__main__":
    main()
